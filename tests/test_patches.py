"""Temporal patch tokens: exact round trips, per-frame masks, and a k = 4 SAMT that can fit its data."""

from __future__ import annotations

import pytest
import torch

from odoriko_core.model import ConditionBatch, SAMTConfig, ShapeAwareMotionTransformer, ShapeBatch
from odoriko_core.model.patches import num_tokens, patchify, token_mask, unpatchify


@pytest.mark.parametrize("frames_per_token", [1, 2, 4, 5])
@pytest.mark.parametrize("frames", [1, 7, 8, 9, 20, 23])
def test_patchify_round_trip_is_exact(frames: int, frames_per_token: int) -> None:
    features = torch.randn(3, frames, 6)
    mask = torch.ones(3, frames, dtype=torch.bool)
    tokens = patchify(features, mask, frames_per_token)
    assert tokens.shape == (3, num_tokens(frames, frames_per_token), frames_per_token * 6)
    assert torch.equal(unpatchify(tokens, frames, frames_per_token), features)


def test_patchify_layout_and_padding() -> None:
    """Frame-major inside a token; padded frames, and the frames past T, are zero in the token."""
    features = torch.arange(1, 11, dtype=torch.float32).reshape(1, 5, 2)  # frames 1..5, 2 channels
    mask = torch.tensor([[True, True, True, True, False]])
    tokens = patchify(features, mask, 2)
    assert tokens.tolist() == [[[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0], [0.0, 0.0, 0.0, 0.0]]]
    assert token_mask(mask, 2).tolist() == [[True, True, False]]
    assert token_mask(torch.tensor([[True, True, True, False, False]]), 2).tolist() == [[True, True, False]]
    assert token_mask(torch.tensor([[True, True, True, True, False]]), 4).tolist() == [[True, False]]
    assert token_mask(torch.ones(1, 5, dtype=torch.bool), 4).tolist() == [[True, True]]


def test_unpatchify_rejects_a_wrong_token_count() -> None:
    with pytest.raises(ValueError, match="cannot hold"):
        unpatchify(torch.zeros(1, 3, 8), 13, 4)


def _tiny(frames_per_token: int) -> ShapeAwareMotionTransformer:
    config = SAMTConfig(
        latent_dim=32,
        ff_dim=64,
        num_heads=4,
        num_multimodal_blocks=1,
        num_refinement_blocks=1,
        max_frames=40,
        max_text_tokens=4,
        dropout=0.0,
        frames_per_token=frames_per_token,
    )
    return ShapeAwareMotionTransformer(config)


def test_k4_model_overfits_a_handful_of_clips() -> None:
    """Six smooth clips of different lengths (not multiples of 4), one text condition each, x0 regression
    from a fixed noisy input: a k = 4 model must get well under the error of predicting the mean."""
    torch.manual_seed(0)
    model = _tiny(4)
    batch, frames = 6, 38
    lengths = torch.tensor([38, 37, 30, 25, 22, 19])
    frame_mask = torch.arange(frames)[None] < lengths[:, None]
    time = torch.linspace(0, 1, frames)[None, :, None]
    phase = torch.randn(batch, 1, 136)
    x0 = torch.where(frame_mask[..., None], torch.sin(6 * time + phase), 0.0)
    conditions = ConditionBatch.create(
        text_tokens=torch.randn(batch, 4, 384),
        text_mask=torch.ones(batch, 4, dtype=torch.bool),
        text_global=torch.randn(batch, 384),
    )
    shape = ShapeBatch.condition(torch.arange(batch) % 2, torch.zeros(batch, 10))
    timesteps = torch.full((batch,), 10)
    x_t = 0.7 * x0 + 0.7 * torch.randn_like(x0)
    optimiser = torch.optim.Adam(model.parameters(), lr=2e-3)
    valid = frame_mask[..., None].expand_as(x0)
    baseline = x0[valid].square().mean()
    for _ in range(200):
        optimiser.zero_grad()
        out = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
        loss = (out - x0)[valid].square().mean()
        loss.backward()
        optimiser.step()
    assert loss < 0.05 * baseline
    assert torch.all(out[~valid] == 0)
