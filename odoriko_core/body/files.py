"""Reading body-model files in SMPL's layout: real SMPL downloads (.pkl or .npz) and the bundled body.

Real SMPL pickles are Python 2 pickles holding chumpy arrays and a scipy sparse J_regressor. They are
read with a restricted unpickler that rebuilds numpy arrays and maps chumpy / scipy objects onto inert
stand-ins, so no code from the file ever runs and neither chumpy nor a scipy pickle ABI is needed.
"""

from __future__ import annotations

import io
import os
import pickle
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse

from odoriko_core.body.shape import GENDERS
from odoriko_core.io import read_npz
from odoriko_core.skeleton import NUM_SMPL_JOINTS

SMPL_DIR_ENV = "ODORIKO_SMPL_DIR"
BUNDLED_BODY_DIR = Path(__file__).resolve().parents[2] / "assets" / "body"
NUM_POSE_BASIS = (NUM_SMPL_JOINTS - 1) * 9
REQUIRED_KEYS = ("v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f")

# Official SMPL download names, besides the SMPL_<GENDER> names smplx expects.
_OFFICIAL_NAME = {
    "female": r"basic[mM]odel_f_lbs",
    "male": r"basic[mM]odel_m_lbs",
    "neutral": r"basic[mM]odel_neutral_lbs",
}


class BodyModelFileError(ValueError):
    """A body-model file is missing, unreadable or not in SMPL's layout."""


BUNDLED_BODY_ID_PREFIX = "odoriko-procedural"


def licence_note(body_model_id: str) -> str:
    """What a file made on this body says of the body's licence: the bundled body is the project's own;
    any other SMPL-layout file is the user's, under its own licence."""
    if body_model_id.startswith(BUNDLED_BODY_ID_PREFIX):
        return f"body {body_model_id}: the project's procedural body (Apache-2.0), not derived from SMPL"
    return f"body {body_model_id}: SMPL-layout files supplied by the user; their own licence applies"


@dataclass(frozen=True)
class BodyModelData:
    """The arrays of one SMPL-layout file, checked for consistent shapes."""

    v_template: np.ndarray  # (V, 3)
    shapedirs: np.ndarray  # (V, 3, >=10)
    posedirs: np.ndarray  # (V, 3, 207)
    J_regressor: np.ndarray  # (24, V), dense
    weights: np.ndarray  # (V, 24)
    parents: np.ndarray  # (24,), parents[0] == -1
    faces: np.ndarray  # (F, 3)
    gender: str
    body_model_id: str
    source: Path
    landmark_vertex_ids: dict[str, int]
    beta_names: tuple[str, ...]

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])


