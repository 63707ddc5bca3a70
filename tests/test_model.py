"""SAMT and estimation module: masking, shape modes, mixed-task batches, dropout, configs, parameters."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from odoriko_core.model import (
    ConditionBatch,
    EstimationModule,
    EstimatorConfig,
    Gender,
    OdorikoConfig,
    OdorikoModel,
    SAMTConfig,
    ShapeAwareMotionTransformer,
    ShapeBatch,
    ShapeMode,
)

BATCH, FRAMES, TEXT = 4, 20, 8
ATOL = 1e-5


def tiny_config(**overrides: object) -> SAMTConfig:
    """Real feature widths, tiny trunk, no dropout (eval-mode equalities must be exact)."""
    base = {
        "latent_dim": 32,
        "ff_dim": 64,
        "num_heads": 4,
        "num_multimodal_blocks": 2,
        "num_refinement_blocks": 2,
        "max_frames": 48,
        "max_text_tokens": TEXT,
        "dropout": 0.0,
    }
    return SAMTConfig(**{**base, **overrides})


def tiny_estimator_config() -> EstimatorConfig:
    return EstimatorConfig(latent_dim=32, ff_dim=64, num_heads=4, num_blocks=2, max_frames=48, dropout=0.0)


@pytest.fixture(scope="module", params=[1, 4], ids=["k1", "k4"])
def model(request: pytest.FixtureRequest) -> ShapeAwareMotionTransformer:
    """Every model test runs at one frame per token (the paper) and at four (patch tokens; FRAMES = 20
    with 15 valid frames puts the clip's end inside a token)."""
    torch.manual_seed(0)
    return ShapeAwareMotionTransformer(tiny_config(frames_per_token=request.param)).eval()


def full_conditions(config: SAMTConfig, batch: int, frames: int, *, seed: int = 0) -> ConditionBatch:
    """Every modality given; sample i is text-only, music-only, keypoints-only, text+music (cycled)."""
    g = torch.Generator().manual_seed(seed)
    text_mask = torch.ones(batch, TEXT, dtype=torch.bool)
    text_mask[:, 5:] = False  # a 5-token prompt padded to 8
    pattern = torch.tensor([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], dtype=torch.bool)
    flags = pattern[torch.arange(batch) % 4]
    return ConditionBatch.create(
        text_tokens=torch.randn(batch, TEXT, config.text_token_dim, generator=g),
        text_mask=text_mask,
        text_global=torch.randn(batch, config.text_global_dim, generator=g),
        music=torch.randn(batch, frames, config.music_dim, generator=g),
        keypoints=torch.randn(batch, frames, config.keypoint_dim, generator=g),
        has_text=flags[:, 0],
        has_music=flags[:, 1],
        has_keypoints=flags[:, 2],
    )


def motion_inputs(config: SAMTConfig, batch: int, frames: int, *, seed: int = 1) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    x_t = torch.randn(batch, frames, config.motion_dim, generator=g)
    timesteps = torch.randint(0, 50, (batch,), generator=g)
    frame_mask = torch.ones(batch, frames, dtype=torch.bool)
    frame_mask[0, frames - 5 :] = False
    return x_t, timesteps, frame_mask


def known_bodies(batch: int, *, seed: int = 2) -> ShapeBatch:
    g = torch.Generator().manual_seed(seed)
    return ShapeBatch.condition(torch.arange(batch) % 2, torch.randn(batch, 10, generator=g))


@torch.no_grad()
def test_padding_invariance(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)
    short = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)

    extra = 11
    pad = lambda x: torch.cat([x, 100 * torch.randn(x.shape[0], extra, x.shape[2])], dim=1)  # noqa: E731
    padded_conditions = ConditionBatch.create(
        text_tokens=conditions.text_tokens,
        text_mask=conditions.text_mask,
        text_global=conditions.text_global,
        music=pad(conditions.music),
        keypoints=pad(conditions.keypoints),
        has_text=conditions.has_text,
        has_music=conditions.has_music,
        has_keypoints=conditions.has_keypoints,
    )
    long_mask = torch.cat([frame_mask, torch.zeros(BATCH, extra, dtype=torch.bool)], dim=1)
    long = model(pad(x_t), timesteps, conditions=padded_conditions, shape=shape, frame_mask=long_mask)

    valid = frame_mask[..., None].expand_as(short.x0)
    torch.testing.assert_close(long.x0[:, :FRAMES][valid], short.x0[valid], atol=ATOL, rtol=0)
    assert torch.all(long.x0[~long_mask[..., None].expand_as(long.x0)] == 0)
    assert torch.all(short.x0[~valid] == 0)


