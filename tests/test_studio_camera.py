"""The studio's camera framing: every place the bodies reach stays in view."""

from __future__ import annotations

import itertools

import numpy as np
import pytest


def test_the_path_camera_keeps_every_step_of_a_walk_in_view() -> None:
    """A walk towards the viewer, one across and a long one: each pelvis position, and a head above it,
    lies within 30° of the camera's axis, a margin inside viser's default field of view."""
    from studio.stage.camera import path_camera_pose
    from studio.stage.scene import lane_offsets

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


def test_preset_views_look_along_their_axes_at_the_row() -> None:
    from studio.stage.camera import view_pose

    for view, axis in (("Front", 1), ("Side", 0), ("Top", 2)):
        pose = view_pose(view, [], count=3)
        direction = np.asarray(pose.position) - np.asarray(pose.look_at)
        direction /= np.linalg.norm(direction)
        assert abs(direction[axis]) > 0.99, (view, direction)


def test_the_near_orthographic_lens_keeps_depth_scaling_small_and_the_row_in_view() -> None:
    """Through the 5° lens a metre of depth changes apparent size by under 3 % (the default framing: over
    20 %), and every body of a row of six, head to toe, stays inside the field of view."""
    from studio.stage.camera import NARROW_FOV, near_orthographic_scale_error, view_pose
    from studio.stage.scene import lane_offsets

    wide, narrow = view_pose("Front", [], count=6), view_pose("Front", [], count=6, narrow=True)
    assert narrow.fov == NARROW_FOV
    assert near_orthographic_scale_error(narrow) < 0.03 < 0.2 < near_orthographic_scale_error(wide)
    position, look_at = np.asarray(narrow.position), np.asarray(narrow.look_at)
    axis = (look_at - position) / np.linalg.norm(look_at - position)
    for x in lane_offsets(6)[:, 0]:
        for z in (0.0, 1.9):
            direction = np.array([x, 0.0, z]) - position
            direction /= np.linalg.norm(direction)
            assert np.arccos(np.clip(direction @ axis, -1, 1)) < NARROW_FOV * 1.6 / 2  # inside a 16:10 view


def test_follow_moves_the_camera_with_the_row() -> None:
    from studio.stage.camera import follow_pose, view_pose

    start = view_pose("Follow", [np.array([[0.0, 0.0, 0.95]])], count=1)
    moved = follow_pose(start, start_centre=np.array([0.0, 0.0, 0.95]), centre=np.array([1.5, 4.0, 0.9]))
    np.testing.assert_allclose(np.asarray(moved.position) - start.position, [1.5, 4.0, 0.0])
    np.testing.assert_allclose(np.asarray(moved.look_at) - start.look_at, [1.5, 4.0, 0.0])


def test_preset_views_stand_outside_the_row_and_keep_it_left_of_the_panel() -> None:
    """Side looks along the row, so its eye must be beyond the last body (it stood inside the first); in
    every preset view each body, head to toe, projects left of the control panel (the window's right 30 %)
    and inside the window."""
    from studio.stage.camera import view_pose
    from studio.stage.scene import lane_offsets

    for count in (1, 3, 6):
        lanes = lane_offsets(count)
        side = view_pose("Side", [], count=count)
        assert side.position[0] > lanes[:, 0].max() + 0.5, count
        for view in ("Front", "Side", "Top"):
            pose = view_pose(view, [], count=count)
            eye, target = np.asarray(pose.position), np.asarray(pose.look_at)
            forward = (target - eye) / np.linalg.norm(target - eye)
            right = np.cross(forward, [0.0, 0.0, 1.0])
            right /= np.linalg.norm(right)
            half_width = np.tan(pose.fov / 2) * 1.6
            for x, y, _ in lanes:
                for z in (0.0, 1.9):
                    relative = np.array([x, y, z]) - eye
                    screen_x = (relative @ right) / (relative @ forward) / half_width
                    assert -1.0 < screen_x < 0.4, (view, count, x, screen_x)


def test_lanes_widen_until_no_path_meets_its_neighbours() -> None:
    """Walkers that drift sideways crossed into each other's lanes at the fixed 1.2 m."""
    from odoriko_core.body import Shape
    from odoriko_core.motion import MotionClip
    from studio.stage.scene import BODY_WIDTH_M, MAX_SPACING_M, SPACING_M, lane_offsets, lane_spacing

    def drifting(sideways_m: float) -> MotionClip:
        transl = np.zeros((40, 3))
        transl[:, 0] = np.linspace(0.0, sideways_m, 40)
        transl[:, 1] = np.linspace(0.0, 3.0, 40)
        return MotionClip(
            global_orient=np.zeros((40, 3)), body_pose=np.zeros((40, 21, 3)), transl=transl, shape=Shape("female")
        )

    assert lane_spacing([None, None, None]) == SPACING_M
    assert lane_spacing([drifting(0.1), drifting(0.1)]) == SPACING_M
    clips = [drifting(-0.9), drifting(0.8), drifting(0.0)]  # the first drifts right, the second left
    spacing = lane_spacing(clips)
    assert spacing == pytest.approx(0.9 + 0.8 + BODY_WIDTH_M)
    offsets = lane_offsets(3, spacing=spacing)[:, 0]
    for left, right, (a, b) in zip(clips, clips[1:], itertools.pairwise(offsets), strict=False):
        nearest = (a + left.transl[:, 0]).min() - (b + right.transl[:, 0]).max()
        assert nearest >= BODY_WIDTH_M - 1e-9  # never closer than a body's width
    assert lane_spacing([drifting(-30.0), drifting(30.0)]) == MAX_SPACING_M
