"""One front for every format, shared by the CLI, the Python API and the studio.

`export_clips` writes files (never replacing one unless asked, each written atomically, all or none);
`export_to_bytes` returns one download for a browser (a zip when the format needs a file per body).
Names taken from users or prompts go through `safe_filename`.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from odoriko_core.body.model import BodyModel
from odoriko_core.export.bvh import bvh_text
from odoriko_core.export.fbx import fbx_from_glb
from odoriko_core.export.gltf import glb_bytes
from odoriko_core.export.names import made_from_stem, shape_name
from odoriko_core.export.npz import npz_bytes
from odoriko_core.export.placement import DEFAULT_SPACING, Colour, side_by_side
from odoriko_core.export.skeletons import preset
from odoriko_core.export.video import DEFAULT_SIZE, write_mp4
from odoriko_core.io import atomic_path, safe_filename
from odoriko_core.motion.clip import MotionClip
from odoriko_core.motion.physical import physical_measures

MEDIA_TYPES = {
    "npz": "application/octet-stream",
    "bvh-m": "text/plain",
    "bvh": "text/plain",
    "glb": "model/gltf-binary",
    "fbx": "application/octet-stream",
    "mp4": "video/mp4",
}
FORMATS = tuple(MEDIA_TYPES)
"""bvh-m is BVH in metres: Blender's importer reads BVH units as metres, so a centimetre file comes in at
100 times the GLB's size. fbx is written by Blender from the GLB (`fbx.py`)."""
_ONE_FILE_PER_BODY = ("npz", "bvh", "bvh-m")  # formats with no place for a second body
_WITH_METADATA = ("npz", "glb", "fbx")  # formats that carry the clip's metadata, its physical measures among it


def _extension(format: str) -> str:
    return ".bvh" if format == "bvh-m" else f".{format}"


@dataclass(frozen=True)
class ExportedFile:
    """A download: a safe file name, its bytes and its media type."""

    name: str
    data: bytes
    media_type: str


@dataclass(frozen=True)
class _Look:
    """How GLB and MP4 stage a comparison, and how GLB and BVH name and root the skeleton."""

    spacing: float = DEFAULT_SPACING
    size: tuple[int, int] = DEFAULT_SIZE
    colours: tuple[Colour, ...] = ()
    labels: tuple[str, ...] = ()
    soundtrack: Path | None = None
    soundtrack_offset_s: float = 0.0
    skeleton: str = "smpl"
    in_place: bool = False

    def __post_init__(self) -> None:
        preset(self.skeleton)  # an unknown name is refused before any file is written
        width, height = self.size
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise ValueError(f"video size must be between 16 and 4096 pixels a side, got {width}x{height}")


@dataclass(frozen=True)
class _Job:
    stem: str
    clips: list[MotionClip]
    bodies: list[BodyModel]


def _as_list(clips: MotionClip | Sequence[MotionClip]) -> list[MotionClip]:
    listed = [clips] if isinstance(clips, MotionClip) else list(clips)
    if not listed:
        raise ValueError("nothing to export: no clips given")
    return listed


def _prepare(
    clips: list[MotionClip],
    *,
    format: str,
    stem: str,
    body_models: Sequence[BodyModel] | None,
    smpl_dir: Path | str | None,
) -> list[_Job]:
    """Check the request and split it into files: one per body for npz/BVH, one in all for GLB/MP4."""
    if format not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {format!r}")
    if body_models is None:
        bodies = [BodyModel.load(clip.shape.gender, smpl_dir=smpl_dir) for clip in clips]
    else:
        bodies = list(body_models)
        if len(bodies) != len(clips):
            raise ValueError(f"got {len(bodies)} body models for {len(clips)} clips")
    for clip, body in zip(clips, bodies, strict=True):
        if body.gender != clip.shape.gender:
            raise ValueError(f"a {clip.shape.gender} clip needs a {clip.shape.gender} body model, got {body.gender}")
    if format in _WITH_METADATA:  # what the file holds is measured as it is written
        clips = [
            replace(clip, metadata={**clip.metadata, **physical_measures(clip, body).as_metadata()})
            for clip, body in zip(clips, bodies, strict=True)
        ]
    if format not in _ONE_FILE_PER_BODY or len(clips) == 1:
        return [_Job(stem, clips, bodies)]
    return [
        _Job(f"{stem}_{index + 1}_{shape_name(clip.shape)}", [clip], [body])
        for index, (clip, body) in enumerate(zip(clips, bodies, strict=True))
    ]


Progress = Callable[[float], None]
"""Told the fraction of an export done (after each file, and each frame of a video); it may raise to stop
the export, which then leaves nothing behind."""


def _share(progress: Progress | None, index: int, count: int) -> Progress | None:
    """`progress` for the `index`-th of `count` files."""
    if progress is None:
        return None
    return lambda fraction: progress((index + fraction) / count)


def _write(job: _Job, target: Path, *, format: str, look: _Look, progress: Progress | None) -> None:
    (clip, *_), (body, *_) = job.clips, job.bodies
    offsets = side_by_side(len(job.clips), spacing=look.spacing)
    if format == "npz":
        target.write_bytes(npz_bytes(clip, body_model_id=body.body_model_id))
    elif format in ("bvh", "bvh-m"):
        text = bvh_text(clip, body, metres=format == "bvh-m", skeleton=look.skeleton, in_place=look.in_place)
        target.write_text(text, encoding="ascii")
    elif format in ("glb", "fbx"):
        glb = glb_bytes(
            job.clips, job.bodies, offsets=offsets, colours=look.colours, skeleton=look.skeleton, in_place=look.in_place
        )
        if format == "glb":
            target.write_bytes(glb)
        else:
            fbx_from_glb(glb, target, fps=clip.fps)
    else:
        write_mp4(
            target,
            job.clips,
            job.bodies,
            offsets=offsets,
            size=look.size,
            colours=look.colours,
            labels=look.labels,
            soundtrack=look.soundtrack,
            soundtrack_offset_s=look.soundtrack_offset_s,
            progress=progress,
        )
    if progress is not None:
        progress(1.0)


