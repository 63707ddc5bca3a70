"""The studio's project file (`.odoriko`): a row of bodies, their clips and the condition, saved and opened
again. Pure data in, bytes out, and back; no GUI here.

The file is a zip archive, documented in docs/studio.md ("Projects"):

- `project.json`: `{"format": "odoriko-project", "version": 1, "selected": <index>, "condition": {...} or
  null, "bodies": [...]}`. Each body holds `gender`, `betas` (10 numbers), `color` (sRGB 0–255),
  `noise_seed`, `made_from`, `male_probability` (null unless estimated), `clip` (a member name or null)
  `song` and `input` (member names or null); the condition holds the panel's values, its song by member name.
- `clips/<n>.npz`: each clip as the AMASS-style npz the exporter writes (read back with
  `allow_pickle=False`).
- `songs/<name>`: the audio files the condition and the dances used, so a project opens with its music.
- `inputs/<n>.npy`: an estimated body's input keypoints, (T, 18, 3) float32, shown beside it again.

A project may come from anyone, so opening one trusts nothing: members outside that list or more than
`MAX_PROJECT_MEMBERS` of them, an archive over `MAX_PROJECT_BYTES` once unpacked (as declared, and as it is
read), a damaged or encrypted member, an array whose header declares more than its member holds, a clip
or keypoints over `MAX_CLIP_FRAMES`, a newer version or any ill-typed field is a `ProjectError` that says
what is wrong, before anything large is allocated, and nothing is unpickled.
"""

from __future__ import annotations

import io
import json
import math
import re
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odoriko_core.body import Shape
from odoriko_core.export import load_npz
from odoriko_core.export.npz import npz_bytes
from odoriko_core.io import MAX_CLIP_FRAMES, check_members, open_zip, parse_json, read_member, read_npy, safe_filename
from odoriko_core.motion import MotionClip
from studio.server.bounds import MAX_SEED_IN_STUDIO, shown

FORMAT = "odoriko-project"
VERSION = 1
SUFFIX = ".odoriko"
MAX_PROJECT_BYTES = 256 * 2**20
MAX_BODIES_IN_FILE = 6
MAX_SONGS_IN_FILE = MAX_BODIES_IN_FILE + 1
"""One song a body, and the condition's."""
MAX_PROJECT_MEMBERS = 1 + 2 * MAX_BODIES_IN_FILE + MAX_SONGS_IN_FILE
"""project.json, a clip and input keypoints a body, and the songs."""
_MEMBER = re.compile(r"^(project\.json|clips/\d{1,2}\.npz|inputs/\d{1,2}\.npy|songs/[A-Za-z0-9._-]{1,90})$")


_FILE = "the project file"


class ProjectError(ValueError):
    """A project file that cannot be opened; the message is written for the user."""


@dataclass(frozen=True)
class ProjectCondition:
    """The condition panel's values; `song` names a member of `Project.songs`."""

    mode: str
    prompt: str
    seconds: float
    steps: int
    guidance: float
    smoothing: float
    sampler: str
    seed: int
    lock_noise: bool
    guidance_min_timestep: int = 0
    """Projects saved before this option existed were guided at every step."""
    shape_guidance: bool = False
    """Projects saved before this option existed kept the body in guidance's unconditional pass."""
    feet_cleanup: bool = False
    """Projects saved before this option existed showed the network's motion on one floor offset."""
    song: str | None = None


@dataclass(frozen=True)
class ProjectBody:
    shape: Shape
    color: tuple[int, int, int]
    noise_seed: int
    made_from: str = ""
    male_probability: float | None = None
    clip: MotionClip | None = None
    song: str | None = None
    """The song this body's motion dances to (a member of `Project.songs`)."""
    source_keypoints: np.ndarray | None = None
    """An estimated body's input keypoints, (T, 18, 3)."""


@dataclass(frozen=True)
class Project:
    bodies: tuple[ProjectBody, ...]
    selected: int
    condition: ProjectCondition | None = None
    songs: dict[str, bytes] = field(default_factory=dict)
    """Audio files by member name (a safe file name)."""


def song_member(name: str) -> str:
    """The member name a song of this file name is kept under."""
    stem, dot, suffix = name.rpartition(".")
    return f"{safe_filename(stem or name)}.{safe_filename(suffix, fallback='audio')}" if dot else safe_filename(name)


