"""2D body proportions from keypoints: invariant to where and how large the body is, sensitive to its build."""

from __future__ import annotations

import torch

from odoriko_core.model.proportions import NUM_PROPORTIONS, SEGMENTS, keypoint_proportions
from odoriko_core.skeleton import OPENPOSE18_NAMES

J = {name: index for index, name in enumerate(OPENPOSE18_NAMES)}


def standing(*, hip_half_width: float = 0.12, frames: int = 6) -> torch.Tensor:
    """(1, T, 54) a front-facing figure (image y down), every joint seen, swaying a little sideways."""
    points = {
        "nose": (0.0, -0.75),
        "neck": (0.0, -0.6),
        "right_ear": (-0.06, -0.77),
        "left_ear": (0.06, -0.77),
        "right_eye": (-0.03, -0.78),
        "left_eye": (0.03, -0.78),
        "right_shoulder": (-0.18, -0.6),
        "left_shoulder": (0.18, -0.6),
        "right_elbow": (-0.2, -0.3),
        "left_elbow": (0.2, -0.3),
        "right_wrist": (-0.2, -0.05),
        "left_wrist": (0.2, -0.05),
        "right_hip": (-hip_half_width, 0.0),
        "left_hip": (hip_half_width, 0.0),
        "right_knee": (-0.12, 0.45),
        "left_knee": (0.12, 0.45),
        "right_ankle": (-0.12, 0.9),
        "left_ankle": (0.12, 0.9),
    }
    joints = torch.zeros(frames, 18, 3)
    for name, (x, y) in points.items():
        joints[:, J[name]] = torch.tensor([x, y, 0.9])
    joints[:, :, 0] += torch.linspace(-0.1, 0.1, frames)[:, None]
    return joints.flatten(1)[None]


def test_ratios_of_a_known_figure() -> None:
    features = keypoint_proportions(standing(), torch.ones(1, 6, dtype=torch.bool))[0]
    assert features.shape == (NUM_PROPORTIONS,)
    torso = 0.6  # neck (y −0.6) to mid-hip (y 0)
    shoulders, hips = SEGMENTS.index(("right_shoulder", "left_shoulder")), SEGMENTS.index(("right_hip", "left_hip"))
    assert abs(features[shoulders] - 0.36 / torso) < 1e-6 and abs(features[hips] - 0.24 / torso) < 1e-6
    assert abs(features[-1] - 0.24 / 0.36) < 1e-6  # hip / shoulder width


def test_invariant_to_translation_and_scale_and_padding() -> None:
    tokens = standing()
    mask = torch.ones(1, 6, dtype=torch.bool)
    moved = tokens.unflatten(-1, (18, 3)).clone()
    moved[..., :2] = moved[..., :2] * 0.4 + 0.1
    padded = torch.cat([moved.flatten(2), torch.randn(1, 3, 54)], dim=1)
    padded_mask = torch.cat([mask, torch.zeros(1, 3, dtype=torch.bool)], dim=1)
    torch.testing.assert_close(keypoint_proportions(padded, padded_mask), keypoint_proportions(tokens, mask))


def test_wider_hips_and_unseen_joints() -> None:
    mask = torch.ones(1, 6, dtype=torch.bool)
    narrow, wide = (keypoint_proportions(standing(hip_half_width=w), mask)[0] for w in (0.1, 0.14))
    assert wide[-1] > narrow[-1] and wide[1] > narrow[1]
    blind = standing().unflatten(-1, (18, 3)).clone()
    blind[:, :, J["left_hip"]] = 0.0  # never seen: no torso either, so every torso ratio is unknown (0)
    features = keypoint_proportions(blind.flatten(2), mask)[0]
    assert torch.all(features[:-1] == 0) and features[-1] == 0
    blind[:, 2, J["left_hip"]] = torch.tensor([0.12, 0.0, 0.9])  # seen on one frame: that frame counts
    assert torch.all(keypoint_proportions(blind.flatten(2), mask)[0] > 0)
