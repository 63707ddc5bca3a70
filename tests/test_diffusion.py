"""Cosine schedule, q_sample, objective, classifier-free guidance and the UniPC/DDIM samplers."""

from __future__ import annotations

import math

import pytest
import torch
from diffusers import DDPMScheduler

from odoriko_core.diffusion import (
    CosineSchedule,
    GuidedDenoiser,
    condition_dropout,
    diffusion_loss,
    make_scheduler,
    sample,
)
from odoriko_core.model import (
    ConditionBatch,
    DenoiserOutput,
    SAMTConfig,
    ShapeAwareMotionTransformer,
    ShapeBatch,
    ShapeMode,
)

SCHEDULE = CosineSchedule()
MU, SIGMA = 1.5, 0.5
BATCH, FRAMES = 3, 16


def tiny_config() -> SAMTConfig:
    return SAMTConfig(
        latent_dim=32, ff_dim=64, num_heads=4, num_multimodal_blocks=2, num_refinement_blocks=2, dropout=0.0
    )


def text_and_music(config: SAMTConfig, batch: int, *, seed: int = 0) -> ConditionBatch:
    """Sample 0 text-only, sample 1 music-only, others text+music."""
    g = torch.Generator().manual_seed(seed)
    index = torch.arange(batch)
    return ConditionBatch.create(
        text_tokens=torch.randn(batch, 6, config.text_token_dim, generator=g),
        text_global=torch.randn(batch, config.text_global_dim, generator=g),
        music=torch.randn(batch, FRAMES, config.music_dim, generator=g),
        has_text=index != 1,
        has_music=index != 0,
    )


def known_bodies(batch: int, *, seed: int = 2) -> ShapeBatch:
    g = torch.Generator().manual_seed(seed)
    return ShapeBatch.condition(torch.arange(batch) % 2, torch.randn(batch, 10, generator=g))