def project_bytes(project: Project, *, body_model_id: str) -> bytes:
    """The project as a `.odoriko` archive."""
    bodies, members = [], {}
    for index, body in enumerate(project.bodies):
        clip_member = None
        if body.clip is not None:
            clip_member = f"clips/{index}.npz"
            members[clip_member] = npz_bytes(body.clip, body_model_id=body_model_id)
        input_member = None
        if body.source_keypoints is not None:
            input_member = f"inputs/{index}.npy"
            buffer = io.BytesIO()
            np.save(buffer, np.asarray(body.source_keypoints, dtype=np.float32), allow_pickle=False)
            members[input_member] = buffer.getvalue()
        bodies.append(
            {
                "gender": body.shape.gender,
                "betas": list(body.shape.betas),
                "color": list(body.color),
                "noise_seed": body.noise_seed,
                "made_from": body.made_from,
                "male_probability": body.male_probability,
                "clip": clip_member,
                "song": None if body.song is None else f"songs/{body.song}",
                "input": input_member,
            }
        )
    condition = None
    if project.condition is not None:
        condition = {**project.condition.__dict__}
        condition["song"] = None if project.condition.song is None else f"songs/{project.condition.song}"
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "selected": project.selected,
        "condition": condition,
        "bodies": bodies,
    }
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as bundle:
        bundle.writestr("project.json", json.dumps(manifest, indent=1, ensure_ascii=False))
        for name, data in members.items():
            bundle.writestr(name, data)
        for name, data in project.songs.items():
            bundle.writestr(f"songs/{name}", data)
    return archive.getvalue()


def read_project(data: bytes) -> Project:
    """A project from the bytes of a `.odoriko` file, checked field by field."""
    try:
        with open_zip(io.BytesIO(data), name=_FILE) as bundle:
            members = _read_members(bundle)
        manifest = parse_json(members["project.json"], name="project.json") if "project.json" in members else None
    except ProjectError:
        raise
    except ValueError as error:  # the shared readers' one-sentence refusals
        raise ProjectError(str(error)) from error
    if manifest is None:
        raise ProjectError("not a project file: it has no project.json")
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ProjectError('not an Odoriko project (project.json has no "format": "odoriko-project")')
    version = manifest.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= VERSION:
        raise ProjectError(f"project version {version!r} is not one this studio reads (it reads 1 to {VERSION})")
    songs = {name.removeprefix("songs/"): value for name, value in members.items() if name.startswith("songs/")}
    raw_bodies = _field(manifest, "bodies", list, "the project")
    if not 1 <= len(raw_bodies) <= MAX_BODIES_IN_FILE:
        raise ProjectError(f"a project holds 1 to {MAX_BODIES_IN_FILE} bodies, this one {len(raw_bodies)}")
    bodies = tuple(_body(raw, index, members, songs) for index, raw in enumerate(raw_bodies))
    selected = _field(manifest, "selected", int, "the project")
    if not 0 <= selected < len(bodies):
        raise ProjectError(f"the selected body {selected} is not one of the {len(bodies)} bodies")
    raw_condition = manifest.get("condition")
    condition = None if raw_condition is None else _condition(raw_condition, songs)
    return Project(bodies=bodies, selected=selected, condition=condition, songs=songs)


def _read_members(bundle: zipfile.ZipFile) -> dict[str, bytes]:
    infos = check_members(bundle.infolist(), name=_FILE, max_members=MAX_PROJECT_MEMBERS, max_bytes=MAX_PROJECT_BYTES)
    for info in infos:
        if not _MEMBER.match(info.filename):
            raise ProjectError(
                f"unexpected member {info.filename[:80]!r}: a project holds project.json, "
                "clips/<n>.npz, inputs/<n>.npy and songs/<name> only"
            )
    songs = sum(info.filename.startswith("songs/") for info in infos)
    if songs > MAX_SONGS_IN_FILE:
        raise ProjectError(f"a project holds at most {MAX_SONGS_IN_FILE} songs, this one {songs}")
    members: dict[str, bytes] = {}
    budget = MAX_PROJECT_BYTES
    for info in infos:
        members[info.filename] = read_member(bundle, info, name=_FILE, max_bytes=budget)
        budget -= len(members[info.filename])
    return members


def _named(content: bytes, name: str) -> io.BytesIO:
    """A member as a stream whose refusals name the member, not a memory address."""
    stream = io.BytesIO(content)
    stream.name = name  # type: ignore[attr-defined]
    return stream


def _field(raw: dict[str, Any], key: str, kind: type, where: str) -> Any:
    value = raw.get(key)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ProjectError(f"{where}: {key!r} must be {kind.__name__}, got {type(value).__name__}")
    if kind is float and not math.isfinite(value):
        raise ProjectError(f"{where}: {key!r} must be a finite number, got {value}")
    return value


