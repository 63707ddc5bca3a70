import math
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import smooth_turning_clip

from odoriko_core.body import BodyModel, Shape
from odoriko_core.motion import (
    ESTIMATION_MOTION_DIM,
    MOTION_DIM,
    MotionClip,
    MotionStats,
    append_camera_root,
    canonicalize,
    clip_joints,
    clip_vertices,
    decode,
    encode,
    ground,
)
from odoriko_core.rotations import axis_angle_to_matrix, matrix_to_axis_angle, rotation_about_z


@pytest.fixture()
def body(toy_smpl_dir: Path) -> BodyModel:
    return BodyModel.load("male", smpl_dir=toy_smpl_dir)


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    relative = axis_angle_to_matrix(torch.as_tensor(a)).transpose(-1, -2) @ axis_angle_to_matrix(torch.as_tensor(b))
    return float(matrix_to_axis_angle(relative).norm(dim=-1).max())


def test_encode_decode_reproduces_parameters_and_joints(body: BodyModel) -> None:
    clip = smooth_turning_clip()
    features, start = encode(clip, body)
    assert features.shape == (196, MOTION_DIM) == (196, 136)
    decoded = decode(features, shape=clip.shape, body=body, start=start)
    assert rotation_error(decoded.global_orient, clip.global_orient) < 1e-5
    assert rotation_error(decoded.body_pose, clip.body_pose) < 1e-5
    assert np.max(np.abs(decoded.transl - clip.transl)) < 1e-5
    assert torch.max(torch.abs(clip_joints(decoded, body) - clip_joints(clip, body))) < 1e-5


def test_canonical_start_round_trips_up_to_a_ground_plane_transform(body: BodyModel) -> None:
    clip = smooth_turning_clip(seed=1)
    canonical = canonicalize(clip, body)
    features, start = encode(canonical, body)
    assert abs(start.x) < 1e-9 and abs(start.y) < 1e-9 and abs(start.heading) < 1e-9
    decoded = decode(features, shape=clip.shape, body=body)  # default start: origin, heading 0
    original_joints, decoded_joints = clip_joints(clip, body), clip_joints(decoded, body)
    assert torch.max(torch.abs(decoded_joints - clip_joints(canonical, body))) < 1e-5
    assert torch.max(torch.abs(decoded_joints[..., 2] - original_joints[..., 2])) < 1e-5
    # The only difference from the original is one rotation about z and one planar shift.
    _, original_start = encode(clip, body)
    turn = rotation_about_z(torch.tensor(-original_start.heading, dtype=torch.float64))
    moved = (original_joints - torch.tensor([original_start.x, original_start.y, 0.0], dtype=torch.float64)) @ turn.T
    assert torch.max(torch.abs(moved - decoded_joints)) < 1e-5


def test_representation_is_invariant_to_where_the_body_stands(body: BodyModel) -> None:
    clip = smooth_turning_clip(seed=2)
    features, _ = encode(clip, body)
    canonical_features, _ = encode(canonicalize(clip, body), body)
    assert torch.max(torch.abs(features - canonical_features)) < 1e-9


def test_same_parameters_on_another_shape_move_the_joints(body: BodyModel) -> None:
    clip = smooth_turning_clip(seed=3, shape=Shape(gender="male"))
    taller = clip.with_shape(Shape(gender="male", betas=[2.0] * 10))
    assert torch.max(torch.abs(clip_joints(clip, body) - clip_joints(taller, body))) > 1e-3


def test_grounding_puts_the_lowest_vertex_on_the_floor(body: BodyModel) -> None:
    clip = smooth_turning_clip(seed=4, frames=30)
    for over in ("first_frame", "all_frames"):
        grounded = ground(clip, body, over=over)
        vertices = clip_vertices(grounded if over == "all_frames" else grounded.slice(0, 1), body)
        # `lowest_height` poses in float32: the floor is met to well within a micrometre, not to float64's 1e-15
        assert abs(float(vertices[..., 2].min())) < 1e-6
    with pytest.raises(ValueError, match="over"):
        ground(clip, body, over="sometimes")


def test_estimation_variant_appends_the_camera_root(body: BodyModel) -> None:
    clip = smooth_turning_clip(seed=5, frames=20)
    features, start = encode(clip, body)
    camera = axis_angle_to_matrix(torch.tensor([math.pi / 2, 0.1, 0.0], dtype=torch.float64))
    extended = append_camera_root(features, clip, camera)
    assert extended.shape == (20, ESTIMATION_MOTION_DIM) == (20, 142)
    decoded = decode(extended, shape=clip.shape, body=body, start=start)
    assert np.max(np.abs(decoded.transl - clip.transl)) < 1e-5


def test_statistics_save_and_load(tmp_path: Path, body: BodyModel) -> None:
    features = torch.stack([encode(smooth_turning_clip(seed=s, frames=40), body)[0] for s in range(3)]).float()
    mask = torch.ones(3, 40, dtype=torch.bool)
    mask[2, 20:] = False
    stats = MotionStats.from_features(features, mask=mask)
    assert torch.allclose(stats.denormalize(stats.normalize(features)), features, atol=1e-5)
    stats.save(tmp_path / "stats.safetensors")
    loaded = MotionStats.load(tmp_path / "stats.safetensors")
    assert torch.equal(loaded.mean, stats.mean) and torch.equal(loaded.std, stats.std)
    (tmp_path / "bad.safetensors").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a statistics file"):
        MotionStats.load(tmp_path / "bad.safetensors")


def test_bad_clips_and_features_raise(body: BodyModel) -> None:
    with pytest.raises(ValueError, match="body_pose"):
        MotionClip(global_orient=np.zeros((5, 3)), body_pose=np.zeros((5, 23, 3)), transl=np.zeros((5, 3)))
    with pytest.raises(ValueError, match="transl"):
        MotionClip(global_orient=np.zeros((5, 3)), body_pose=np.zeros((5, 21, 3)), transl=np.full((5, 3), np.nan))
    with pytest.raises(ValueError, match="features"):
        decode(torch.zeros(10, 135), shape=Shape(gender="male"), body=body)
    clip = smooth_turning_clip(frames=10, shape=Shape(gender="female"))
    with pytest.raises(ValueError, match="female"):
        encode(clip, body)