def motion_inputs(config: SAMTConfig, batch: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    frame_mask = torch.ones(batch, FRAMES, dtype=torch.bool)
    frame_mask[0, FRAMES - 4 :] = False
    x_t = torch.randn(batch, FRAMES, config.motion_dim, generator=g)
    return x_t, torch.randint(0, 50, (batch,), generator=g), frame_mask


def test_cosine_schedule_golden_values() -> None:
    """ᾱ_t = f(t+1)/f(0), f(u) = cos²((u/T + 0.008)/1.008 · π/2), for every t before the clipped last step."""
    steps = 50
    f = lambda u: math.cos((u / steps + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    for t in (0, 1, 10, 24, 37, 48):
        assert SCHEDULE.alphas_cumprod[t].item() == pytest.approx(f(t + 1) / f(0), rel=1e-12)
    assert SCHEDULE.alphas_cumprod[0].item() == pytest.approx(0.998253, abs=1e-6)
    assert SCHEDULE.alphas_cumprod[24].item() == pytest.approx(0.493844, abs=1e-6)
    # the last step is clipped at β = 0.999, leaving x_T almost pure noise
    assert SCHEDULE.betas[-1].item() == pytest.approx(0.999)
    assert SCHEDULE.alphas_cumprod[49].item() == pytest.approx(f(49) / f(0) * 1e-3, rel=1e-9)
    assert torch.all(SCHEDULE.betas[:-1] < 0.999) and torch.all(SCHEDULE.alphas_cumprod.diff() < 0)
    # and it is the schedule diffusers calls "squaredcos_cap_v2"
    reference = DDPMScheduler(num_train_timesteps=steps, beta_schedule="squaredcos_cap_v2").betas
    torch.testing.assert_close(SCHEDULE.betas.float(), reference, atol=1e-7, rtol=0)


def test_q_sample_statistics() -> None:
    g = torch.Generator().manual_seed(0)
    n = 200_000
    for t in (0, 12, 30, 49):
        x0 = torch.full((n, 1, 1), 2.0)
        x_t = SCHEDULE.q_sample(x0, torch.full((n,), t), noise=torch.randn(n, 1, 1, generator=g))
        abar = SCHEDULE.alphas_cumprod[t].item()
        assert x_t.mean().item() == pytest.approx(2.0 * math.sqrt(abar), abs=5 / math.sqrt(n))
        assert x_t.var().item() == pytest.approx(1 - abar, rel=0.02, abs=1e-4)
    steps = SCHEDULE.sample_timesteps(10_000, generator=g)
    assert steps.min() == 0 and steps.max() == 49


def gaussian_denoiser(x_t: torch.Tensor, timesteps: torch.Tensor) -> DenoiserOutput:
    """Exact E[x0 | x_t] for x0 ~ N(μ, σ²)."""
    abar = SCHEDULE.alphas_cumprod[timesteps].float().view(-1, 1, 1)
    a = abar.sqrt()
    return DenoiserOutput(x0=MU + a * SIGMA**2 * (x_t - a * MU) / (abar * SIGMA**2 + 1 - abar))


def _gaussian_error(sampler: str, steps: int) -> tuple[float, float]:
    out = sample(
        gaussian_denoiser,
        (20_000, 1, 1),
        steps=steps,
        sampler=sampler,
        generator=torch.Generator().manual_seed(0),
    )
    return abs(out.x0.mean().item() - MU), abs(out.x0.std().item() - SIGMA)


def test_samplers_recover_gaussian_at_25_steps() -> None:
    """20k samples: sampling error of the mean ≈ 0.0035, of the std ≈ 0.0025.

    UniPC (2nd order) is within 0.0015 of σ at 25 steps in exact arithmetic; DDIM (1st order) is
    ~0.03 short of σ because 25 steps of a 50-step schedule are coarse for it.
    """
    mean_err, std_err = _gaussian_error("unipc", 25)
    assert mean_err < 0.02 and std_err < 0.015
    mean_err, std_err = _gaussian_error("ddim", 25)
    assert mean_err < 0.02 and std_err < 0.05


def test_unipc_beats_ddim_at_10_steps() -> None:
    unipc, ddim = sum(_gaussian_error("unipc", 10)), sum(_gaussian_error("ddim", 10))
    assert unipc <= ddim
    assert unipc < 0.05


def test_ddim_is_the_closed_form_update() -> None:
    """diffusers' DDIM with our settings = x_{s} = √ᾱ_s x̂0 + √(1−ᾱ_s) ε̂ on t = 49, 47, …, 1 -> ᾱ = 1."""
    noise = torch.randn(64, 1, 1, generator=torch.Generator().manual_seed(1))
    x = noise.double()
    abar = SCHEDULE.alphas_cumprod
    timesteps = list(range(49, 0, -2))
    for i, t in enumerate(timesteps):
        x0 = gaussian_denoiser(x.float(), torch.full((64,), t)).x0.double()
        eps = (x - abar[t].sqrt() * x0) / (1 - abar[t]).sqrt()
        prev = abar[timesteps[i + 1]] if i + 1 < len(timesteps) else torch.tensor(1.0, dtype=torch.float64)
        x = prev.sqrt() * x0 + (1 - prev).sqrt() * eps
    out = sample(gaussian_denoiser, (64, 1, 1), steps=25, sampler="ddim", noise=noise)
    torch.testing.assert_close(out.x0, x.float(), atol=1e-5, rtol=0)


def test_sampler_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="divides"):
        sample(gaussian_denoiser, (2, 1, 1), steps=20, sampler="ddim", generator=torch.Generator())
    with pytest.raises(ValueError, match="exactly one"):
        sample(gaussian_denoiser, (2, 1, 1))
    with pytest.raises(ValueError, match="unknown sampler"):
        make_scheduler("euler", schedule=SCHEDULE)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def model() -> ShapeAwareMotionTransformer:
    torch.manual_seed(0)
    return ShapeAwareMotionTransformer(tiny_config()).eval()


@torch.no_grad()
def test_cfg_batched_equals_two_separate_passes(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH)
    conditions, shape = text_and_music(config, BATCH), known_bodies(BATCH)
    guided = GuidedDenoiser(
        model, conditions=conditions, shape=shape, frame_mask=frame_mask, scale=2.5, guide_shape=False
    )(x_t, timesteps)
    cond = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
    uncond_conditions = conditions.with_drop(torch.ones(BATCH, dtype=torch.bool))
    uncond = model(x_t, timesteps, conditions=uncond_conditions, shape=shape, frame_mask=frame_mask).x0
    torch.testing.assert_close(guided.x0, uncond + 2.5 * (cond - uncond), atol=1e-5, rtol=0)


@torch.no_grad()
def test_shape_guidance_forgets_the_body_in_the_unconditional_pass(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH)
    conditions, shape = text_and_music(config, BATCH), known_bodies(BATCH)
    guided = GuidedDenoiser(model, conditions=conditions, shape=shape, frame_mask=frame_mask, guide_shape=True)
    cond = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
    uncond_conditions = conditions.with_drop(torch.ones(BATCH, dtype=torch.bool))
    placeholder = ShapeBatch.placeholder(BATCH)
    uncond = model(x_t, timesteps, conditions=uncond_conditions, shape=placeholder, frame_mask=frame_mask).x0
    out = guided(x_t, timesteps).x0
    torch.testing.assert_close(out, uncond + 2.5 * (cond - uncond), atol=1e-5, rtol=0)
    body_kept = GuidedDenoiser(model, conditions=conditions, shape=shape, frame_mask=frame_mask, guide_shape=False)
    assert (out - body_kept(x_t, timesteps).x0).abs().max() > 1e-3


def test_only_known_shapes_become_the_placeholder() -> None:
    modes = torch.tensor([ShapeMode.CONDITION, ShapeMode.ESTIMATE, ShapeMode.PLACEHOLDER])
    shape = ShapeBatch(mode=modes, gender=torch.tensor([1, 0, 0]), betas=torch.ones(3, 10))
    forgotten = shape.known_as_placeholder()
    assert forgotten.mode.tolist() == [ShapeMode.PLACEHOLDER, ShapeMode.ESTIMATE, ShapeMode.PLACEHOLDER]
    assert forgotten.gender[0] == 0 and not forgotten.betas[0].any()
    assert torch.equal(forgotten.betas[1:], shape.betas[1:])


def test_guidance_scale_one_is_a_single_conditional_pass(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH)
    conditions, shape = text_and_music(config, BATCH), ShapeBatch.estimate(BATCH)
    batches: list[int] = []

    def counting(x: torch.Tensor, t: torch.Tensor, **kwargs: object) -> DenoiserOutput:
        batches.append(x.shape[0])
        return model(x, t, **kwargs)

    with torch.no_grad():
        out = GuidedDenoiser(counting, conditions=conditions, shape=shape, frame_mask=frame_mask, scale=1.0)(
            x_t, timesteps
        )
        direct = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)
    assert batches == [BATCH]
    assert torch.equal(out.x0, direct.x0) and torch.equal(out.betas, direct.betas)


@torch.no_grad()
def test_guidance_interval_guides_only_the_noisier_timesteps(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, _, frame_mask = motion_inputs(config, BATCH)
    conditions, shape = text_and_music(config, BATCH), known_bodies(BATCH)
    batches: list[int] = []

    def counting(x: torch.Tensor, t: torch.Tensor, **kwargs: object) -> DenoiserOutput:
        batches.append(x.shape[0])
        return model(x, t, **kwargs)

    limited = GuidedDenoiser(counting, conditions=conditions, shape=shape, frame_mask=frame_mask, min_timestep=25)
    everywhere = GuidedDenoiser(model, conditions=conditions, shape=shape, frame_mask=frame_mask)
    for t in (24, 25, 49):
        timesteps = torch.full((BATCH,), t)
        cond = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
        out = limited(x_t, timesteps).x0
        if t < 25:
            assert torch.equal(out, cond)
        else:
            torch.testing.assert_close(out, everywhere(x_t, timesteps).x0, atol=1e-6, rtol=0)
            assert (out - cond).abs().max() > 1e-3
    assert batches == [BATCH, 2 * BATCH, 2 * BATCH]


def test_condition_dropout_spares_estimation_samples() -> None:
    n = 20_000
    conditions = ConditionBatch.create(batch_size=n, drop=torch.zeros(n, dtype=torch.bool))
    modes = torch.where(torch.arange(n) % 2 == 0, ShapeMode.ESTIMATE, ShapeMode.CONDITION)
    shape = ShapeBatch(mode=modes, gender=torch.zeros(n, dtype=torch.long), betas=torch.zeros(n, 10))
    dropped = condition_dropout(conditions, shape, generator=torch.Generator().manual_seed(0)).drop
    assert not dropped[modes == ShapeMode.ESTIMATE].any()
    assert dropped[modes == ShapeMode.CONDITION].float().mean().item() == pytest.approx(0.1, abs=0.01)


@torch.no_grad()
def _sample_model(model: ShapeAwareMotionTransformer, *, seed: int) -> torch.Tensor:
    config = model.config
    _, _, frame_mask = motion_inputs(config, 2)
    denoiser = GuidedDenoiser(model, conditions=text_and_music(config, 2), shape=known_bodies(2), frame_mask=frame_mask)
    return sample(denoiser, (2, FRAMES, config.motion_dim), steps=10, generator=torch.Generator().manual_seed(seed)).x0


def test_same_seed_same_output(model: ShapeAwareMotionTransformer) -> None:
    first, again, other = (_sample_model(model, seed=s) for s in (7, 7, 8))
    assert torch.equal(first, again)
    assert not torch.allclose(first, other)


@torch.no_grad()
def test_shared_noise_gives_identical_samples(model: ShapeAwareMotionTransformer) -> None:
    """Four copies of one body and condition with one (1, T, D) noise -> four identical motions.

    Identical up to float rounding: CPU GEMM kernels block rows differently, so rows of one batch are
    not guaranteed bitwise equal (seen: ~2e-6 after 10 guided steps).
    """
    config = model.config
    conditions = text_and_music(config, 1)
    repeated = ConditionBatch.cat([conditions] * BATCH)
    shape = ShapeBatch.cat([known_bodies(1)] * BATCH)
    frame_mask = torch.ones(BATCH, FRAMES, dtype=torch.bool)
    denoiser = GuidedDenoiser(model, conditions=repeated, shape=shape, frame_mask=frame_mask)
    noise = torch.randn(1, FRAMES, config.motion_dim, generator=torch.Generator().manual_seed(0))
    out = sample(denoiser, (BATCH, FRAMES, config.motion_dim), steps=10, noise=noise).x0
    for i in range(1, BATCH):
        torch.testing.assert_close(out[i], out[0], atol=1e-5, rtol=0)


@pytest.mark.filterwarnings("ignore:__array__ implementation:DeprecationWarning")
def test_shape_estimate_is_the_first_steps_on_pure_noise() -> None:
    """A denoiser whose logits/β depend on t: the result is its output at the first step, t = T − 1 (where
    training supervises the shape heads), for every sampler and step count."""

    def fake(x_t: torch.Tensor, timesteps: torch.Tensor) -> DenoiserOutput:
        t = timesteps.float()
        logits = torch.stack([torch.zeros_like(t), t / 10], dim=-1)  # P(male) = sigmoid(t / 10)
        return DenoiserOutput(x0=torch.zeros_like(x_t), gender_logits=logits, betas=t[:, None].expand(-1, 10))

    for sampler, steps in (("unipc", 25), ("ddim", 10), ("unipc", 7)):
        out = sample(fake, (3, 4, 2), steps=steps, sampler=sampler, generator=torch.Generator())
        visited = make_scheduler(sampler, schedule=SCHEDULE)
        visited.set_timesteps(steps)
        t = visited.timesteps.double()
        assert len(t) == steps and t[0] == SCHEDULE.num_train_timesteps - 1
        torch.testing.assert_close(out.male_prob, torch.sigmoid(t[0] / 10).float().expand(3))
        torch.testing.assert_close(out.betas, t[0].float().expand(3, 10))
    assert sample(gaussian_denoiser, (2, 1, 1), steps=5, generator=torch.Generator()).male_prob is None


def test_velocity_term_charges_a_blip_and_not_a_constant_offset() -> None:
    """Golden values: a one-frame error of 1 on 3 features costs 3 in x0 and 6 in velocity (the two frame
    pairs around it), over 30 entries and 27 pairs in the 10-frame clip, 24 and 21 in the 8-frame one; a
    constant error costs nothing in velocity."""
    x0 = torch.zeros(2, 10, 3)
    shape = ShapeBatch.condition(torch.zeros(2, dtype=torch.long), torch.zeros(2, 10))
    frame_mask = torch.ones(2, 10, dtype=torch.bool)
    blip, offset = x0.clone(), x0 + 1.0
    blip[:, 4] = 1.0
    blip[1, 8:] = 1e6  # padding, beside a valid frame, must not count
    frame_mask[1, 8:] = False
    for prediction, diffusion, velocity in ((blip, (3 / 30 + 3 / 24) / 2, (6 / 27 + 6 / 21) / 2), (offset, 1.0, 0.0)):
        losses = diffusion_loss(
            DenoiserOutput(x0=prediction), x0=x0, frame_mask=frame_mask, shape=shape, lambda_velocity=2.0
        )
        assert losses["diffusion"].item() == pytest.approx(diffusion)
        assert losses["velocity"].item() == pytest.approx(velocity)
        assert losses["total"].item() == pytest.approx(diffusion + 2.0 * velocity)


def test_speed_term_charges_when_the_motion_moves_not_which_way() -> None:
    """Golden values: a one-frame blip of 1 on 3 features moves at speed √3 over the two frame pairs
    around it, (√3 − 0)² = 3 each, over 9 pairs in the 10-frame clip and 7 in the 8-frame one. The same
    motion mirrored (every change reversed) has the target's speed, so costs nothing here, though the
    velocity term charges it."""
    shape = ShapeBatch.condition(torch.zeros(2, dtype=torch.long), torch.zeros(2, 10))
    frame_mask = torch.ones(2, 10, dtype=torch.bool)
    frame_mask[1, 8:] = False
    blip = torch.zeros(2, 10, 3)
    blip[:, 4] = 1.0
    blip[1, 8:] = 1e6  # padding, beside a valid frame, must not count
    losses = diffusion_loss(
        DenoiserOutput(x0=blip), x0=torch.zeros(2, 10, 3), frame_mask=frame_mask, shape=shape, lambda_speed=0.5
    )
    assert losses["speed"].item() == pytest.approx((6 / 9 + 6 / 7) / 2, abs=1e-3)
    assert losses["total"].item() == pytest.approx(losses["diffusion"].item() + 0.5 * losses["speed"].item())

    walk = torch.cumsum(torch.randn(2, 10, 3, generator=torch.Generator().manual_seed(0)), dim=1)
    mirrored = diffusion_loss(DenoiserOutput(x0=-walk), x0=walk, frame_mask=frame_mask, shape=shape)
    assert mirrored["speed"].item() == pytest.approx(0.0, abs=1e-6)
    assert mirrored["velocity"].item() > 1.0


def test_loss_masks_padding_and_weights_shape_terms() -> None:
    g = torch.Generator().manual_seed(0)
    x0 = torch.randn(3, 6, 4, generator=g)
    prediction = x0 + 1.0  # squared error 1 everywhere that counts
    frame_mask = torch.ones(3, 6, dtype=torch.bool)
    frame_mask[0, 3:] = False
    prediction[0, 3:] = 1e6  # padding must not count
    feature_mask = torch.tensor([True, True, True, False])
    prediction[..., 3] = -1e6  # nor masked features
    shape = ShapeBatch(
        mode=torch.tensor([ShapeMode.CONDITION, ShapeMode.ESTIMATE, ShapeMode.ESTIMATE]),
        gender=torch.tensor([0, 1, 0]),
        betas=torch.zeros(3, 10),
    )
    logits = torch.tensor([[5.0, -5.0], [0.0, 0.0], [0.0, 0.0]])  # CE = ln 2 on the estimate rows
    betas_hat = torch.full((3, 10), 0.5)  # ‖β − β̂‖² = 2.5
    out = DenoiserOutput(x0=prediction, gender_logits=logits, betas=betas_hat)
    losses = diffusion_loss(out, x0=x0, frame_mask=frame_mask, shape=shape, feature_mask=feature_mask)
    assert losses["diffusion"].item() == pytest.approx(1.0)
    assert losses["betas"].item() == pytest.approx(2.5)
    assert losses["gender"].item() == pytest.approx(math.log(2))
    assert losses["total"].item() == pytest.approx(1.0 + (2 / 3) * (0.1 * 2.5 + 0.1 * math.log(2)))
    with pytest.raises(ValueError, match="shape heads"):
        diffusion_loss(DenoiserOutput(x0=prediction), x0=x0, frame_mask=frame_mask, shape=shape)
