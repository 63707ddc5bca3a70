"""A tab's uploads on disk: bounded in size before they are kept, and zip archives unpacked defensively.

viser hands over an upload whole, in memory; `save_upload` refuses one over `MAX_UPLOAD_BYTES` before it
touches the disk, under a name made safe for the file system. `unpack_openpose` takes only the OpenPose
`*_keypoints.json` members, each flattened to its base name (no member chooses where it lands), and
bounds the member count and the bytes really unpacked (never the sizes an archive claims), so a zip bomb
stops at the limit. A tab closed meanwhile stops it; nothing half-unpacked is left behind.
"""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.io import safe_filename

__all__ = ["MAX_ARCHIVE_MEMBERS", "MAX_UNPACKED_BYTES", "MAX_UPLOAD_BYTES", "save_upload", "unpack_openpose"]

MAX_UPLOAD_BYTES = 128 * 2**20
"""A minute of 1080p video, or any song."""
MAX_ARCHIVE_MEMBERS = 20_000
"""OpenPose frames in one zip: over 16 minutes at 20 fps."""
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
    folder = archive.with_name(f"{archive.stem}_openpose")
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    try:
        with zipfile.ZipFile(archive) as bundle:
            members = [info for info in bundle.infolist() if info.filename.endswith("_keypoints.json")]
            if not members:
                raise ConditionInputError(f"{archive.name} holds no OpenPose *_keypoints.json files.")
            if len(members) > MAX_ARCHIVE_MEMBERS:
                raise ConditionInputError(
                    f"{archive.name} holds {len(members)} keypoint files; at most {MAX_ARCHIVE_MEMBERS} are read."
                )
            budget = MAX_UNPACKED_BYTES
            for info in members:
                if cancelled():
                    raise ConditionInputError("The upload was cancelled.")
                with bundle.open(info) as member:
                    data = member.read(budget + 1)
                budget -= len(data)
                if budget < 0:
                    raise ConditionInputError(
                        f"{archive.name} unpacks to more than {MAX_UNPACKED_BYTES / 2**20:.0f} MiB of keypoints."
                    )
                (folder / safe_filename(Path(info.filename).name)).write_bytes(data)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        archive.unlink(missing_ok=True)
    return folder
