"""The studio's camera framing: every place the bodies reach stays in view."""

from __future__ import annotations

import numpy as np


def test_the_path_camera_keeps_every_step_of_a_walk_in_view() -> None:
    """A walk towards the viewer, one across and a long one: each pelvis position, and a head above it,
    lies within 30° of the camera's axis, a margin inside viser's default field of view."""
    from studio.scene import lane_offsets, path_camera_pose

    frames = np.linspace(0.0, 1.0, 120)[:, None]
    walks = [
        frames * np.array([0.0, 6.0, 0.0]) + np.array([0.0, 0.0, 0.95]),
        frames * np.array([-4.0, 1.0, 0.0]) + np.array([0.0, 0.0, 0.95]),
        frames * np.array([2.0, 12.0, 0.0]) + np.array([0.0, 0.0, 0.95]),
    ]
    for count in (1, 3):
        paths = [walk + offset for walk in walks[:count] for offset in lane_offsets(count)[:1]]
        position, look_at = (np.asarray(v) for v in path_camera_pose(paths))
        axis = (look_at - position) / np.linalg.norm(look_at - position)
        for path in paths:
            for point in (*path, *(path + [0.0, 0.0, 0.8])):
                direction = (point - position) / np.linalg.norm(point - position)
                assert np.degrees(np.arccos(np.clip(direction @ axis, -1, 1))) < 30.0, (count, point)
