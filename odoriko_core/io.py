"""Safe file writing, user-supplied names and bounded reading: every file the project writes, and every user
file it reads, goes through here."""

from __future__ import annotations

import contextlib
import json
import lzma
import math
import os
import re
import signal
import tempfile
import zipfile
import zlib
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")

# -------------------------------------------------------------------------------------------- limits
# A file may come from anyone, and numpy and zipfile believe its headers: an .npy header claiming a terabyte
# is allocated before a byte is read, and a zip member is inflated whatever it turns out to hold. So every
# reader of user files (clip and keypoint .npz/.npy, OpenPose zips, `.odoriko` projects, JSON) goes through
# these: the header first, checked against the limits below, then only what it declared. A refusal is a
# `ValueError` of one sentence naming the file, which callers re-raise as their own user-facing error.

MAX_CLIP_SECONDS = 120.0
"""The longest clip read from a file, and the longest keypoints or video estimated from: two minutes."""
MAX_CLIP_FRAMES = 2400
"""MAX_CLIP_SECONDS at the motion's 20 fps. Counted in frames whatever a file's rate (memory grows by the
frame), so 120 fps mocap gives 20 s; the generator's own limit is 1200 frames, the studio's 600."""
MAX_ARRAY_BYTES = 1 << 29
"""512 MiB for one array: ten minutes of 120 fps SMPL-X poses are under 100 MiB."""
MAX_NPZ_MEMBERS = 64
"""Arrays in one .npz: an AMASS file holds about ten."""
MAX_JSON_BYTES = 16 << 20
MAX_JSON_DIGITS = 40
"""Digits of one JSON integer: seeds stop at 2**63 (19 digits); Python's own limit (4300) is a raw error."""
MAX_KEYPOINT_BYTES = 32 * 2**20
"""A keypoint file's arrays: two minutes of BODY_25 float64 keypoints at 240 fps are 17 MiB."""
MAX_KEYPOINT_FILES = 20_000
"""OpenPose frames in one folder or zip: 120 s at over 160 fps."""
MAX_KEYPOINT_FILE_BYTES = 1 << 20
"""One OpenPose frame: about 30 KB with face and hand keypoints."""
MAX_AUDIO_CHANNELS = 32
MAX_AUDIO_RATE = 384_000
"""Audio headers beyond these are not music (checked before decoding, `conditions.music.load_audio`)."""
MAX_CONFIG_BYTES = 1 << 20
"""A checkpoint's config.json (its weights' shapes are read from the safetensors header before any weight)."""


