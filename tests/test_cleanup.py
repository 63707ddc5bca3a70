"""Contact-aware grounding and foot locking (`motion.cleanup`), and the seams of long requests."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.corpus.jumps import jump
from odoriko_core.data.corpus.locomotion import locomotion
from odoriko_core.data.corpus.solve import solve
from odoriko_core.data.corpus.subject import make_subject
from odoriko_core.motion import MOTION_FPS, MotionClip, clip_joints
from odoriko_core.motion.cleanup import clean_contacts, lock_feet, lowest_heights, two_bone_ik
from odoriko_core.motion.contacts import ANKLES, TOES, foot_contacts, stances
from odoriko_core.pipeline import Odoriko
from odoriko_core.rotations import axis_angle_to_matrix

SHAPE = Shape("male", betas=(1.0, 0.5) + (0.0,) * 8)


@functools.lru_cache(maxsize=2)
def _corpus(family: str) -> MotionClip:
    subject = make_subject(SHAPE)
    rng = np.random.default_rng(5)
    if family == "walk":
        segment = locomotion(rng, subject, family="walk", frames=120, fps=MOTION_FPS)
    else:
        segment = jump(rng, subject, frames=70, fps=MOTION_FPS, forward=True)
    solved = solve(segment, subject.rig, fps=MOTION_FPS)
    return MotionClip(solved.global_orient, solved.body_pose, solved.transl, SHAPE)


@functools.cache
def _body() -> BodyModel:
    return BodyModel.load("male")


def _with(clip: MotionClip, *, transl: np.ndarray) -> MotionClip:
    return MotionClip(clip.global_orient, clip.body_pose, transl, clip.shape)


def _middles(clip: MotionClip) -> np.ndarray:
    joints = clip_joints(clip, _body()).numpy()
    return (joints[:, ANKLES, :2] + joints[:, TOES, :2]) / 2


def test_a_planted_foot_stays_within_a_centimetre_over_its_stance() -> None:
    clip = _corpus("walk")
    frames = np.arange(clip.num_frames)
    skating = clip.transl.copy()
    skating[:, :2] += 0.012 * np.stack((np.sin(frames / 3.0), np.cos(frames / 4.0)), axis=1)  # ~1 cm/frame slides
    slid = _with(clip, transl=skating)
    cleaned = clean_contacts(slid, _body())
    contacts = foot_contacts(slid, _body())
    before, after = _middles(slid), _middles(cleaned)
    worst_before = worst_after = 0.0
    for side in range(2):
        for start, stop in stances(contacts.flat[:, side], min_frames=4):
            for middles, worst in ((before, "before"), (after, "after")):
                stance = middles[start:stop, side]
                spread = float(np.linalg.norm(stance - np.median(stance, axis=0), axis=1).max())
                if worst == "before":
                    worst_before = max(worst_before, spread)
                else:
                    worst_after = max(worst_after, spread)
    assert worst_after < 0.01 < worst_before


def test_a_floating_clip_comes_back_to_the_floor_frame_by_frame() -> None:
    clip = _corpus("walk")
    floated = clip.transl.copy()
    floated[:, 2] += 0.03 + 0.01 * np.sin(np.arange(clip.num_frames) / 7.0)  # 2-4 cm, changing
    cleaned = clean_contacts(_with(clip, transl=floated), _body())
    contacts = foot_contacts(cleaned, _body())
    support = contacts.support_height[~contacts.flight]
    assert np.median(np.abs(support)) < 0.005 and np.abs(support).max() < 0.01
    assert lowest_heights(cleaned, _body()).min() > -0.005
    pop = lambda c: np.abs(np.diff(c.transl[:, 2], 2)).max()  # noqa: E731
    assert pop(cleaned) < pop(clip) + 0.005  # no vertical pop beyond the walk's own bob


def test_a_jump_keeps_its_flight() -> None:
    clip = _corpus("jump")
    cleaned = clean_contacts(clip, _body())
    flight = foot_contacts(clip, _body()).flight
    assert flight.sum() >= 5
    inside = np.flatnonzero(flight)[1:-1]
    np.testing.assert_allclose(cleaned.body_pose[inside], clip.body_pose[inside], atol=1e-9)  # nothing locked
    arc = lambda c: np.diff(c.transl[inside, 2], 2)  # noqa: E731
    np.testing.assert_allclose(arc(cleaned), arc(clip), atol=2e-3)  # the ballistic arc, offset at most linearly
    apex = lambda c: c.transl[flight, 2].max() - c.transl[~flight, 2].min()  # noqa: E731
    assert apex(cleaned) == pytest.approx(apex(clip), abs=0.01)


def test_locking_keeps_the_upper_body_and_the_feet_orientation() -> None:
    clip = _corpus("walk")
    skating = clip.transl.copy()
    skating[:, 0] += 0.01 * np.sin(np.arange(clip.num_frames) / 3.0)
    slid = _with(clip, transl=skating)
    locked = lock_feet(slid, _body(), foot_contacts(slid, _body()))
    legs = [0, 1, 3, 4, 6, 7]  # body_pose rows of the hips, knees and ankles
    others = [j for j in range(21) if j not in legs]
    np.testing.assert_array_equal(locked.body_pose[:, others], slid.body_pose[:, others])
    np.testing.assert_array_equal(locked.global_orient, slid.global_orient)
    np.testing.assert_array_equal(locked.transl, slid.transl)
    assert not np.allclose(locked.body_pose[:, legs], slid.body_pose[:, legs])

    def foot_world(c: MotionClip) -> torch.Tensor:
        from smplx.lbs import batch_rigid_transform

        pose = torch.cat(
            (
                axis_angle_to_matrix(torch.as_tensor(c.global_orient))[:, None],
                axis_angle_to_matrix(torch.as_tensor(c.body_pose)),
                torch.eye(3, dtype=torch.float64).expand(c.num_frames, 2, 3, 3),
            ),
            dim=1,
        )
        rest = _body().rest_joints(c.shape.betas_array()).expand(c.num_frames, -1, -1)
        return batch_rigid_transform(pose, rest, _body().parents, dtype=torch.float64)[1][:, list(ANKLES), :3, :3]

    torch.testing.assert_close(foot_world(locked), foot_world(slid), atol=1e-8, rtol=0)


def test_ik_reaches_a_target_in_reach_and_never_stretches_the_leg() -> None:
    hip = torch.tensor([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    knee = torch.tensor([[0.0, 0.05, 0.55], [0.0, 0.05, 0.55]], dtype=torch.float64)
    ankle = torch.tensor([[0.0, 0.0, 0.1], [0.0, 0.0, 0.1]], dtype=torch.float64)
    target = torch.tensor([[0.15, 0.1, 0.15], [0.0, 1.5, 0.1]], dtype=torch.float64)  # in reach; far out of it
    axis = torch.tensor([[1.0, 0.0, 0.0]] * 2, dtype=torch.float64)
    swing, bend = two_bone_ik(hip, knee, ankle, target, axis)
    new_knee = hip + (swing @ (knee - hip)[..., None])[..., 0]
    new_ankle = new_knee + (swing @ bend @ (ankle - knee)[..., None])[..., 0]
    assert torch.linalg.norm(new_ankle[0] - target[0]) < 1e-9
    for before, after in (((knee - hip), (new_knee - hip)), ((ankle - knee), (new_ankle - new_knee))):
        torch.testing.assert_close(after.norm(dim=-1), before.norm(dim=-1))  # bones keep their lengths
    reach = (knee - hip).norm(dim=-1)[1] + (ankle - knee).norm(dim=-1)[1]
    assert (new_ankle[1] - hip[1]).norm() <= reach + 1e-9  # out of reach: straight leg, pointing at it


@functools.cache
def _model() -> Odoriko:
    return Odoriko.from_pretrained()


def _seam_pop(clip: MotionClip, seams: list[int]) -> float:
    joints = clip_joints(clip, _body()).numpy()[:, :22]
    acceleration = np.linalg.norm(np.diff(joints, 2, axis=0), axis=-1).max(axis=1)
    return max(acceleration[max(s - 4, 0) : s + 3].max() for s in seams) / float(np.median(acceleration))


def test_a_long_request_joins_its_windows_without_a_pop() -> None:
    (clip,) = _model().generate(text="a person walks forward", shapes=[SHAPE], num_frames=260, seed=2, steps=10)
    assert _seam_pop(clip, [196]) <= 2.0  # the second window starts at 64; its pins end at frame 196


def test_raw_output_is_the_network_output_on_one_floor_offset() -> None:
    """`raw=True` is the output from before the cleanup existed: hard-pinned seams, one constant offset
    (values recorded by that code, commit 4f57300, from the shipped checkpoint, 5 steps)."""
    shape = Shape("male", betas=(1.0,) + (0.0,) * 9)
    (clip,) = _model().generate(
        text="a person walks forward", shapes=[shape], num_frames=220, seed=3, steps=5, raw=True
    )
    recorded_transl = [
        [0.0, 0.22, 1.026903],
        [-0.101871, 1.691029, 1.004399],
        [-0.508269, 3.12809, 1.019189],
        [-1.08798, 4.137491, 1.025803],
        [-1.491531, 4.586883, 1.033629],
        [-1.557328, 4.663638, 1.031933],
    ]
    recorded_knee = [0.131134, 0.886291, 0.498086, 0.112185, 0.133113, 0.107179]
    np.testing.assert_allclose(clip.transl[::40], recorded_transl, atol=2e-5)
    np.testing.assert_allclose(clip.body_pose[::40, 3, 0], recorded_knee, atol=2e-5)
    assert clip.metadata["cleanup"] == "raw"
    (cleaned,) = _model().generate(text="a person walks forward", shapes=[shape], num_frames=220, seed=3, steps=5)
    assert cleaned.metadata["cleanup"] == "contacts" and not np.allclose(cleaned.transl, clip.transl)
    with pytest.raises(ValueError, match="raw"):
        _model().generate(text="a person walks forward", raw="yes")  # type: ignore[arg-type]


def test_a_three_frame_clip_poses_as_three_frames() -> None:
    """A (3, 3) root-orientation array is three axis-angles, not one matrix, for every clip measure."""
    clip = _corpus("walk")
    short = clip.slice(0, 3)
    np.testing.assert_allclose(clip_joints(short, _body()).numpy(), clip_joints(clip, _body()).numpy()[:3])
    assert clean_contacts(short, _body()).num_frames == 3
