"""Byte-identical .npz files (np.savez stamps the current time), and the record of what built them.

The same code gives the same bytes only on the same numerical libraries: another numpy, SciPy or
scikit-image release, or another BLAS kernel (OpenBLAS picks one for the CPU at run time), changes the
last bits of some floats. `build_environment.json` beside the files names the libraries that built
them, so the rebuild test can demand identical bytes wherever they are the same.
"""

from __future__ import annotations

import importlib.metadata
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from odoriko_core.io import atomic_path

ENVIRONMENT_FILE = "build_environment.json"


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An .npz that is byte-identical for identical arrays (np.savez stamps the current time)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key, value in arrays.items():
            data = io.BytesIO()
            array = np.asarray(value)  # (np.ascontiguousarray would turn 0-d names into 1-d arrays)
            array = array if array.flags.c_contiguous else array.copy(order="C")
            np.lib.format.write_array(data, array, version=(1, 0), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, data.getvalue())
    with atomic_path(path) as staging:
        staging.write_bytes(buffer.getvalue())


def build_environment() -> dict[str, object]:
    """The numerical libraries of this process: package versions, and each BLAS with its kernel."""
    import scipy.linalg  # noqa: F401  (loads SciPy's own BLAS, which the builder uses)
    import threadpoolctl

    packages = {name: importlib.metadata.version(name) for name in ("numpy", "scipy", "scikit-image")}
    blas = sorted(
        f"{info['internal_api']} {info.get('version')} {info.get('architecture')}"
        for info in threadpoolctl.threadpool_info()
        if info["user_api"] == "blas"
    )
    return {"packages": packages, "blas": blas}


def write_environment(out_dir: Path) -> Path:
    path = out_dir / ENVIRONMENT_FILE
    with atomic_path(path) as staging:
        staging.write_text(json.dumps(build_environment(), indent=1, sort_keys=True) + "\n")
    return path
