"""Paired-shape training: a partner is its clip's performance on another body, a paired batch keeps
everything but the body the same, and the difference term charges only what the bodies change."""

import dataclasses
from pathlib import Path

import pytest
import torch
from training_fixtures import TINY_MODEL, TINY_TRAINING

from odoriko_core.conditions import TextEncoder
from odoriko_core.data.corpus import generate_clip
from odoriko_core.diffusion.objective import paired_difference_loss
from odoriko_core.model.inputs import ShapeMode
from odoriko_core.training import Trainer, prepare
from odoriko_core.training.batching import generation_batch
from odoriko_core.training.config import TrainConfig
from odoriko_core.training.partners import attach_partners, encode_partners, load_partners, save_partners

INDICES = (0, 1, 2, 3, 15, 22)  # t2m clips and two dances (15, 22) of corpus seed 0


@pytest.fixture(scope="module")
def clips():
    return [generate_clip(i, seed=0) for i in INDICES], [generate_clip(i, seed=0, body_stream=4) for i in INDICES]


@pytest.fixture(scope="module")
def paired_data(clips):
    samples, partners = clips
    data = prepare(samples, text_encoder=TextEncoder(), show_progress=False)
    attach_partners(data, encode_partners(samples, partners))
    return data


def test_a_partner_performs_the_same_on_another_body(clips) -> None:
    for clip, partner in zip(*clips, strict=True):
        assert partner.captions == clip.captions and partner.families == clip.families
        assert partner.clip.num_frames == clip.clip.num_frames and partner.music_track == clip.music_track
        assert partner.split == clip.split and partner.task == clip.task
        assert partner.clip.shape != clip.clip.shape
        assert not torch.allclose(torch.as_tensor(partner.clip.body_pose), torch.as_tensor(clip.clip.body_pose))
    with pytest.raises(ValueError, match="body_stream"):
        generate_clip(0, seed=0, body_stream=1)


def test_a_paired_batch_differs_between_partners_by_the_body_alone(paired_data) -> None:
    indices = paired_data.indices("t2m", partnered=True) + paired_data.indices("m2d", partnered=True)
    batch = generation_batch(
        paired_data, indices, generator=torch.Generator().manual_seed(0), text_token_drop_probability=0.5, paired=True
    )
    n = len(indices)
    assert batch.paired and batch.x0.shape[0] == 2 * n
    c = batch.conditions
    for field in ("text_tokens", "text_mask", "text_global", "has_text", "music", "has_music"):
        value = getattr(c, field)
        assert torch.equal(value[:n], value[n:]), field
    assert torch.equal(batch.frame_mask[:n], batch.frame_mask[n:])
    assert torch.equal(batch.shape.mode[:n], batch.shape.mode[n:])
    assert not torch.equal(batch.shape.betas[:n], batch.shape.betas[n:])
    assert not torch.allclose(batch.x0[:n], batch.x0[n:])
    unpaired = generation_batch(paired_data, indices, generator=torch.Generator().manual_seed(0))
    assert unpaired.x0.shape[0] == n and not unpaired.paired


def test_the_difference_term_is_zero_exactly_when_the_differences_match() -> None:
    target = torch.randn(4, 10, 6)
    mask = torch.ones(4, 10, dtype=torch.bool)
    shifted = target + torch.randn(1, 10, 6)  # the same error on both bodies of each pair
    assert paired_difference_loss(shifted, target, mask) == pytest.approx(0.0, abs=1e-6)
    wrong = target.clone()
    wrong[2:] = target[:2]  # the bodies' difference lost
    expected = (target[:2] - target[2:]).square().mean()
    assert paired_difference_loss(wrong, target, mask) == pytest.approx(float(expected), rel=1e-5)
    mask[1, 5:] = False  # only frames valid in both rows of a pair count
    assert paired_difference_loss(shifted, target, mask) == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="even"):
        paired_difference_loss(target[:3], target[:3], mask[:3])


def test_a_paired_run_shares_noise_and_dropout_within_each_pair(paired_data, tmp_path: Path) -> None:
    config = dataclasses.replace(TINY_TRAINING, batch_size=8, estimation_batch_size=0, paired_shape_weight=1.0)
    trainer = Trainer(
        paired_data,
        model_config=TINY_MODEL,
        train_config=config,
        out_dir=tmp_path,
        body_model_id="odoriko-procedural-v1",
    )
    seen = {}
    original = trainer.objective._loss

    def spy(network, batch, generator, **options):
        seen["batch"] = batch
        return original(network, batch, generator, **options)

    trainer.objective._loss = spy
    terms = trainer.train_step()
    batch = seen["batch"]
    assert batch.paired and torch.equal(batch.conditions.drop[:4], batch.conditions.drop[4:])
    assert terms["generation_paired"] > 0
    assert bool((batch.shape.mode == ShapeMode.CONDITION).any())


def test_partners_round_trip_and_refuse_other_corpora(clips, tmp_path: Path) -> None:
    partners = encode_partners(*clips)
    path = tmp_path / "partners.safetensors"
    save_partners(partners, path, key="a")
    loaded = load_partners(path, key="a")
    assert [p is None for p in loaded] == [p is None for p in partners]
    for a, b in zip(loaded, partners, strict=True):
        if a is not None:
            assert torch.equal(a.motion, b.motion) and a.gender == b.gender and torch.equal(a.betas, b.betas)
    assert load_partners(path, key="b") is None


def test_paired_training_needs_partners(tmp_path: Path) -> None:
    from training_fixtures import tiny_samples

    data = prepare(tiny_samples(), text_encoder=TextEncoder(), show_progress=False)
    config = dataclasses.replace(TINY_TRAINING, paired_shape_weight=1.0)
    with pytest.raises(ValueError, match="partner"):
        Trainer(data, model_config=TINY_MODEL, train_config=config, out_dir=tmp_path, body_model_id="x")
    with pytest.raises(ValueError, match="even"):
        TrainConfig(batch_size=7, paired_shape_weight=1.0)
