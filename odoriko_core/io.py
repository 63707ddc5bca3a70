"""Safe file writing and user-supplied names: every file the project writes goes through here."""

from __future__ import annotations

import contextlib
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
