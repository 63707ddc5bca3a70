"""A tab's uploads on disk: bounded in size before they are kept, and zip archives unpacked defensively.

viser hands over an upload whole, in memory; `save_upload` refuses one over `MAX_UPLOAD_BYTES` before it
touches the disk, under a name made safe for the file system. `unpack_openpose` takes only the OpenPose
`*_keypoints.json` members, each flattened to its base name (no member chooses where it lands), and
bounds the member count, the sizes the archive declares and the bytes really unpacked (the shared readers
of `odoriko_core.io`), so a zip bomb stops at the limit and a damaged or encrypted member is one sentence.
A tab closed meanwhile stops it; nothing half-unpacked is left behind.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.io import MAX_KEYPOINT_FILES, check_members, open_zip, read_member, safe_filename

__all__ = ["MAX_ARCHIVE_MEMBERS", "MAX_UNPACKED_BYTES", "MAX_UPLOAD_BYTES", "save_upload", "unpack_openpose"]

MAX_UPLOAD_BYTES = 128 * 2**20
"""A minute of 1080p video, or any song."""
MAX_ARCHIVE_MEMBERS = MAX_KEYPOINT_FILES
"""OpenPose frames in one zip, as many as a folder of them may hold."""
MAX_UNPACKED_BYTES = 256 * 2**20


def save_upload(folder: Path, name: str, content: bytes) -> Path:
    if len(content) > MAX_UPLOAD_BYTES:
        raise ConditionInputError(
            f"The upload is {len(content) / 2**20:.0f} MiB; at most {MAX_UPLOAD_BYTES / 2**20:.0f} MiB are accepted."
        )
    stem, _, suffix = name.rpartition(".")
    path = Path(folder) / f"{safe_filename(stem or name)}.{safe_filename(suffix, fallback='bin')}"
    path.write_bytes(content)
    return path


def unpack_openpose(archive: Path, *, cancelled: Callable[[], bool] = lambda: False) -> Path:
    """The archive's keypoint files in a folder beside it; the archive itself is removed either way."""
    stem = archive.stem.removesuffix("_openpose")  # "walk_openpose.zip" unpacks to walk_openpose, once
    folder = archive.with_name(f"{stem}_openpose")
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    try:
        with open_zip(archive, name=archive.name) as bundle:
            members = [info for info in bundle.infolist() if info.filename.endswith("_keypoints.json")]
            if not members:
                raise ConditionInputError(f"{archive.name} holds no OpenPose *_keypoints.json files.")
            check_members(members, name=archive.name, max_members=MAX_ARCHIVE_MEMBERS, max_bytes=MAX_UNPACKED_BYTES)
            budget = MAX_UNPACKED_BYTES
            for info in members:
                if cancelled():
                    raise ConditionInputError("The upload was cancelled.")
                data = read_member(bundle, info, name=archive.name, max_bytes=budget)
                budget -= len(data)
                (folder / safe_filename(Path(info.filename).name)).write_bytes(data)
    except BaseException as error:
        shutil.rmtree(folder, ignore_errors=True)
        if isinstance(error, ValueError) and not isinstance(error, ConditionInputError):
            raise ConditionInputError(f"{error}.") from error  # the shared readers' refusals, for the tab
        raise
    finally:
        archive.unlink(missing_ok=True)
    return folder
