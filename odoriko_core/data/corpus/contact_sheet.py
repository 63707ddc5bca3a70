"""Contact sheets: a few frames of one action for several bodies, drawn with PIL for eyeballing.

Each cell is an orthographic three-quarter view centred on the pelvis, over a world-fixed floor grid
(so a sliding foot shows against the grid). Bodies are shaded meshes when faces are given, else stick
figures; left limbs are blue, right limbs red.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from odoriko_core.body import BodyModel, Shape
from odoriko_core.skeleton import SMPL_PARENTS

_LEFT = {1, 4, 7, 10, 13, 16, 18, 20, 22}
_RIGHT = {2, 5, 8, 11, 14, 17, 19, 21, 23}
_CELL = 220
_SCALE = 100.0  # pixels per metre


@dataclass(frozen=True)
class SheetRow:
    label: str
    joints: np.ndarray  # (T, 24, 3) world, z up
    vertices: np.ndarray | None = None  # (T, V, 3)
    faces: np.ndarray | None = None
    vertex_side: np.ndarray | None = None  # (V,) 0 centre, 1 left, 2 right: tints the mesh


def _view(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    right = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    forward = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    screen_up = np.cos(pitch) * up + np.sin(pitch) * forward
    depth = np.cos(pitch) * forward - np.sin(pitch) * up
    return np.stack((right, screen_up, depth))


def _project(points: np.ndarray, view: np.ndarray, centre: np.ndarray) -> np.ndarray:
    p = (points - centre) @ view.T
    return np.stack((_CELL / 2 + _SCALE * p[..., 0], _CELL * 0.55 - _SCALE * p[..., 1], p[..., 2]), axis=-1)


def _floor(draw: ImageDraw.ImageDraw, view: np.ndarray, centre: np.ndarray) -> None:
    lo = np.floor(centre[:2] - 2.0)
    for k in range(5):
        for axis in range(2):
            a = lo.copy()
            a[axis] += k
            b = a.copy()
            b[1 - axis] += 4.0
            ends = _project(np.array([[*a, 0.0], [*b, 0.0]]), view, centre)
            draw.line([tuple(ends[0, :2]), tuple(ends[1, :2])], fill=(205, 205, 205), width=1)


def _mesh(draw: ImageDraw.ImageDraw, row: SheetRow, frame: int, view: np.ndarray, centre: np.ndarray) -> None:
    assert row.vertices is not None and row.faces is not None
    v = _project(row.vertices[frame], view, centre)
    world = row.vertices[frame]
    tri = row.faces
    normal = np.cross(world[tri[:, 1]] - world[tri[:, 0]], world[tri[:, 2]] - world[tri[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
    facing = normal @ view[2] < 0
    light = np.clip(-(normal @ (0.6 * view[2] - 0.5 * view[1] + 0.3 * view[0])), 0.0, 1.0)
    order = np.argsort(-v[tri, 2].mean(axis=1))
    side = row.vertex_side[tri[:, 0]] if row.vertex_side is not None else np.zeros(len(tri), dtype=int)
    base = np.array([[200, 190, 180], [150, 170, 215], [215, 160, 150]], dtype=np.float64)
    for f in order:
        if not facing[f]:
            continue
        colour = tuple(int(c) for c in base[side[f]] * (0.35 + 0.65 * light[f]))
        draw.polygon([tuple(v[i, :2]) for i in tri[f]], fill=colour)


def _sticks(draw: ImageDraw.ImageDraw, joints: np.ndarray, view: np.ndarray, centre: np.ndarray) -> None:
    p = _project(joints, view, centre)
    for joint, parent in enumerate(SMPL_PARENTS[:22]):
        if parent < 0:
            continue
        colour = (40, 80, 200) if joint in _LEFT else (200, 50, 40) if joint in _RIGHT else (40, 40, 40)
        draw.line([tuple(p[parent, :2]), tuple(p[joint, :2])], fill=colour, width=3)
    head = p[15, :2]
    draw.ellipse([head[0] - 7, head[1] - 7, head[0] + 7, head[1] + 7], outline=(40, 40, 40), width=2)


def _active_frames(joints: np.ndarray, count: int) -> np.ndarray:
    """`count` frames spread over where the body moves (root-relative joint speed above 10 % of its peak),
    so short actions inside a clip are not missed."""
    relative = joints[:, :22] - joints[:, :1]
    speed = np.linalg.norm(np.diff(relative, axis=0), axis=-1).sum(axis=1) + np.linalg.norm(
        np.diff(joints[:, 0], axis=0), axis=-1
    )
    active = np.flatnonzero(speed > 0.1 * speed.max())
    first, last = (active[0], active[-1] + 1) if len(active) else (0, len(joints) - 1)
    return np.linspace(first, last, count).round().astype(int)


def render(
    rows: Sequence[SheetRow],
    path: Path,
    *,
    title: str,
    columns: int = 6,
    yaw_deg: float = 240.0,
    pitch_deg: float = 12.0,
) -> Path:
    """Write a PNG: one row per body, `columns` frames evenly spread over each clip."""
    view = _view(yaw_deg, pitch_deg)
    header = 18
    sheet = Image.new("RGB", (columns * _CELL, len(rows) * (_CELL + header) + header), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    draw.text((6, 3), title, fill=(0, 0, 0))
    for r, row in enumerate(rows):
        top = header + r * (_CELL + header)
        draw.text((6, top + 2), row.label, fill=(60, 60, 60))
        frames = _active_frames(row.joints, columns)
        for c, frame in enumerate(frames):
            cell = Image.new("RGB", (_CELL, _CELL), (250, 250, 250))
            cell_draw = ImageDraw.Draw(cell)
            centre = row.joints[frame, 0] * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, 0.9])
            _floor(cell_draw, view, centre)
            trail = _project(row.joints[: frame + 1, [7, 8], :], view, centre)
            for side, colour in ((0, (120, 150, 230)), (1, (230, 140, 120))):
                points = [tuple(q[:2]) for q in trail[:, side]]
                if len(points) > 1:
                    cell_draw.line(points, fill=colour, width=1)
            if row.vertices is not None:
                _mesh(cell_draw, row, frame, view, centre)
            else:
                _sticks(cell_draw, row.joints[frame], view, centre)
            cell_draw.text((4, _CELL - 14), f"t={frame / 20:.1f}s", fill=(90, 90, 90))
            sheet.paste(cell, (c * _CELL, top + header))
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.quantize(colors=96, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path


SHEET_BODIES = (
    ("short female (b0 -2)", Shape("female", (-2.0, 0, 0, 0, 0, 0, 0, 0, 0, 0))),
    ("average male (b = 0)", Shape("male")),
    ("tall heavy male (b0 +2, b1 +2)", Shape("male", (2.0, 2.0, 0, 0, 0, 0, 0, 0, 0, 0))),
)
_SHEET_SECONDS = {"sit_stand": 6.0, "lunge": 5.0, "stretch": 6.0, "walk": 4.0, "dance": 6.0}


def _vertex_sides(body: BodyModel) -> np.ndarray:
    dominant = np.argmax(body.weights.numpy(), axis=1)
    return np.where(np.isin(dominant, list(_LEFT)), 1, np.where(np.isin(dominant, list(_RIGHT)), 2, 0))


def family_sheets(out_dir: Path, *, seed: int = 0, columns: int = 6) -> list[Path]:
    """One contact sheet per action family: the same action (same random stream) on three bodies."""
    from odoriko_core.data.corpus.dance import dance
    from odoriko_core.data.corpus.generate import ALL_FAMILIES, FAMILIES
    from odoriko_core.data.corpus.music import track
    from odoriko_core.data.corpus.solve import solve
    from odoriko_core.data.corpus.subject import make_subject
    from odoriko_core.motion import MOTION_FPS, MotionClip, clip_vertices

    paths = []
    for family in ALL_FAMILIES:
        frames = int(_SHEET_SECONDS.get(family, 4.0) * MOTION_FPS)
        rows = []
        for label, shape in SHEET_BODIES:
            subject = make_subject(shape)
            rng = np.random.default_rng([seed, ALL_FAMILIES.index(family)])
            if family == "dance":
                music = track("happy_electronic_1")
                beats = music.dance_beats()[music.dance_beats() < frames]
                segment = dance(rng, subject, frames=frames, fps=MOTION_FPS, beats=beats, bpm=120.0)
            else:
                segment = FAMILIES[family].generate(rng, subject, frames=frames, fps=MOTION_FPS)
            solved = solve(segment, subject.rig, fps=MOTION_FPS)
            body = BodyModel.load(shape.gender)
            clip = MotionClip(solved.global_orient, solved.body_pose, solved.transl, shape)
            vertices = clip_vertices(clip, body).numpy()
            words = ", ".join(f"{k} {v}" for k, v in segment.words.items() if v)
            rows.append(SheetRow(f"{label}: {words}", solved.pose.positions, vertices, body.faces, _vertex_sides(body)))
        path = render(rows, Path(out_dir) / f"{family}.png", title=f"{family} (seed {seed})", columns=columns)
        paths.append(path)
    return paths


if __name__ == "__main__":
    import sys

    for written in family_sheets(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/images/corpus")):
        print(written)