@contextlib.contextmanager
def atomic_path(path: Path, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it into place only if the block succeeds.

    A crash or an exception leaves the previous file intact and no half-written file behind.
    """
    path = Path(path)
    if path.exists() and not path.is_file():  # a device, a pipe, a folder: never swapped for a file
        raise ValueError(f"{path} is not a regular file; only a regular file is ever replaced")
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


def interrupt_on_sigterm() -> None:
    """Make SIGTERM (what `kill`, a service manager or a CI timeout sends) unwind as Ctrl-C does, so that
    `finally` blocks run: an atomic write cut short removes its temporary file instead of leaving it."""

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, interrupt)


def safe_filename(text: str, *, max_length: int = 80, fallback: str = "clip") -> str:
    """A file name from free text (a prompt, a song title): no separators, no leading dots, bounded."""
    cleaned = _UNSAFE.sub("_", text.strip()).strip("._-")[:max_length].strip("._-")
    return cleaned or fallback


def read_json(path: Path, *, max_bytes: int = MAX_JSON_BYTES) -> object:
    """A JSON file's value; a file too large, not UTF-8, not JSON or nested too deeply for the parser is a
    `ValueError` naming the file and the reason, never a raw decoder or recursion error."""
    path = Path(path)
    size = path.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes, more than the {max_bytes} a JSON file here may have")
    return parse_json(path.read_bytes(), name=str(path))


# ------------------------------------------------------------------------------------------- reading
_ZIP_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA)
_CHUNK = 1 << 20
_ARRAY_KINDS = "biufUS"
"""Booleans, integers, real floats and text: what poses, keypoints and their metadata are made of."""


def parse_json(data: bytes, *, name: str) -> object:
    """The JSON value of `data`; text that is not UTF-8 or JSON, nests too deeply or holds an integer of more
    than `MAX_JSON_DIGITS` digits is a `ValueError` naming `name`."""
    try:
        return json.loads(data.decode("utf-8"), parse_int=_bounded_int)
    except UnicodeDecodeError as error:
        raise ValueError(f"{name}: not UTF-8 text ({error.reason} at byte {error.start})") from error
    except json.JSONDecodeError as error:
        raise ValueError(f"{name}: invalid JSON ({error})") from error
    except RecursionError as error:
        raise ValueError(f"{name}: JSON nested too deeply") from error


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_JSON_DIGITS:
        raise ValueError(f"an integer of {len(text.lstrip('-'))} digits, more than the {MAX_JSON_DIGITS} read")
    return int(text)


def check_frames(frames: int, *, name: str, max_frames: int = MAX_CLIP_FRAMES) -> None:
    """Refuse a clip longer than `max_frames` before its frames are read or computed on."""
    if frames > max_frames:
        raise ValueError(
            f"{name} holds {frames} frames; at most {max_frames} ({MAX_CLIP_SECONDS:.0f} s at 20 fps) are read"
        )


def _npy_header(stream: BinaryIO, *, name: str, max_bytes: int) -> tuple[tuple[int, ...], bool, np.dtype]:
    """An .npy's shape, order and dtype from its header, refused if its data could not be read safely."""
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
        else:
            raise ValueError(f"format version {version[0]}.{version[1]} is not read here")
    except (ValueError, EOFError, SyntaxError) as error:
        raise ValueError(f"{name}: not an .npy array ({error})") from error
    if dtype.hasobject or dtype.fields is not None or dtype.kind not in _ARRAY_KINDS:
        raise ValueError(f"{name}: holds {dtype} values; only real numbers and text are read, never Python objects")
    if any(size < 0 for size in shape):
        raise ValueError(f"{name}: its header declares the shape {shape}")
    size = math.prod(shape) * dtype.itemsize
    if size > max_bytes:
        raise ValueError(f"{name}: its header declares {size:,} bytes, more than the {max_bytes:,} read")
    return shape, fortran, dtype


def _read_npy(stream: BinaryIO, *, name: str, max_bytes: int, max_frames: int | None) -> np.ndarray:
    shape, fortran, dtype = _npy_header(stream, name=name, max_bytes=max_bytes)
    if max_frames is not None and shape:
        check_frames(shape[0], name=name, max_frames=max_frames)
    data = np.empty(math.prod(shape) * dtype.itemsize, dtype=np.uint8)  # pages are committed as they fill
    view, filled = memoryview(data), 0
    while filled < data.size:
        count = stream.readinto(view[filled : filled + _CHUNK])  # type: ignore[attr-defined]
        if not count:
            raise ValueError(f"{name}: its data stops after {filled:,} of the {data.size:,} bytes its header declares")
        filled += count
    if dtype.itemsize == 0:
        return np.zeros(shape, dtype=dtype)
    return data.view(dtype).reshape(shape, order="F" if fortran else "C")


def read_npy(
    source: Path | BinaryIO, *, name: str, max_bytes: int = MAX_ARRAY_BYTES, max_frames: int | None = None
) -> np.ndarray:
    """One .npy array (a path or a binary stream), its header checked before anything is allocated: no
    Python objects, at most `max_bytes`, and at most `max_frames` along its first axis when given."""
    if hasattr(source, "read"):
        return _read_npy(source, name=name, max_bytes=max_bytes, max_frames=max_frames)  # type: ignore[arg-type]
    with _opened(Path(source), name) as stream:
        return _read_npy(stream, name=name, max_bytes=max_bytes, max_frames=max_frames)


@contextlib.contextmanager
def _opened(path: Path, name: str) -> Iterator[BinaryIO]:
    try:
        stream = path.open("rb")
    except OSError as error:
        raise ValueError(f"{name}: cannot be read ({error.strerror})") from error
    with stream:
        yield stream


def open_zip(source: Path | BinaryIO, *, name: str, kind: str = "a zip archive") -> zipfile.ZipFile:
    """A zip archive; a file that is not one (or is an .npy array) is a `ValueError` naming `name`."""
    source = Path(source) if isinstance(source, str | os.PathLike) else source
    try:
        return zipfile.ZipFile(source)
    except (IsADirectoryError, FileNotFoundError, PermissionError) as error:
        raise ValueError(f"{name}: cannot be read ({error.strerror})") from error
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as error:
        what = f"a single .npy array, not {kind}" if _starts_like_npy(source) else f"not {kind}"
        raise ValueError(f"{name}: {what}") from error


def _starts_like_npy(source: Path | BinaryIO) -> bool:
    try:
        if isinstance(source, Path):
            with source.open("rb") as stream:
                return stream.read(6) == b"\x93NUMPY"
        source.seek(0)
        return source.read(6) == b"\x93NUMPY"
    except (OSError, ValueError):
        return False


def check_members(
    members: list[zipfile.ZipInfo], *, name: str, max_members: int, max_bytes: int
) -> list[zipfile.ZipInfo]:
    """The archive's files, refused before any is unpacked when there are more than `max_members`, when
    together they declare more than `max_bytes`, or when one is encrypted or compressed in a way zipfile
    cannot undo."""
    files = [info for info in members if not info.is_dir()]
    if len(files) > max_members:
        raise ValueError(f"{name} holds {len(files):,} files; at most {max_members:,} are read")
    declared = sum(info.file_size for info in files)
    if declared > max_bytes:
        raise ValueError(f"{name} unpacks to more than {_amount(max_bytes)} ({declared:,} bytes declared)")
    for info in files:
        if info.flag_bits & 0x1:
            raise ValueError(f"{name}: {info.filename[:80]!r} is encrypted")
        if info.compress_type not in _ZIP_METHODS:
            raise ValueError(f"{name}: {info.filename[:80]!r} uses zip compression {info.compress_type}, not read here")
    return files


def _amount(size: int) -> str:
    return f"{size / 2**20:.0f} MiB" if size >= 2**20 else f"{size:,} bytes"


@contextlib.contextmanager
def _member_errors(name: str, member: str) -> Iterator[None]:
    """zipfile's many ways of saying a member is damaged, as one sentence."""
    try:
        yield
    except (zipfile.BadZipFile, zlib.error, lzma.LZMAError, EOFError, OSError) as error:
        raise ValueError(f"{name}: {member[:80]!r} is damaged ({error})") from error


def read_member(bundle: zipfile.ZipFile, info: zipfile.ZipInfo, *, name: str, max_bytes: int) -> bytes:
    """A member's bytes, checked by `check_members` first; reading stops at `max_bytes` of what really
    unpacks, whatever the member declared."""
    check_members([info], name=name, max_members=1, max_bytes=max_bytes)
    with _member_errors(name, info.filename), bundle.open(info) as member:
        content = member.read(max_bytes + 1)
    if len(content) > max_bytes:
        raise ValueError(f"{name}: {info.filename[:80]!r} unpacks to more than {_amount(max_bytes)}")
    return content


def read_npz(
    source: Path | BinaryIO,
    *,
    name: str,
    keys: Collection[str] | None = None,
    frames: Collection[str] = (),
    max_bytes: int = MAX_ARRAY_BYTES,
    max_frames: int = MAX_CLIP_FRAMES,
) -> dict[str, np.ndarray]:
    """The arrays of an .npz (those in `keys` that it holds, or all), each header checked before its data is
    unpacked; together at most `max_bytes`. The arrays named in `frames` are clips: at most `max_frames` long.
    Other members are never unpacked."""
    with open_zip(source, name=name, kind="an .npz archive") as bundle:
        infos = {
            info.filename.removesuffix(".npy"): info for info in bundle.infolist() if info.filename.endswith(".npy")
        }
        check_members(list(infos.values()), name=name, max_members=MAX_NPZ_MEMBERS, max_bytes=1 << 62)
        wanted = [key for key in (infos if keys is None else keys) if key in infos]
        check_members([infos[key] for key in wanted], name=name, max_members=MAX_NPZ_MEMBERS, max_bytes=max_bytes)
        arrays = {}
        for key in wanted:
            with _member_errors(name, infos[key].filename), bundle.open(infos[key]) as member:
                arrays[key] = _read_npy(
                    member,  # type: ignore[arg-type]
                    name=f"{name}: {key}",
                    max_bytes=infos[key].file_size,  # a header may not declare more than its member holds
                    max_frames=max_frames if key in frames else None,
                )
    return arrays
