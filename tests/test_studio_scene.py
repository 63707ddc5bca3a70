"""The input board behind an estimated body: limbs drawn where the keypoints are, upright and mirrored
as a viewer facing the bodies sees them."""

from __future__ import annotations

import numpy as np

from odoriko_core.skeleton import OPENPOSE18_LIMBS, OPENPOSE18_NAMES
from studio.scene import BOARD_HEIGHT_M, board_segments


def test_board_segments_place_each_limb_and_collapse_unseen_ones() -> None:
    keypoints = np.zeros((2, 18, 3))
    neck, shoulder, elbow = (OPENPOSE18_NAMES.index(n) for n in ("neck", "right_shoulder", "right_elbow"))
    keypoints[1, neck] = (0.0, -0.3, 0.9)  # high in the image: y down
    keypoints[1, shoulder] = (-0.1, -0.25, 0.8)  # left in the image
    keypoints[1, elbow] = (-0.15, 0.0, 0.01)  # below the confidence floor: unseen
    segments = board_segments(keypoints, 1)
    neck_to_shoulder = segments[OPENPOSE18_LIMBS.index((neck, shoulder))]
    np.testing.assert_allclose(neck_to_shoulder[0], [0.0, 0.0, 0.8 * BOARD_HEIGHT_M])
    np.testing.assert_allclose(neck_to_shoulder[1], [0.1 * BOARD_HEIGHT_M, 0.0, 0.75 * BOARD_HEIGHT_M])  # world +x
    assert np.all(segments[OPENPOSE18_LIMBS.index((shoulder, elbow))] == 0)
    assert np.all(board_segments(keypoints, 0) == 0)  # a frame with nobody seen draws nothing
    np.testing.assert_array_equal(board_segments(keypoints, 99), segments)  # past the end: the last frame
