"""Where the studio's camera stands: framing the row or every place it reaches, preset views (front,
side, top), following the row as it travels, and a near-orthographic lens for measuring.

viser 1.1.1 has only a perspective camera, so "orthographic" is the usual stand-in: a 5° field of view
from far enough away that the row fills the view. Two points 1 m apart in depth then differ in scale by
`(D + 0.5) / (D - 0.5)`: 2.6 % at the 39 m a row of three needs, against 21 % at the 5.2 m the default
lens frames it from; `near_orthographic_scale_error` computes it for any pose (tests/test_studio_camera.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser

from studio.stage.scene import SPACING_M, lane_offsets

VIEWS = ("Frame all", "Frame selected", "Front", "Side", "Top", "Follow")
"""Frame all: the front, pulled back until every place the bodies reach is in view (a walk's last step
too); Frame selected, the same for the selected body alone. Front, side and top look along the world
axes at the whole extent. Follow keeps the front view's offset from the row's centre as it travels."""
DEFAULT_FOV = np.radians(75.0)
"""viser's own initial field of view, which the framing views were fitted to."""
NARROW_FOV = np.radians(5.0)
EYE_HEIGHT_M = 0.95
"""Where the views look: about a standing body's hips, so the whole body is centred."""
PANEL_SHIFT = 0.2
"""How far left of the window's centre the preset views put the row's centre, as a share of the view's
half-width: the control panel covers the window's right side, and a row framed on the whole window left
its last body under it."""


@dataclass(frozen=True)
class CameraPose:
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov: float = DEFAULT_FOV
    """Vertical field of view, radians."""


def camera_pose(count: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) seeing a row of `count` bodies from the front, off-centre so that the control
    panel (on the right, where world −x shows) hides none of them."""
    width = max(count - 1, 0) * SPACING_M + 1.0
    distance = max(3.6, (width + 1.2) / 1.05)  # about 1.05 m of view per metre away, left of the panel
    shift = -0.2 * distance
    return (shift, distance, 1.5), (shift, 0.0, EYE_HEIGHT_M)


def path_camera_pose(paths: Sequence[np.ndarray]) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) seeing every point of the bodies' ground paths ((T, 3) world pelvis positions
    each) from the front: a walk that travels stays in view from its first frame to its last."""
    points = np.concatenate([np.asarray(path, dtype=np.float64)[:, :2] for path in paths])
    low, high = points.min(axis=0) - 0.6, points.max(axis=0) + 0.6  # half a body around the pelvis
    centre = (low + high) / 2
    extent = float(max(high[0] - low[0], (high[1] - low[1]) * 0.8, 1.6))
    distance = max(3.6, (extent + 1.2) / 1.05)
    shift = -0.2 * distance
    return (centre[0] + shift, high[1] + distance, 1.5 + 0.15 * extent), (centre[0] + shift, centre[1], EYE_HEIGHT_M)


def view_pose(view: str, paths: Sequence[np.ndarray], *, count: int, narrow: bool = False) -> CameraPose:
    """The camera for one of `VIEWS` over the bodies' pelvis paths (or their lanes, when none moved yet);
    `narrow` trades the default lens for the near-orthographic one, from as far as it needs."""
    if not paths:
        paths = [np.array([[x, 0.0, EYE_HEIGHT_M]]) for x in lane_offsets(count)[:, 0]]
    points = np.concatenate([np.asarray(path, dtype=np.float64) for path in paths])
    low, high = points.min(axis=0) - 0.6, points.max(axis=0) + 0.6
    centre = (low + high) / 2
    size = high - low
    fov = NARROW_FOV if narrow else DEFAULT_FOV
    if view in ("Frame all", "Frame selected", "Follow") and not narrow:
        position, look_at = path_camera_pose(paths)
        return CameraPose(position, look_at, fov)
    if view == "Side":
        across, height, axis = size[1], 2.0, np.array([1.0, 0.0, 0.0])
    elif view == "Top":
        across, height, axis = max(size[0], size[1]), max(size[0], size[1]) * 0.75, np.array([0.0, 0.01, 1.0])
    else:  # front, and the framing views through the narrow lens
        across, height, axis = size[0], 2.0, np.array([0.0, 1.0, 0.0])
    axis = axis / np.linalg.norm(axis)
    half = 1.3 * (max(across / 1.6, height) / 2 + 0.2)  # a 16:10 view, fit the wider way, room for the panel
    depth = float(np.abs(size @ axis))  # the row's extent along the view: the eye stands outside it
    distance = half / np.tan(fov / 2) + depth / 2
    right = np.cross(-axis, [0.0, 0.0, 1.0])  # the screen's right, where the control panel is
    right /= np.linalg.norm(right)
    target = np.array([centre[0], centre[1], EYE_HEIGHT_M]) + PANEL_SHIFT * 1.6 * half * right
    eye = target + axis * distance
    return CameraPose(tuple(eye.tolist()), tuple(target.tolist()), fov)  # type: ignore[arg-type]


def follow_pose(pose: CameraPose, *, start_centre: np.ndarray, centre: np.ndarray) -> CameraPose:
    """`pose` moved with the row's centre over the floor, from where it was at the first frame."""
    shift = np.array([centre[0] - start_centre[0], centre[1] - start_centre[1], 0.0])
    return CameraPose(
        tuple((np.asarray(pose.position) + shift).tolist()),  # type: ignore[arg-type]
        tuple((np.asarray(pose.look_at) + shift).tolist()),  # type: ignore[arg-type]
        pose.fov,
    )


def near_orthographic_scale_error(pose: CameraPose, *, depth_m: float = 1.0) -> float:
    """How much larger a thing `depth_m` nearer looks than one as far behind the target, as a fraction."""
    distance = float(np.linalg.norm(np.asarray(pose.position) - np.asarray(pose.look_at)))
    return (distance + depth_m / 2) / (distance - depth_m / 2) - 1.0


def apply(client: viser.ClientHandle, pose: CameraPose) -> None:
    """Move a tab's camera; a tab whose browser has not reported its camera yet keeps its own."""
    if client.camera.update_timestamp == 0.0:
        return
    with client.atomic():
        client.camera.fov = float(pose.fov)
        client.camera.position = pose.position
        client.camera.look_at = pose.look_at
