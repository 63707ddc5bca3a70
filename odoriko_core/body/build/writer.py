"""Byte-identical .npz files (np.savez stamps the current time), and the record of what built them.

The same code gives the same bytes only on the same numerical libraries and the same CPU kernels:
another numpy, SciPy or scikit-image release, another BLAS kernel (OpenBLAS picks one for the CPU at run
time) or another numpy SIMD target (numpy's loops dispatch to AVX-512 where the CPU has it, and sum and
round in another order than the AVX2 ones) changes the last bits of some floats. `build_environment.json`
beside the files names all of these, so the rebuild test can demand identical bytes wherever they are the
same, and `kernel_pin` says how a CPU with more SIMD than the recorded one can pick the recorded kernels.
"""

from __future__ import annotations

import importlib.metadata
import io
import json
import os
import platform
import zipfile
from collections.abc import Mapping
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


def numpy_simd() -> tuple[list[str], list[str]]:
    """numpy's SIMD targets on this CPU: its compiled-in baseline, and the dispatch targets its loops may
    pick here (those the CPU has and NPY_DISABLE_CPU_FEATURES leaves on). The release alone fixes neither."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # numpy 1.x
        from numpy.core import _multiarray_umath as umath  # type: ignore[no-redef]
    enabled = umath.__cpu_features__
    return list(umath.__cpu_baseline__), [target for target in umath.__cpu_dispatch__ if enabled.get(target)]


def build_environment() -> dict[str, object]:
    """What picks the numbers' last bits in this process: the machine and its C library, the package
    versions, numpy's SIMD targets and each BLAS with the kernel it chose."""
    import scipy.linalg  # noqa: F401  (loads SciPy's own BLAS, which the builder uses)
    import threadpoolctl

    packages = {name: importlib.metadata.version(name) for name in ("numpy", "scipy", "scikit-image")}
    blas = sorted(
        f"{info['internal_api']} {info.get('version')} {info.get('architecture')}"
        for info in threadpoolctl.threadpool_info()
        if info["user_api"] == "blas"
    )
    return {
        "machine": platform.machine(),
        "libc": " ".join(platform.libc_ver()),
        "packages": packages,
        "numpy_kernels": [target for targets in numpy_simd() for target in targets],
        "blas": blas,
    }


def kernel_pin(recorded: Mapping[str, object]) -> dict[str, str] | None:
    """Environment variables under which a new process here builds with the `recorded` environment, or
    None where it cannot. numpy can only be told to skip SIMD targets (NPY_DISABLE_CPU_FEATURES), so this
    works on a CPU with the recorded targets and more, with the same machine, C library, packages and
    BLAS kernels; `{}` means this process already is the recorded environment."""
    here = build_environment()
    if any(here[key] != recorded.get(key) for key in ("machine", "libc", "packages", "blas")):
        return None
    baseline, dispatch = numpy_simd()
    wanted = recorded.get("numpy_kernels")
    if not isinstance(wanted, list) or wanted != baseline + [target for target in dispatch if target in wanted]:
        return None  # another baseline, or a recorded target this CPU lacks
    skipped = os.environ.get("NPY_DISABLE_CPU_FEATURES", "").replace(",", " ").split()  # stay skipped
    extra = [target for target in dispatch if target not in wanted]
    return {"NPY_DISABLE_CPU_FEATURES": " ".join(skipped + extra)} if extra else {}


def write_environment(out_dir: Path) -> Path:
    path = out_dir / ENVIRONMENT_FILE
    with atomic_path(path) as staging:
        staging.write_text(json.dumps(build_environment(), indent=1, sort_keys=True) + "\n")
    return path
