"""Reading dataset pickles (AIST++, 3DPW, EMDB) without running code from them.

A pickle can name any importable callable and have it called while loading; a downloaded dataset file is
untrusted input. `RestrictedUnpickler` resolves only what plain numpy data needs: the array, dtype and
scalar reconstructors (under numpy 1's and numpy 2's module names) and `_codecs.encode`, which is how a
protocol-2 pickle written by Python 3 stores bytes. Every other global is refused with a
`pickle.UnpicklingError` naming it. Containers and scalars need no lookup (pickle has opcodes for them),
so the loaded value is then checked to hold only numpy values, dict, list, tuple, str, int, float, bool
and None; a set, bytes or anything else is refused too.

Python 2 pickles (3DPW's) are read with encoding="latin1", which is how numpy asks for their raw bytes
to be decoded; Python 3 pickles are unaffected by it.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path

import numpy

# numpy 2 keeps the reconstructors in numpy._core (numpy.core is a deprecated alias that warns); numpy 1
# in numpy.core. Pickles name either, depending on the numpy that wrote them.
_NUMPY_CORE = "numpy._core" if int(numpy.__version__.split(".")[0]) >= 2 else "numpy.core"
_ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),  # protocol 5
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("_codecs", "encode"),
}


_PLAIN_TYPES = (dict, list, tuple, str, int, float, bool, type(None), numpy.ndarray, numpy.generic, numpy.dtype)


def _require_plain(value: object) -> None:
    pending = [value]
    while pending:
        item = pending.pop()
        if not isinstance(item, _PLAIN_TYPES):
            raise pickle.UnpicklingError(f"refusing a {type(item).__name__}: dataset pickles hold only plain values")
        if isinstance(item, dict):
            pending.extend(item.keys())
            pending.extend(item.values())
        elif isinstance(item, list | tuple):
            pending.extend(item)
        elif isinstance(item, numpy.ndarray) and item.dtype.hasobject:
            pending.extend(item.ravel().tolist())


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that admits numpy arrays, dtypes and scalars and plain Python containers, nothing else."""

    def find_class(self, module: str, name: str) -> object:
        canonical = module.replace("numpy._core.", "numpy.core.")
        if (canonical, name) in _ALLOWED:
            return super().find_class(canonical.replace("numpy.core.", f"{_NUMPY_CORE}."), name)
        raise pickle.UnpicklingError(
            f"refusing to load {module}.{name}: dataset pickles may hold only numpy arrays and plain Python values"
        )

    def load(self) -> object:
        value = super().load()
        _require_plain(value)
        return value


def load_pickle(path: Path) -> object:
    """Unpickle `path` with `RestrictedUnpickler`; every failure is a `pickle.UnpicklingError` naming the file."""
    path = Path(path)
    data = path.read_bytes()
    try:
        return RestrictedUnpickler(io.BytesIO(data), encoding="latin1").load()
    except pickle.UnpicklingError as error:
        raise pickle.UnpicklingError(f"{path}: {error}") from error
    except Exception as error:  # truncated or garbled bytes surface as EOFError, ValueError, TypeError, ...
        raise pickle.UnpicklingError(f"{path}: not a readable pickle ({type(error).__name__}: {error})") from error