@torch.no_grad()
def test_shape_changes_output_only_when_given(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)

    def run(s: ShapeBatch) -> torch.Tensor:
        return model(x_t, timesteps, conditions=conditions, shape=s, frame_mask=frame_mask).x0

    base = run(shape)
    other_betas = ShapeBatch.condition(shape.gender, shape.betas + 1.0)
    other_gender = ShapeBatch.condition(1 - shape.gender, shape.betas)
    assert (run(other_betas) - base).abs().max() > 1e-3
    assert (run(other_gender) - base).abs().max() > 1e-3

    for mode in (ShapeMode.PLACEHOLDER, ShapeMode.ESTIMATE):
        mode_tensor = torch.full((BATCH,), int(mode))
        reference = run(ShapeBatch(mode=mode_tensor, gender=shape.gender, betas=shape.betas))
        ignored = ShapeBatch(mode=mode_tensor, gender=1 - shape.gender, betas=torch.full_like(shape.betas, torch.nan))
        assert torch.equal(run(ignored), reference)
        assert (reference - base).abs().max() > 1e-3


@torch.no_grad()
def test_estimate_mode_heads(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    modes = torch.tensor([ShapeMode.ESTIMATE, ShapeMode.CONDITION, ShapeMode.ESTIMATE, ShapeMode.PLACEHOLDER])
    shape = ShapeBatch(mode=modes, gender=torch.zeros(BATCH, dtype=torch.long), betas=torch.randn(BATCH, 10))
    out = model(x_t, timesteps, conditions=full_conditions(config, BATCH, FRAMES), shape=shape, frame_mask=frame_mask)
    male = out.gender_logits.softmax(dim=-1)[:, Gender.MALE]
    estimate = modes == ShapeMode.ESTIMATE
    assert out.gender_logits.shape == (BATCH, 2) and out.betas.shape == (BATCH, 10)
    assert torch.all((male[estimate] >= 0) & (male[estimate] <= 1))
    assert torch.isfinite(out.betas).all() and out.betas[estimate].abs().sum() > 0
    assert torch.all(out.gender_logits[~estimate] == 0) and torch.all(out.betas[~estimate] == 0)


def _select(conditions: ConditionBatch, index: int) -> ConditionBatch:
    """Sample ``index`` alone, giving only the modalities it has (others None)."""
    keep = slice(index, index + 1)
    has_text = bool(conditions.has_text[index])
    return ConditionBatch.create(
        text_tokens=conditions.text_tokens[keep] if has_text else None,
        text_mask=conditions.text_mask[keep] if has_text else None,
        text_global=conditions.text_global[keep] if has_text else None,
        music=conditions.music[keep] if conditions.has_music[index] else None,
        keypoints=conditions.keypoints[keep] if conditions.has_keypoints[index] else None,
    )


@torch.no_grad()
def test_mixed_task_batch_matches_single_samples(model: ShapeAwareMotionTransformer) -> None:
    """Text-only, music-only, keypoints-only and text+music in ONE batch = each run on its own."""
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)
    batched = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
    for i in range(BATCH):
        single_shape = ShapeBatch.condition(shape.gender[i : i + 1], shape.betas[i : i + 1])
        single = model(
            x_t[i : i + 1],
            timesteps[i : i + 1],
            conditions=_select(conditions, i),
            shape=single_shape,
            frame_mask=frame_mask[i : i + 1],
        ).x0
        torch.testing.assert_close(batched[i : i + 1], single, atol=ATOL, rtol=0)
    # the modalities matter: each sample differs from its unconditional version
    dropped = conditions.with_drop(torch.ones(BATCH, dtype=torch.bool))
    unconditional = model(x_t, timesteps, conditions=dropped, shape=shape, frame_mask=frame_mask).x0
    assert torch.all((batched - unconditional).flatten(1).abs().amax(dim=1) > 1e-3)


