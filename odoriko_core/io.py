"""Safe file writing and user-supplied names: every file the project writes goes through here."""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@contextlib.contextmanager
def atomic_path(path: Path, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it into place only if the block succeeds.

    A crash or an exception leaves the previous file intact and no half-written file behind.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(handle)
    temporary = Path(temporary_name)
    try:
        yield temporary
        os.chmod(temporary, 0o644)  # mkstemp creates 0600; a written file should read like any other
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def safe_filename(text: str, *, max_length: int = 80, fallback: str = "clip") -> str:
    """A file name from free text (a prompt, a song title): no separators, no leading dots, bounded."""
    cleaned = _UNSAFE.sub("_", text.strip()).strip("._-")[:max_length].strip("._-")
    return cleaned or fallback


MAX_JSON_BYTES = 16 << 20


def read_json(path: Path, *, max_bytes: int = MAX_JSON_BYTES) -> object:
    """A JSON file's value; a file too large, not UTF-8, not JSON or nested too deeply for the parser is a
    `ValueError` naming the file and the reason, never a raw decoder or recursion error."""
    path = Path(path)
    size = path.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes, more than the {max_bytes} a JSON file here may have")
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as error:
        raise ValueError(f"{path}: not UTF-8 text ({error.reason} at byte {error.start})") from error
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: invalid JSON ({error})") from error
    except RecursionError as error:
        raise ValueError(f"{path}: JSON nested too deeply") from error
