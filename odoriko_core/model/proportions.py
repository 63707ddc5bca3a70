"""Body proportions read off a window of 2D keypoints: the estimator's direct cue for gender and β.

Box-normalised keypoints keep a body's proportions only as ratios (the box removes absolute size), and a
segment's 2D length shrinks as it turns from the camera. Each feature is therefore a ratio of sums over
the frames where both segments are seen, Σ_t |a_t| / Σ_t |b_t|: frames that show more of the body weigh
more, one side-on frame cannot blow the ratio up, and translating or scaling the keypoints changes
nothing. Hip over shoulder width turns with the body as a whole, so that ratio hardly depends on the
view; it is the strongest single gender cue in the corpus (docs/training-notebook.md). The attention stack could
learn these ratios, but in the demo run it did not (its shape heads stayed at chance for 800 steps),
while a hand-made ratio alone tells gender apart for 0.82 of held-out clips.
"""

from __future__ import annotations

import torch
from torch import Tensor

from odoriko_core.skeleton import NUM_OPENPOSE_JOINTS, OPENPOSE18_NAMES

__all__ = ["NUM_PROPORTIONS", "keypoint_proportions"]

_J = {name: index for index, name in enumerate(OPENPOSE18_NAMES)}

SEGMENTS: tuple[tuple[str, str], ...] = (
    ("right_shoulder", "left_shoulder"),
    ("right_hip", "left_hip"),
    ("right_shoulder", "right_elbow"),
    ("left_shoulder", "left_elbow"),
    ("right_elbow", "right_wrist"),
    ("left_elbow", "left_wrist"),
    ("right_hip", "right_knee"),
    ("left_hip", "left_knee"),
    ("right_knee", "right_ankle"),
    ("left_knee", "left_ankle"),
    ("nose", "neck"),
    ("right_ear", "left_ear"),
)
"""Each segment is divided by the torso (neck to mid-hip); the widths are also divided by each other."""

NUM_PROPORTIONS = len(SEGMENTS) + 1
_FIRST = torch.tensor([_J[a] for a, _ in SEGMENTS])
_SECOND = torch.tensor([_J[b] for _, b in SEGMENTS])
_MAX_RATIO = 4.0


def _ratio_of_sums(numerator: Tensor, denominator: Tensor, seen: Tensor) -> Tensor:
    """Σ_t seen·a / Σ_t seen·b over axis 1, 0 where no frame sees both (B, T, S) -> (B, S)."""
    top = (numerator * seen).sum(dim=1)
    bottom = (denominator * seen).sum(dim=1)
    ratio = torch.where(bottom > 0, top / bottom.clamp_min(1e-6), 0.0)
    return ratio.clamp(0.0, _MAX_RATIO)


def keypoint_proportions(keypoints: Tensor, frame_mask: Tensor) -> Tensor:
    """(B, T, 54) box-normalised OpenPose-18 tokens (x, y, confidence per joint; an unseen joint is all
    zero) and (B, T) frame mask -> (B, NUM_PROPORTIONS) segment / torso ratios, then hip / shoulder width."""
    batch, frames, dim = keypoints.shape
    if dim != NUM_OPENPOSE_JOINTS * 3 or frame_mask.shape != (batch, frames):
        raise ValueError(f"keypoints must be (B, T, 54) with a (B, T) mask, got {tuple(keypoints.shape)}")
    joints = keypoints.float().unflatten(-1, (NUM_OPENPOSE_JOINTS, 3))
    xy, seen = joints[..., :2], (joints[..., 2] > 0) & frame_mask[..., None]
    lengths = (xy[:, :, _FIRST] - xy[:, :, _SECOND]).norm(dim=-1)
    segment_seen = seen[:, :, _FIRST] & seen[:, :, _SECOND]

    hips = (_J["right_hip"], _J["left_hip"])
    mid_hip = xy[:, :, hips].mean(dim=2)
    torso = (xy[:, :, _J["neck"]] - mid_hip).norm(dim=-1)
    torso_seen = seen[:, :, _J["neck"]] & seen[:, :, hips[0]] & seen[:, :, hips[1]]

    both = (segment_seen & torso_seen[..., None]).float()
    per_torso = _ratio_of_sums(lengths, torso[..., None].expand_as(lengths), both)
    widths_seen = (segment_seen[:, :, 0] & segment_seen[:, :, 1]).float()[..., None]
    hip_per_shoulder = _ratio_of_sums(lengths[:, :, 1:2], lengths[:, :, 0:1], widths_seen)
    return torch.cat([per_torso, hip_per_shoulder], dim=-1)