@torch.no_grad()
def test_absent_and_masked_text_are_ignored(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)
    base = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0

    garbage = conditions.text_tokens.clone()
    garbage[~conditions.has_text] = torch.inf  # samples without text
    garbage[~conditions.text_mask] = torch.nan  # padding tokens of the prompts
    global_garbage = conditions.text_global.clone()
    global_garbage[~conditions.has_text] = torch.nan
    music_garbage = conditions.music.clone()
    music_garbage[~conditions.has_music] = torch.nan
    changed = ConditionBatch.create(
        text_tokens=garbage,
        text_mask=conditions.text_mask,
        text_global=global_garbage,
        music=music_garbage,
        keypoints=conditions.keypoints,
        has_text=conditions.has_text,
        has_music=conditions.has_music,
        has_keypoints=conditions.has_keypoints,
    )
    assert torch.equal(model(x_t, timesteps, conditions=changed, shape=shape, frame_mask=frame_mask).x0, base)


@torch.no_grad()
def test_dropped_samples_see_one_null_condition(model: ShapeAwareMotionTransformer) -> None:
    """∅ is the same whatever modalities a sample had, and equals 'no modality present'."""
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, 1, FRAMES)
    x_t, timesteps, frame_mask = (x.expand(BATCH, *x.shape[1:]) for x in (x_t, timesteps, frame_mask))
    shape = ShapeBatch.condition(torch.zeros(BATCH, dtype=torch.long), torch.zeros(BATCH, 10))
    dropped = full_conditions(config, BATCH, FRAMES).with_drop(torch.ones(BATCH, dtype=torch.bool))
    out = model(x_t, timesteps, conditions=dropped, shape=shape, frame_mask=frame_mask).x0
    for i in range(1, BATCH):
        torch.testing.assert_close(out[i], out[0], atol=ATOL, rtol=0)
    nothing = ConditionBatch.create(batch_size=BATCH)
    torch.testing.assert_close(
        model(x_t, timesteps, conditions=nothing, shape=shape, frame_mask=frame_mask).x0,
        out,
        atol=ATOL,
        rtol=0,
    )


@torch.no_grad()
def test_noncausal_shape_token() -> None:
    torch.manual_seed(0)
    model = ShapeAwareMotionTransformer(tiny_config(shape_conditioning="noncausal")).eval()
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)
    base = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
    other = ShapeBatch.condition(1 - shape.gender, shape.betas - 1.0)
    assert (
        model(x_t, timesteps, conditions=conditions, shape=other, frame_mask=frame_mask).x0 - base
    ).abs().max() > 1e-3
    placeholder = ShapeBatch.placeholder(BATCH)
    nan_placeholder = ShapeBatch(
        mode=placeholder.mode, gender=placeholder.gender + 1, betas=placeholder.betas + torch.nan
    )
    assert torch.equal(
        model(x_t, timesteps, conditions=conditions, shape=placeholder, frame_mask=frame_mask).x0,
        model(x_t, timesteps, conditions=conditions, shape=nan_placeholder, frame_mask=frame_mask).x0,
    )
    assert hasattr(model.shape_tokens, "fuse")
    with pytest.raises(ValueError):
        tiny_config(shape_conditioning="sideways")


@torch.no_grad()
def test_without_global_token() -> None:
    """use_global_token=False: the condition only modulates; masking and shape modes still hold."""
    torch.manual_seed(0)
    model = ShapeAwareMotionTransformer(tiny_config(use_global_token=False)).eval()
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    shape = known_bodies(BATCH)
    out = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask).x0
    assert torch.all(out[0, FRAMES - 5 :] == 0)
    other = ShapeBatch.condition(shape.gender, shape.betas + 1.0)
    assert (
        model(x_t, timesteps, conditions=conditions, shape=other, frame_mask=frame_mask).x0 - out
    ).abs().max() > 1e-3
    dropped = conditions.with_drop(torch.ones(BATCH, dtype=torch.bool))
    assert (model(x_t, timesteps, conditions=dropped, shape=shape, frame_mask=frame_mask).x0 - out).abs().max() > 1e-3