class _Inert:
    """Stand-in for chumpy and scipy objects in a pickle: it only records the state it is given."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        self.state: object = None

    def __setstate__(self, state: object) -> None:
        self.state = state


class _RestrictedUnpickler(pickle.Unpickler):
    _NUMPY = {
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("copy_reg", "_reconstructor"),
        ("copyreg", "_reconstructor"),
        ("__builtin__", "object"),
        ("builtins", "object"),
        ("_codecs", "encode"),  # how protocol-2 pickles written by Python 3 store bytes
    }

    def find_class(self, module: str, name: str) -> object:
        if (module, name) in self._NUMPY:
            return super().find_class(module, name)
        if module.startswith("chumpy") or module.startswith("scipy.sparse"):
            return _Inert
        raise pickle.UnpicklingError(f"refusing to load {module}.{name} from a body-model pickle")


# A sparse J_regressor is 24 × V; V is 6,890 for SMPL and 10,475 for SMPL-X. A stored shape far beyond
# that (a crafted file asked for 128 GiB) is refused before anything is made dense.
MAX_DENSE_ENTRIES = 24 * 100_000


def _plain_array(value: object, key: str, path: Path) -> np.ndarray:
    """Turn a chumpy stand-in, a scipy sparse stand-in or an array into a dense numpy array."""
    if isinstance(value, _Inert):
        state = value.state if isinstance(value.state, dict) else {}
        if "x" in state:  # chumpy.Ch keeps its value in `x`
            return np.asarray(state["x"])
        if {"data", "indices", "indptr"} <= state.keys():
            shape = state.get("_shape", state.get("shape"))
            if (
                not isinstance(shape, tuple | list)
                or len(shape) != 2
                or not all(isinstance(n, int) and n > 0 for n in shape)
                or shape[0] * shape[1] > MAX_DENSE_ENTRIES
            ):
                raise BodyModelFileError(f"{path}: {key!r} is a sparse matrix of shape {shape!r}, not a body's")
            try:
                matrix = scipy.sparse.csc_matrix((state["data"], state["indices"], state["indptr"]), shape=shape)
            except (TypeError, ValueError) as error:
                raise BodyModelFileError(f"{path}: {key!r} is not a valid sparse matrix ({error})") from error
            return matrix.toarray()
        raise BodyModelFileError(f"{path}: cannot read {key!r} (unknown stored object)")
    if scipy.sparse.issparse(value):
        return value.toarray()
    return np.asarray(value)


def _read_raw(path: Path) -> dict[str, object]:
    try:
        if path.suffix == ".npz":
            return read_npz(path, name=str(path))  # type: ignore[return-value]
        with path.open("rb") as handle:
            loaded = _RestrictedUnpickler(io.BytesIO(handle.read()), encoding="latin1").load()
    except (OSError, ValueError, pickle.UnpicklingError, EOFError, KeyError) as error:
        raise BodyModelFileError(f"{path}: not a readable SMPL model file ({error})") from error
    if not isinstance(loaded, dict):
        raise BodyModelFileError(f"{path}: expected a dict of arrays, found {type(loaded).__name__}")
    return loaded


def read_body_model_file(path: Path, *, gender: str) -> BodyModelData:
    """Read and validate one SMPL-layout file; every problem is a `BodyModelFileError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise BodyModelFileError(f"body model file not found: {path}")
    raw = _read_raw(path)
    missing = [key for key in REQUIRED_KEYS if key not in raw]
    if missing:
        raise BodyModelFileError(f"{path}: missing {', '.join(missing)}; is this an SMPL model file?")
    arrays = {key: _plain_array(raw[key], key, path) for key in REQUIRED_KEYS}

    v_template = arrays["v_template"].astype(np.float64)
    if v_template.ndim != 2 or v_template.shape[1] != 3 or v_template.shape[0] < 4:
        raise BodyModelFileError(f"{path}: v_template must be (V, 3), got {v_template.shape}")
    num_vertices = v_template.shape[0]
    expectations = {
        "shapedirs": (num_vertices, 3, None),
        "posedirs": (num_vertices, 3, NUM_POSE_BASIS),
        "J_regressor": (NUM_SMPL_JOINTS, num_vertices),
        "weights": (num_vertices, NUM_SMPL_JOINTS),
        "kintree_table": (2, NUM_SMPL_JOINTS),
        "f": (None, 3),
    }
    for key, expected in expectations.items():
        shape = arrays[key].shape
        if len(shape) != len(expected) or any(e is not None and s != e for s, e in zip(shape, expected, strict=True)):
            raise BodyModelFileError(f"{path}: {key} must have shape {expected} (None = any), got {shape}")
    if arrays["shapedirs"].shape[2] < 10:
        raise BodyModelFileError(f"{path}: shapedirs has {arrays['shapedirs'].shape[2]} directions, need >= 10")
    for key in ("v_template", "shapedirs", "posedirs", "J_regressor", "weights"):
        if not np.all(np.isfinite(arrays[key])):
            raise BodyModelFileError(f"{path}: {key} contains NaN or infinity")
    faces = arrays["f"].astype(np.int64)
    if faces.min() < 0 or faces.max() >= num_vertices:
        raise BodyModelFileError(f"{path}: faces index vertices outside [0, {num_vertices})")
    parents = arrays["kintree_table"][0].astype(np.int64)
    parents[0] = -1  # SMPL stores the root's parent as 2**32 - 1
    if np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, NUM_SMPL_JOINTS)):
        raise BodyModelFileError(f"{path}: kintree_table parents must precede their children")

    return BodyModelData(
        v_template=v_template,
        shapedirs=arrays["shapedirs"][:, :, :10].astype(np.float64),
        posedirs=arrays["posedirs"].astype(np.float64),
        J_regressor=arrays["J_regressor"].astype(np.float64),
        weights=arrays["weights"].astype(np.float64),
        parents=parents,
        faces=faces,
        gender=gender,
        body_model_id=str(np.asarray(raw.get("body_model_id", "smpl"))),
        source=path,
        landmark_vertex_ids=_landmarks(raw, num_vertices),
        beta_names=tuple(str(name) for name in np.asarray(raw.get("beta_names", [f"β{i}" for i in range(10)]))),
    )


def _landmarks(raw: dict[str, object], num_vertices: int) -> dict[str, int]:
    """Surface points for the face and feet keypoints: from the file, else smplx's ids for a 6,890-vertex SMPL."""
    if "landmark_names" in raw and "landmark_vertex_ids" in raw:
        names = [str(name) for name in np.asarray(raw["landmark_names"])]
        ids = np.asarray(raw["landmark_vertex_ids"]).astype(np.int64).tolist()
        return {name: index for name, index in zip(names, ids, strict=True) if 0 <= index < num_vertices}
    if num_vertices == 6890:
        from smplx.vertex_ids import vertex_ids

        return {name: int(index) for name, index in vertex_ids["smplh"].items()}
    return {}


def find_smpl_file(smpl_dir: Path, gender: str) -> Path:
    """Locate a gender's file in a user's SMPL folder, by smplx's names or the official download names."""
    if gender not in GENDERS:
        raise ValueError(f"gender must be one of {GENDERS}, got {gender!r}")
    smpl_dir = Path(smpl_dir).expanduser()
    if not smpl_dir.is_dir():
        raise BodyModelFileError(f"SMPL folder not found: {smpl_dir}")
    for candidate in (smpl_dir / f"SMPL_{gender.upper()}.npz", smpl_dir / f"SMPL_{gender.upper()}.pkl"):
        if candidate.is_file():
            return candidate
    pattern = re.compile(_OFFICIAL_NAME[gender])
    for candidate in sorted(smpl_dir.glob("*.pkl")):
        if pattern.match(candidate.name):
            return candidate
    raise BodyModelFileError(
        f"no SMPL {gender} model in {smpl_dir}: expected SMPL_{gender.upper()}.pkl or .npz "
        f"(or the official basicmodel_*_lbs_10_207_0 file)"
    )


def resolve_body_file(gender: str, *, smpl_dir: Path | str | None = None) -> Path:
    """The file for a gender: the named SMPL folder, else $ODORIKO_SMPL_DIR, else the bundled body."""
    if smpl_dir is None and os.environ.get(SMPL_DIR_ENV):
        smpl_dir = os.environ[SMPL_DIR_ENV]
    if smpl_dir is not None:
        return find_smpl_file(Path(smpl_dir), gender)
    if gender not in GENDERS:
        raise ValueError(f"gender must be one of {GENDERS}, got {gender!r}")
    bundled = BUNDLED_BODY_DIR / f"SMPL_{gender.upper()}.npz"
    if not bundled.is_file():
        raise BodyModelFileError(f"bundled body missing: {bundled}; rebuild it with `odoriko build-body`")
    return bundled
