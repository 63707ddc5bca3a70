"""A generated walk before and after the contact cleanup, seen from the side at floor level.

One prompt, one body, one seed: `generate(..., raw=True)` (the network's output) and the default (the
cleanup on), from the same noise. For each, close-ups of the feet at mid-stance against the floor line,
and both feet's paths: the lowest vertex of each foot (height, magnified) against its forward position,
a dot a frame. A planted foot is a cluster of dots on the floor line; a floating one sits above it; a
skating one smears along it (the ringed dots slide faster than 2.5 cm/frame while flat).

    python benchmarks/floor_figure.py --out docs/images/floor_walk.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from PIL import Image, ImageDraw

from odoriko_core.body import BodyModel, Shape
from odoriko_core.motion import MotionClip, clip_joints, clip_vertices
from odoriko_core.motion.contacts import ANKLES, TOES, FootContacts, foot_contacts, foot_vertex_ids, stances
from odoriko_core.motion.physical import SKATE_SPEED, physical_measures
from odoriko_core.pipeline import Odoriko

PROMPT = "a person walks forward"
SHAPE = Shape("male", betas=(2.0, 1.0) + (0.0,) * 8)
FRAMES = 160
WIDTH = 1000
CELLS = 4
CELL_HEIGHT = 150
CELL_SCALE = 800.0  # px per metre in the close-ups
SHOWN_BELOW = 0.16  # m: faces lower than this are drawn in the close-ups
LEG_HALF_WIDTH = 0.09  # m either side of the standing ankle: its foot, not the other
LEG_HALF_LENGTH = 0.25  # m before and behind it
CHART_HEIGHT = 170
CHART_TOP_CM = 6.5
FOOT_COLOURS = ((60, 100, 210), (210, 70, 50))  # left, right
FLOOR = (150, 20, 20)


def _direction(joints: np.ndarray) -> np.ndarray:
    """The walk's ground-plane direction: the pelvis's first frame to its last."""
    travel = joints[-1, 0, :2] - joints[0, 0, :2]
    return travel / max(float(np.linalg.norm(travel)), 1e-9)


def _stance_frames(contacts: FootContacts) -> list[tuple[int, int]]:
    """`CELLS` (frame, foot) at mid-stance of a flat foot, from the middle of the clip."""
    middles = sorted(((a + b) // 2, foot) for foot in (0, 1) for a, b in stances(contacts.flat[:, foot], min_frames=3))
    start = max(0, len(middles) // 2 - CELLS // 2)
    return middles[start : start + CELLS]


def _close_up(
    vertices: np.ndarray, faces: np.ndarray, side: np.ndarray, direction: np.ndarray, foot: np.ndarray
) -> tuple[Image.Image, ImageDraw.ImageDraw]:
    """One cell: the standing leg below the knee at one frame, from the side, over the floor (grey)."""
    cell = Image.new("RGB", (WIDTH // CELLS, CELL_HEIGHT), (252, 252, 252))
    draw = ImageDraw.Draw(cell)
    lateral = np.array([-direction[1], direction[0], 0.0])
    floor_y = CELL_HEIGHT - 30
    draw.rectangle([0, floor_y, cell.width, CELL_HEIGHT], fill=(215, 215, 215))
    u = 0.3 * cell.width + CELL_SCALE * (vertices[:, :2] @ direction - foot[:2] @ direction)
    v = floor_y - CELL_SCALE * vertices[:, 2]
    offset = vertices - foot
    near = (
        (vertices[:, 2] < SHOWN_BELOW)
        & (np.abs(offset @ lateral) < LEG_HALF_WIDTH)
        & (np.abs(offset[:, :2] @ direction) < LEG_HALF_LENGTH)
    )
    shown = faces[near[faces].all(axis=1)]
    normal = np.cross(vertices[shown[:, 1]] - vertices[shown[:, 0]], vertices[shown[:, 2]] - vertices[shown[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
    light = np.clip(-(normal @ (0.7 * lateral - 0.5 * np.array([0.0, 0.0, 1.0]))), 0.0, 1.0)
    base = np.array([[200, 190, 180], [150, 170, 215], [215, 160, 150]], dtype=np.float64)
    for f in np.argsort(-(vertices[shown] @ lateral).mean(axis=1)):
        if normal[f] @ lateral < 0:
            colour = tuple(int(c) for c in base[side[shown[f, 0]]] * (0.4 + 0.6 * light[f]))
            draw.polygon([(u[i], v[i]) for i in shown[f]], fill=colour)
    draw.line([(0, floor_y), (cell.width, floor_y)], fill=FLOOR, width=1)
    return cell, draw


def _paths(draw: ImageDraw.ImageDraw, top: int, contacts: FootContacts, forward: np.ndarray, span) -> None:
    """Both feet's lowest vertex against their forward position, the floor at 0 cm."""
    left, right = span
    scale_x = (WIDTH - 60) / (right - left)
    scale_y = (CHART_HEIGHT - 30) / (CHART_TOP_CM + 1.0)
    floor_y = top + CHART_HEIGHT - 15 - scale_y * 1.0

    def y(height_m: np.ndarray) -> np.ndarray:
        return floor_y - scale_y * np.clip(100 * height_m, -1.0, CHART_TOP_CM)

    for cm in (2, 4, 6):
        draw.line([(50, y(np.array(cm / 100))), (WIDTH - 10, y(np.array(cm / 100)))], fill=(225, 225, 225))
        draw.text((8, float(y(np.array(cm / 100))) - 6), f"{cm} cm", fill=(120, 120, 120))
    draw.line([(50, floor_y), (WIDTH - 10, floor_y)], fill=FLOOR, width=2)
    draw.text((8, floor_y - 6), "floor", fill=FLOOR)
    for foot in (0, 1):
        xs = 50 + scale_x * (forward[:, foot] - left)
        ys = y(contacts.sole_height[:, foot])
        draw.line(list(zip(xs, ys, strict=True)), fill=tuple(int(0.5 * c + 127) for c in FOOT_COLOURS[foot]), width=1)
        for t in range(len(xs)):
            r = 3 if contacts.flat[t, foot] else 1.5
            draw.ellipse([xs[t] - r, ys[t] - r, xs[t] + r, ys[t] + r], fill=FOOT_COLOURS[foot])
            if contacts.flat[t, foot] and contacts.speed[t, foot] > SKATE_SPEED:
                draw.ellipse([xs[t] - 6, ys[t] - 6, xs[t] + 6, ys[t] + 6], outline=(0, 0, 0), width=1)


