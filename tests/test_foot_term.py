"""The foot term: joint steps read off the 136-d features agree with the body's own forward kinematics,
and the term charges what the feet do and nothing else."""

import dataclasses
from pathlib import Path

import pytest
import torch
from training_fixtures import TINY_MODEL, TINY_TRAINING, tiny_samples

from odoriko_core.body import BodyModel
from odoriko_core.conditions import TextEncoder
from odoriko_core.data.corpus import generate_clip
from odoriko_core.diffusion.objective import foot_step_loss
from odoriko_core.model.inputs import Gender
from odoriko_core.motion import clip_joints, encode
from odoriko_core.motion.feature_kinematics import MOTION_JOINTS, RestJointBasis, joint_steps
from odoriko_core.motion.representation import BODY_ROT6D, ROOT_HEIGHT
from odoriko_core.rotations import axis_angle_to_matrix, remove_heading, rotation_about_z
from odoriko_core.skeleton import SMPL_JOINT_NAMES
from odoriko_core.training import TrainConfig, Trainer, prepare


@pytest.fixture(scope="module")
def bases() -> RestJointBasis:
    return RestJointBasis.of([BodyModel.load(gender.name.lower()) for gender in sorted(Gender, key=int)])


@pytest.fixture(scope="module")
def walks():
    """(features (B, T, 136), genders, β, the clips) of corpus clips that travel, on both genders."""
    samples = [generate_clip(index, seed=0) for index in (5, 6, 8, 9)]
    frames = min(sample.clip.num_frames for sample in samples)
    features, genders, betas = [], [], []
    for sample in samples:
        body = BodyModel.load(sample.clip.shape.gender)
        features.append(encode(sample.clip, body)[0][:frames].float())
        genders.append(int(Gender[sample.clip.shape.gender.upper()]))
        betas.append(torch.tensor(sample.clip.shape.betas))
    return torch.stack(features), torch.tensor(genders), torch.stack(betas), samples


def _reference_steps(sample) -> torch.Tensor:
    """(T − 1, 22, 3) world joint steps turned into each frame's heading frame, by the body's own FK."""
    body = BodyModel.load(sample.clip.shape.gender)
    joints = clip_joints(sample.clip, body)[:, :MOTION_JOINTS]
    _, heading = remove_heading(axis_angle_to_matrix(torch.as_tensor(sample.clip.global_orient)))
    return torch.einsum("tij,tkj->tki", rotation_about_z(-heading[:-1]), joints[1:] - joints[:-1])


def test_joint_steps_match_the_body_model(bases, walks) -> None:
    features, genders, betas, samples = walks
    assert {sample.clip.shape.gender for sample in samples} == {"female", "male"}
    steps = joint_steps(features, bases(genders, betas))
    for row, sample in enumerate(samples):
        reference = _reference_steps(sample)[: steps.shape[1]].float()
        assert reference.abs().max() > 0.02  # the clip moves
        torch.testing.assert_close(steps[row], reference, atol=2e-6, rtol=0)


def test_rest_joints_follow_beta_linearly(bases) -> None:
    betas = torch.linspace(-2, 2, 10)[None]
    for gender in Gender:
        body = BodyModel.load(gender.name.lower())
        expected = body.rest_joints(betas)[0, :MOTION_JOINTS].float()
        torch.testing.assert_close(bases(torch.tensor([int(gender)]), betas)[0], expected, atol=1e-6, rtol=0)


def test_the_foot_term_charges_the_feet_alone(bases, walks) -> None:
    features, genders, betas, _ = walks
    rest = bases(genders, betas)
    mask = torch.ones(features.shape[:2], dtype=torch.bool)
    assert torch.equal(foot_step_loss(features, features, rest, mask), torch.zeros(len(features)))

    def turned(joint: str, angle: float) -> torch.Tensor:
        """The features with one body joint rotated by a growing angle (radians) about its x axis."""
        index = SMPL_JOINT_NAMES.index(joint) - 1
        changed = features.clone()
        six = changed[..., BODY_ROT6D].reshape(*features.shape[:2], -1, 6)
        ramp = torch.linspace(0, angle, features.shape[1])
        twist = axis_angle_to_matrix(torch.stack((ramp, 0 * ramp, 0 * ramp), dim=-1).double()).float()
        first, second = six[:, :, index, :3], six[:, :, index, 3:]
        six[:, :, index, :3] = torch.einsum("tij,btj->bti", twist, first)
        six[:, :, index, 3:] = torch.einsum("tij,btj->bti", twist, second)
        changed[..., BODY_ROT6D] = six.reshape(*features.shape[:2], -1)
        return changed

    assert torch.all(foot_step_loss(turned("left_knee", 0.8), features, rest, mask) > 1e-6)
    torch.testing.assert_close(  # a wrist moves no foot
        foot_step_loss(turned("left_wrist", 0.8), features, rest, mask), torch.zeros(len(features)), atol=1e-10, rtol=0
    )
    raised = features.clone()
    raised[..., ROOT_HEIGHT] += 0.05  # a constant lift changes no step
    torch.testing.assert_close(
        foot_step_loss(raised, features, rest, mask), torch.zeros(len(features)), atol=1e-10, rtol=0
    )
    sinking = features.clone()
    sinking[..., ROOT_HEIGHT] -= torch.linspace(0, 0.2, features.shape[1])[:, None]  # a steady sink
    expected = (0.2 / (features.shape[1] - 1)) ** 2
    torch.testing.assert_close(
        foot_step_loss(sinking, features, rest, mask), torch.full((len(features),), expected), rtol=1e-3, atol=0
    )
    mask[0, 10:] = False  # padded frames do not count
    assert (
        foot_step_loss(turned("left_knee", 0.8), features, rest, mask)[0]
        < foot_step_loss(turned("left_knee", 0.8), features, rest, torch.ones_like(mask))[0]
    )


def test_a_run_with_the_foot_term_trains_on_it(tmp_path: Path) -> None:
    data = prepare(tiny_samples(), text_encoder=TextEncoder(), show_progress=False)
    config = dataclasses.replace(TINY_TRAINING, estimation_batch_size=0, foot_step_loss_weight=30.0)
    trainer = Trainer(data, model_config=TINY_MODEL, train_config=config, out_dir=tmp_path, body_model_id="x")
    before = {name: p.detach().clone() for name, p in trainer.model.generator.named_parameters()}
    terms = trainer.train_step()
    assert terms["generation_feet"] > 0
    assert terms["total"] > terms["generation"] + 29 * terms["generation_feet"]
    assert any(not torch.equal(p, before[name]) for name, p in trainer.model.generator.named_parameters())
    plain = Trainer(
        data,
        model_config=TINY_MODEL,
        train_config=dataclasses.replace(config, foot_step_loss_weight=0.0),
        out_dir=tmp_path / "plain",
        body_model_id="x",
    )
    assert "generation_feet" not in plain.train_step()
    with pytest.raises(ValueError, match="foot_step_loss_weight"):
        TrainConfig(foot_step_loss_weight=-1.0)