def _integer(raw: dict[str, Any], key: str, where: str, low: int, high: int) -> int:
    value = _field(raw, key, int, where)
    if not low <= value <= high:
        raise ProjectError(f"{where}: {key!r} must be an integer from {low} to {high}, got {shown(value)}")
    return value


def _optional(raw: dict[str, Any], key: str, kind: type, where: str) -> Any:
    return None if raw.get(key) is None else _field(raw, key, kind, where)


def _song(reference: object, songs: dict[str, bytes], where: str) -> str | None:
    if reference is None:
        return None
    name = reference.removeprefix("songs/") if isinstance(reference, str) else None
    if name not in songs:
        raise ProjectError(f"{where}: its song {str(reference)[:80]!r} is not in the file")
    return name


def _body(raw: object, index: int, members: dict[str, bytes], songs: dict[str, bytes]) -> ProjectBody:
    where = f"body {index + 1}"
    if not isinstance(raw, dict):
        raise ProjectError(f"{where} must be a JSON object")
    betas = _field(raw, "betas", list, where)
    try:
        shape = Shape(gender=_field(raw, "gender", str, where), betas=tuple(betas))
    except (TypeError, ValueError) as error:
        raise ProjectError(f"{where}: {error}") from error
    color = _field(raw, "color", list, where)
    if len(color) != 3 or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in color):
        raise ProjectError(f"{where}: 'color' must be three integers from 0 to 255")
    probability = _optional(raw, "male_probability", float, where)
    if probability is not None and not 0.0 <= probability <= 1.0:
        raise ProjectError(f"{where}: 'male_probability' must lie in [0, 1], got {probability}")
    clip = None
    reference = raw.get("clip")
    if reference is not None:
        if not isinstance(reference, str) or reference not in members or not reference.startswith("clips/"):
            raise ProjectError(f"{where}: its clip {str(reference)[:80]!r} is not in the file")
        try:
            clip = load_npz(_named(members[reference], reference))
        except ValueError as error:
            raise ProjectError(f"{where}: its clip cannot be read ({error})") from error
        if clip.shape != shape:
            raise ProjectError(f"{where}: its clip was made for another shape than the body's")
    return ProjectBody(
        source_keypoints=_input(raw.get("input"), members, where),
        shape=shape,
        color=(color[0], color[1], color[2]),
        noise_seed=_integer(raw, "noise_seed", where, 0, MAX_SEED_IN_STUDIO),
        made_from=_field(raw, "made_from", str, where)[:500],
        male_probability=probability,
        clip=clip,
        song=_song(raw.get("song"), songs, where),
    )


def _input(reference: object, members: dict[str, bytes], where: str) -> np.ndarray | None:
    if reference is None:
        return None
    if not isinstance(reference, str) or not reference.startswith("inputs/") or reference not in members:
        raise ProjectError(f"{where}: its input keypoints {str(reference)[:80]!r} are not in the file")
    try:
        keypoints = read_npy(_named(members[reference], reference), name=reference, max_frames=MAX_CLIP_FRAMES)
    except ValueError as error:
        raise ProjectError(f"{where}: its input keypoints cannot be read ({error})") from error
    real = keypoints.dtype.kind in "iuf"  # bools or text are no coordinates, and would be cast silently
    shaped = keypoints.ndim == 3 and keypoints.shape[0] >= 1 and keypoints.shape[1:] == (18, 3)
    if not real or not shaped or not np.isfinite(keypoints).all():
        raise ProjectError(
            f"{where}: input keypoints must be finite real (frames ≥ 1, 18, 3), got {keypoints.dtype} {keypoints.shape}"
        )
    return keypoints.astype(np.float32)


def _condition(raw: object, songs: dict[str, bytes]) -> ProjectCondition:
    where = "the condition"
    if not isinstance(raw, dict):
        raise ProjectError(f"{where} must be a JSON object or null")
    return ProjectCondition(
        mode=_field(raw, "mode", str, where),
        prompt=_field(raw, "prompt", str, where)[:1000],
        seconds=_field(raw, "seconds", float, where),
        steps=_field(raw, "steps", int, where),
        guidance=_field(raw, "guidance", float, where),
        smoothing=_field(raw, "smoothing", float, where),
        sampler=_field(raw, "sampler", str, where),
        seed=_field(raw, "seed", int, where),
        lock_noise=_field(raw, "lock_noise", bool, where),
        guidance_min_timestep=_optional(raw, "guidance_min_timestep", int, where) or 0,
        shape_guidance=_optional(raw, "shape_guidance", bool, where) or False,
        feet_cleanup=_optional(raw, "feet_cleanup", bool, where) or False,
        song=_song(raw.get("song"), songs, where),
    )