def figure(model: Odoriko, out: Path, *, seed: int) -> Path:
    body = BodyModel.load(SHAPE.gender)
    clips: dict[str, MotionClip] = {}
    for label, raw in (("raw (--raw)", True), ("cleaned (default)", False)):
        (clips[label],) = model.generate(text=PROMPT, shapes=[SHAPE], num_frames=FRAMES, seed=seed, raw=raw)
    left_ids, right_ids = foot_vertex_ids(body)
    side = np.zeros(body.data.v_template.shape[0], dtype=int)
    side[left_ids], side[right_ids] = 1, 2
    data = {}
    for label, clip in clips.items():
        joints = clip_joints(clip, body).numpy()
        contacts = foot_contacts(clip, body, joints=joints)
        data[label] = (clip, joints, contacts)
    first_joints = data["raw (--raw)"][1]
    direction = _direction(first_joints)
    feet = {label: ((j[:, ANKLES, :2] + j[:, TOES, :2]) / 2) @ direction for label, (_, j, _) in data.items()}
    span = (min(f.min() for f in feet.values()) - 0.1, max(f.max() for f in feet.values()) + 0.1)
    frames = _stance_frames(data["raw (--raw)"][2])
    header = 20
    block = header + CELL_HEIGHT + CHART_HEIGHT
    sheet = Image.new("RGB", (WIDTH, header + 2 * block), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    draw.text(
        (6, 4),
        f'"{PROMPT}", {SHAPE.gender} b0 {SHAPE.betas[0]:+g} b1 {SHAPE.betas[1]:+g}, seed {seed}, same noise; '
        "feet at mid-stance, then each foot's lowest vertex along the walk (big dots: flat on the floor; "
        "rings: sliding > 2.5 cm/frame)",
        fill=(0, 0, 0),
    )
    joints_by_label = {label: joints for label, (_, joints, _) in data.items()}
    for row, (label, (clip, _, contacts)) in enumerate(data.items()):
        top = header + row * block
        measures = physical_measures(clip, body)
        draw.text(
            (6, top + 4),
            f"{label}: float {measures.float_cm:.1f} cm, hover {100 * measures.hover:.0f} %, "
            f"skate {100 * measures.skate:.0f} % of flat-foot frames, lowest vertex {measures.penetration_cm:+.1f} cm",
            fill=(0, 0, 0),
        )
        vertices = clip_vertices(clip, body).numpy()
        for k, (frame, foot) in enumerate(frames):
            ankle = joints_by_label[label][frame, ANKLES[foot]]
            cell, cell_draw = _close_up(vertices[frame], body.faces, side, direction, ankle)
            height = 100 * contacts.sole_height[frame, foot]
            cell_draw.text((4, CELL_HEIGHT - 16), f"t={frame / clip.fps:.2f}s  sole {height:+.1f} cm", fill=(0, 0, 0))
            sheet.paste(cell, (k * (WIDTH // CELLS), top + header))
        _paths(draw, top + header + CELL_HEIGHT, contacts, feet[label], span)
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.quantize(colors=64, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="docs/images/floor_walk.png")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(figure(Odoriko.from_pretrained(args.checkpoint), Path(args.out), seed=args.seed))


if __name__ == "__main__":
    main()