def export_clips(
    clips: MotionClip | Sequence[MotionClip],
    *,
    format: str,
    path: Path | str,
    body_models: Sequence[BodyModel] | None = None,
    smpl_dir: Path | str | None = None,
    overwrite: bool = False,
    spacing: float = DEFAULT_SPACING,
    size: tuple[int, int] = DEFAULT_SIZE,
    colours: Sequence[Colour] = (),
    labels: Sequence[str] = (),
    soundtrack: Path | str | None = None,
    soundtrack_offset_s: float = 0.0,
    skeleton: str = "smpl",
    in_place: bool = False,
    progress: Progress | None = None,
) -> list[Path]:
    """Write `clips` (one body each; several make a comparison) and return the files written.

    `path` is a folder (an existing one, or any path ending in a separator), where the file is named after
    the first clip's prompt, or a file path, whose name is kept (sanitised) and given the format's
    extension. npz and BVH hold one body, so a comparison writes `<name>_<n>_<shape>.<ext>` per body (`shape_name`).
    `body_models` (one per clip) default to the bundled body, or to the SMPL files in `smpl_dir`.
    `spacing` (metres) separates compared bodies in GLB and MP4, which wear `colours` (sRGB 0–255, one per
    clip; default the palette). The MP4 is `size` (width, height), shows `labels` over the bodies, and
    plays `soundtrack` (the song of a dance) from `soundtrack_offset_s` when given. GLB and BVH name their
    bones after the retarget preset `skeleton` (`skeletons.PRESETS`: smpl, mixamo, ue5, unity), whose root
    bone on the floor carries the travel, or keep the body where its motion began with `in_place`.
    `progress` (`Progress`) hears how far the export has got.
    """
    clips = _as_list(clips)
    extension = _extension(format)
    if Path(path).exists() and not (Path(path).is_dir() or Path(path).is_file()):
        raise ValueError(f"{path} is neither a folder nor a regular file: an export writes files into folders")
    if Path(path).is_dir() or str(path).endswith(("/", os.sep)):
        folder, stem = Path(path), made_from_stem(clips)
    else:
        path = Path(path)
        folder = path.parent
        stem = safe_filename(path.stem if path.suffix.lower() == extension else path.name)
    jobs = _prepare(clips, format=format, stem=stem, body_models=body_models, smpl_dir=smpl_dir)
    look = _Look(
        spacing=spacing,
        size=size,
        colours=tuple(colours),
        labels=tuple(labels),
        soundtrack=None if soundtrack is None else Path(soundtrack),
        soundtrack_offset_s=soundtrack_offset_s,
        skeleton=skeleton,
        in_place=in_place,
    )
    targets = [folder / f"{job.stem}{extension}" for job in jobs]
    existing = [str(target) for target in targets if target.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"{', '.join(existing)} exist; pass overwrite=True to replace them")
    with contextlib.ExitStack() as stack:  # every file is renamed into place only once all are written
        for index, (job, target) in enumerate(zip(jobs, targets, strict=True)):
            temporary = stack.enter_context(atomic_path(target, overwrite=overwrite))
            _write(job, temporary, format=format, look=look, progress=_share(progress, index, len(jobs)))
    return targets


def export_to_bytes(
    clips: MotionClip | Sequence[MotionClip],
    *,
    format: str,
    name: str | None = None,
    body_models: Sequence[BodyModel] | None = None,
    smpl_dir: Path | str | None = None,
    spacing: float = DEFAULT_SPACING,
    size: tuple[int, int] = DEFAULT_SIZE,
    colours: Sequence[Colour] = (),
    labels: Sequence[str] = (),
    soundtrack: Path | str | None = None,
    soundtrack_offset_s: float = 0.0,
    skeleton: str = "smpl",
    in_place: bool = False,
    progress: Progress | None = None,
) -> ExportedFile:
    """The export as one in-memory download, named from `name` (else the prompt); several npz/BVH files are
    zipped. The other options are `export_clips`'s."""
    clips = _as_list(clips)
    stem = safe_filename(name) if name else made_from_stem(clips)
    jobs = _prepare(clips, format=format, stem=stem, body_models=body_models, smpl_dir=smpl_dir)
    look = _Look(
        spacing=spacing,
        size=size,
        colours=tuple(colours),
        labels=tuple(labels),
        soundtrack=None if soundtrack is None else Path(soundtrack),
        soundtrack_offset_s=soundtrack_offset_s,
        skeleton=skeleton,
        in_place=in_place,
    )
    extension = _extension(format)
    with tempfile.TemporaryDirectory(prefix="odoriko-export-") as folder:
        files = []
        for index, job in enumerate(jobs):
            target = Path(folder) / f"{job.stem}{extension}"
            _write(job, target, format=format, look=look, progress=_share(progress, index, len(jobs)))
            files.append(target)
        if len(files) == 1:
            return ExportedFile(files[0].name, files[0].read_bytes(), MEDIA_TYPES[format])
        archive = io.BytesIO()
        with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as bundle:
            for file in files:
                bundle.write(file, arcname=file.name)
        return ExportedFile(f"{stem}_{format}.zip", archive.getvalue(), "application/zip")