@torch.no_grad()
def test_estimator_forward_and_padding() -> None:
    torch.manual_seed(0)
    config = tiny_estimator_config()
    estimator = EstimationModule(config).eval()
    g = torch.Generator().manual_seed(3)
    x_t = torch.randn(BATCH, 16, config.motion_dim, generator=g)
    keypoints = torch.randn(BATCH, 16, config.keypoint_dim, generator=g)
    timesteps = torch.randint(0, 50, (BATCH,), generator=g)
    frame_mask = torch.ones(BATCH, 16, dtype=torch.bool)
    frame_mask[1, 12:] = False
    shape = ShapeBatch.estimate(BATCH)
    out = estimator(
        x_t,
        timesteps,
        conditions=ConditionBatch.create(keypoints=keypoints),
        shape=shape,
        frame_mask=frame_mask,
    )
    assert out.x0.shape == (BATCH, 16, 142) and torch.all(out.x0[1, 12:] == 0)
    male = out.gender_logits.softmax(-1)[:, Gender.MALE]
    assert torch.all((male >= 0) & (male <= 1)) and out.betas.shape == (BATCH, 10) and torch.isfinite(out.betas).all()

    longer = torch.cat([frame_mask, torch.zeros(BATCH, 4, dtype=torch.bool)], dim=1)
    pad = lambda x: torch.cat([x, torch.randn(BATCH, 4, x.shape[2])], dim=1)  # noqa: E731
    out_long = estimator(
        pad(x_t),
        timesteps,
        conditions=ConditionBatch.create(keypoints=pad(keypoints)),
        shape=shape,
        frame_mask=longer,
    )
    torch.testing.assert_close(out_long.x0[:, :16], out.x0, atol=ATOL, rtol=0)
    torch.testing.assert_close(out_long.betas, out.betas, atol=ATOL, rtol=0)

    with pytest.raises(ValueError, match="ESTIMATE"):
        estimator(
            x_t,
            timesteps,
            conditions=ConditionBatch.create(keypoints=keypoints),
            shape=ShapeBatch.placeholder(BATCH),
            frame_mask=frame_mask,
        )


@torch.no_grad()
def test_the_proportion_shape_head_starts_at_the_estimate_it_is_added_to() -> None:
    """A warm start from an estimator without the direct path reads the same shape until the path has
    trained (its last layer starts at zero); once trained it moves gender and β̂ by the proportions alone."""
    torch.manual_seed(0)
    plain = EstimationModule(tiny_estimator_config()).eval()
    config = dataclasses.replace(tiny_estimator_config(), proportion_shape_head=True)
    direct = EstimationModule(config).eval()
    missing, unexpected = direct.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and missing and all(name.startswith("proportion_shape.") for name in missing)
    g = torch.Generator().manual_seed(5)
    x_t = torch.randn(BATCH, 16, config.motion_dim, generator=g)
    timesteps = torch.randint(0, 50, (BATCH,), generator=g)
    inputs = {
        "conditions": ConditionBatch.create(keypoints=torch.rand(BATCH, 16, config.keypoint_dim, generator=g)),
        "shape": ShapeBatch.estimate(BATCH),
        "frame_mask": torch.ones(BATCH, 16, dtype=torch.bool),
    }
    before, started = plain(x_t, timesteps, **inputs), direct(x_t, timesteps, **inputs)
    for name in ("x0", "gender_logits", "betas"):
        assert torch.equal(getattr(started, name), getattr(before, name)), name
    direct.proportion_shape.net[-1].weight.normal_()
    trained = direct(x_t, timesteps, **inputs)
    assert torch.equal(trained.x0, before.x0)
    assert (trained.gender_logits - before.gender_logits).abs().min() > 0
    assert (trained.betas - before.betas).abs().min() > 0


def test_every_parameter_gets_a_gradient() -> None:
    """Static graph: one mixed batch reaches every parameter (DDP without find_unused_parameters)."""
    torch.manual_seed(0)
    model = ShapeAwareMotionTransformer(tiny_config(dropout=0.1)).train()
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES).with_drop(torch.tensor([False, False, False, True]))
    shape = ShapeBatch(
        mode=torch.tensor([ShapeMode.CONDITION, ShapeMode.ESTIMATE, ShapeMode.PLACEHOLDER, ShapeMode.CONDITION]),
        gender=torch.tensor([0, 1, 0, 1]),
        betas=torch.randn(BATCH, 10),
    )
    out = model(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)
    (out.x0.square().sum() + out.gender_logits.sum() + out.betas.sum()).backward()
    missing = [name for name, p in model.named_parameters() if p.grad is None]
    assert not missing


@torch.no_grad()
def test_bf16_autocast_forward(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = model(x_t, timesteps, conditions=conditions, shape=known_bodies(BATCH), frame_mask=frame_mask)
    reference = model(x_t, timesteps, conditions=conditions, shape=known_bodies(BATCH), frame_mask=frame_mask)
    assert torch.isfinite(out.x0).all()
    assert (out.x0.float() - reference.x0).abs().max() < 0.1 * reference.x0.abs().max()


def test_input_validation(model: ShapeAwareMotionTransformer) -> None:
    config = model.config
    x_t, timesteps, frame_mask = motion_inputs(config, BATCH, FRAMES)
    conditions = full_conditions(config, BATCH, FRAMES)
    with pytest.raises(ValueError):
        model(x_t, timesteps.float(), conditions=conditions, shape=known_bodies(BATCH), frame_mask=frame_mask)
    with pytest.raises(ValueError):
        model(x_t, timesteps, conditions=conditions, shape=known_bodies(BATCH - 1), frame_mask=frame_mask)
    with pytest.raises(ValueError):
        ConditionBatch.create(has_music=torch.ones(2, dtype=torch.bool), batch_size=2)


def test_config_round_trip() -> None:
    for config in (OdorikoConfig.paper(), OdorikoConfig.demo(), OdorikoConfig(generator=tiny_config())):
        assert OdorikoConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    with pytest.raises(ValueError, match="unknown"):
        SAMTConfig.from_dict({**SAMTConfig.demo().to_dict(), "latnet_dim": 3})
    with pytest.raises(ValueError):
        SAMTConfig(latent_dim=30, num_heads=4)
    # A config.json written before proportion_norm existed is the per-window LayerNorm it was trained with.
    older = {k: v for k, v in EstimatorConfig().to_dict().items() if k != "proportion_norm"}
    assert EstimatorConfig.from_dict(older).proportion_norm == "layer"
    with pytest.raises(ValueError, match="proportion_norm"):
        EstimatorConfig(proportion_norm="instance")
    # ... and one written before proportion_shape_head existed has no direct path to load into.
    assert not EstimatorConfig.from_dict(older).proportion_shape_head


def _expected_samt_parameters(c: SAMTConfig) -> int:
    """The count implied by the architecture description, computed from the config alone."""
    d, f = c.latent_dim, c.ff_dim
    linear = lambda i, o: i * o + o  # noqa: E731
    stream = 6 * d + linear(d, 3 * d) + linear(d, d) + linear(d, f) + linear(f, d)  # adaLN table, qkv, out, FF
    kv_only_stream = 2 * d + linear(d, 2 * d)  # the text stream of the last multimodal block
    blocks = (c.num_multimodal_blocks - 1) * 2 * stream + (stream + kv_only_stream) + c.num_refinement_blocks * stream
    k = c.frames_per_token
    embeddings = (
        linear(k * (c.motion_dim + (k > 1)), d)  # motion patches, with each frame's validity bit at k > 1
        + 2 * linear(d, d)  # timestep MLP
        + linear(d, 6 * d)  # shared adaLN projection
        + linear(c.text_token_dim, d)
        + linear(c.text_global_dim, d)
        + sum(linear(k * m, d) + linear(d, d) + linear(m, d) for m in (c.music_dim, c.keypoint_dim))  # adapter, pool
        + 3 * d  # null text token, null global, null frame
    )
    shape = 2 * d + linear(c.num_betas, d) + linear(d, d) + 2 * d  # gender table, β MLP, estimate/placeholder
    if c.shape_conditioning == "noncausal":
        shape += linear(2 * d, d)
    heads = 2 * d + 2 * linear(d, d) + linear(d, 2) + linear(d, c.num_betas)  # ShapeHead
    output = 2 * d + linear(d, k * c.motion_dim)
    return blocks + embeddings + shape + heads + output


@pytest.mark.parametrize("frames_per_token", [1, 3])
@pytest.mark.parametrize("shape_conditioning", ["causal", "noncausal"])
def test_parameter_count_matches_architecture(shape_conditioning: str, frames_per_token: int) -> None:
    tiny = tiny_config(shape_conditioning=shape_conditioning, frames_per_token=frames_per_token)
    assert sum(p.numel() for p in ShapeAwareMotionTransformer(tiny).parameters()) == _expected_samt_parameters(tiny)


def test_paper_parameter_count() -> None:
    model = OdorikoModel(OdorikoConfig.paper())
    generator = model.num_parameters(part="generator")
    assert generator == _expected_samt_parameters(SAMTConfig.paper())
    assert model.num_parameters() == generator + model.num_parameters(part="estimator")
    estimator = model.num_parameters(part="estimator")
    print(
        f"paper: generator {generator / 1e6:.2f}M + estimator {estimator / 1e6:.2f}M "
        f"= {model.num_parameters() / 1e6:.2f}M (paper reports 44M)"
    )
