import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file
from training_fixtures import TINY_MODEL, TINY_TRAINING, tiny_samples

from odoriko_core.conditions import TextEncoder
from odoriko_core.model.config import OdorikoConfig
from odoriko_core.motion.normalization import MotionStats
from odoriko_core.pipeline import Odoriko
from odoriko_core.training import Trainer, load_prepared, prepare, save_prepared
from odoriko_core.training.batching import estimation_batch, generation_batch
from odoriko_core.training.config import LOW_NOISE_TIMESTEPS, TrainConfig
from odoriko_core.training.run_config import config_of_run
from odoriko_core.training.trainer import learning_rate_at

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def data():
    return prepare(tiny_samples(), text_encoder=TextEncoder(), show_progress=False)


def make_trainer(
    data, out_dir: Path, train_config: TrainConfig = TINY_TRAINING, model_config: OdorikoConfig = TINY_MODEL
) -> Trainer:
    return Trainer(
        data,
        model_config=model_config,
        train_config=train_config,
        out_dir=out_dir,
        body_model_id="odoriko-procedural-v1",
    )


def parameters(trainer: Trainer) -> dict[str, torch.Tensor]:
    return {name: p.detach().clone() for name, p in trainer.model.named_parameters()}


def test_batches_pad_with_masks_and_keep_shapes(data) -> None:
    generator = torch.Generator().manual_seed(0)
    batch = generation_batch(data, [0, 1, 5], generator=generator, placeholder_probability=0.0)
    assert batch.x0.shape == (3, 55, 136) and batch.frame_mask.sum(1).tolist() == [30, 35, 55]
    assert torch.all(batch.x0[0, 30:] == 0)
    assert batch.conditions.has_text.all() and batch.shape.mode.tolist() == [0, 0, 0]
    assert torch.equal(batch.shape.gender, torch.tensor([0, 1, 1]))
    estimation = estimation_batch(data, [2, 3], generator=generator, min_frames=16)
    assert estimation.x0.shape[-1] == 142 and estimation.conditions.keypoints.shape[-1] == 54
    assert estimation.shape.mode.tolist() == [1, 1]


def with_dances(data, dance_indices: tuple[int, ...]):
    """`data` with those samples turned into dances on one random 200-frame track."""
    samples = [
        dataclasses.replace(sample, task="m2d", music_track=0, music_offset=0) if i in dance_indices else sample
        for i, sample in enumerate(data.samples)
    ]
    return dataclasses.replace(
        data,
        samples=samples,
        music=[torch.randn(200, 37)],
        music_stats=MotionStats(mean=torch.zeros(37), std=torch.ones(37)),
    )


def test_captioned_dances_also_train_on_the_music_alone(data) -> None:
    """A sample with music and captions loses its caption with `music_only_probability`; text-only
    samples always keep theirs."""
    with_music = with_dances(data, (0,))
    for probability, expected in ((0.0, [True, True]), (1.0, [False, True])):
        batch = generation_batch(
            with_music, [0, 1], generator=torch.Generator().manual_seed(0), music_only_probability=probability
        )
        assert batch.conditions.has_text.tolist() == expected and batch.conditions.has_music.tolist() == [True, False]
    mixed = [
        generation_batch(with_music, [0], generator=torch.Generator().manual_seed(seed), music_only_probability=0.5)
        for seed in range(40)
    ]
    dropped = sum(batch.conditions.text_tokens is None for batch in mixed)
    assert 8 <= dropped <= 32  # about half of 40


def test_caption_tokens_can_be_dropped_but_never_the_first(data) -> None:
    def batch(seed: int, probability: float):  # noqa: ANN202
        generator = torch.Generator().manual_seed(seed)
        return generation_batch(data, [0, 1, 2], generator=generator, text_token_drop_probability=probability)

    dropped, total = 0, 0
    for seed in range(20):
        full, mask = batch(seed, 0.0).conditions.text_mask, batch(seed, 0.5).conditions.text_mask
        assert torch.equal(mask[:, 0], full[:, 0]) and not (mask & ~full).any()
        dropped, total = dropped + int((full & ~mask).sum()), total + int(full[:, 1:].sum())
    assert 0.35 <= dropped / total <= 0.65  # about half of the tokens after the first


def test_dance_fraction_sets_the_share_of_dances_per_batch(data, tmp_path: Path) -> None:
    """With `dance_fraction` each generation slot is a dance with that probability, whatever the data's own
    mix (here 2 dances of 6 samples); without it the draw is uniform over all of them."""
    with_music = with_dances(data, (0, 1))

    def share_of_dances(fraction: float | None) -> float:
        config = dataclasses.replace(TINY_TRAINING, batch_size=50, dance_fraction=fraction)
        trainer = Trainer(
            with_music, model_config=TINY_MODEL, train_config=config, out_dir=tmp_path, body_model_id="procedural"
        )
        drawn = [i for seed in range(8) for i in trainer._generation_share(torch.Generator().manual_seed(seed))]
        assert len(drawn) == 400 and set(drawn) <= set(range(6))
        return sum(i in (0, 1) for i in drawn) / len(drawn)

    assert share_of_dances(1.0) == 1.0 and share_of_dances(0.0) == 0.0
    assert 0.7 <= share_of_dances(0.8) <= 0.9
    assert 0.25 <= share_of_dances(None) <= 0.42  # 2 of 6
    with pytest.raises(ValueError, match="needs m2d samples"):
        Trainer(
            data,
            model_config=TINY_MODEL,
            train_config=dataclasses.replace(TINY_TRAINING, dance_fraction=0.3),
            out_dir=tmp_path,
            body_model_id="procedural",
        )
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        share_of_dances(1.5)


def test_music_samples_can_train_at_high_noise(data, tmp_path: Path) -> None:
    """With `music_high_noise_probability` a dance's timestep moves to the schedule's upper half that
    often; text samples keep the uniform draw, and probability 0 draws exactly what the schedule does."""
    batch = generation_batch(with_dances(data, (0, 1)), list(range(6)), generator=torch.Generator().manual_seed(0))
    assert batch.conditions.has_music.tolist() == [True, True, False, False, False, False]

    def timesteps(probability: float) -> torch.Tensor:
        config = dataclasses.replace(TINY_TRAINING, music_high_noise_probability=probability)
        trainer = Trainer(data, model_config=TINY_MODEL, train_config=config, out_dir=tmp_path, body_model_id="p")
        return torch.stack([trainer.objective._timesteps(batch, torch.Generator().manual_seed(s)) for s in range(300)])

    schedule = make_trainer(data, tmp_path).objective.schedule
    half = schedule.num_train_timesteps // 2
    seeds = [torch.Generator().manual_seed(s) for s in range(300)]
    uniform = torch.stack([schedule.sample_timesteps(6, generator=generator) for generator in seeds])
    assert torch.equal(timesteps(0.0), uniform)
    always, sometimes = timesteps(1.0), timesteps(0.5)
    assert bool((always[:, :2] >= half).all()) and always[:, :2].unique().numel() == half
    assert torch.equal(always[:, 2:], uniform[:, 2:])
    assert 0.65 <= (sometimes[:, :2] >= half).float().mean() <= 0.85  # 1/2 + 1/2 · 1/2
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        timesteps(1.2)


def test_samples_can_train_at_the_lowest_noise_levels(data, tmp_path: Path) -> None:
    """With `low_noise_probability` any sample, text or dance, moves to t < LOW_NOISE_TIMESTEPS that often,
    and every one of those levels is drawn."""
    batch = generation_batch(with_dances(data, (0, 1)), list(range(6)), generator=torch.Generator().manual_seed(0))

    def timesteps(probability: float) -> torch.Tensor:
        config = dataclasses.replace(TINY_TRAINING, low_noise_probability=probability)
        trainer = Trainer(data, model_config=TINY_MODEL, train_config=config, out_dir=tmp_path, body_model_id="p")
        return torch.stack([trainer.objective._timesteps(batch, torch.Generator().manual_seed(s)) for s in range(300)])

    always, sometimes = timesteps(1.0), timesteps(0.5)
    assert bool((always < LOW_NOISE_TIMESTEPS).all()) and always.unique().numel() == LOW_NOISE_TIMESTEPS
    low_share = (sometimes < LOW_NOISE_TIMESTEPS).float().mean()
    assert 0.5 <= low_share <= 0.63  # 1/2 + 1/2 · 6/50
    with pytest.raises(ValueError, match=r"low_noise_probability must be in \[0, 1\]"):
        timesteps(-0.1)


def test_shape_losses_cannot_read_the_true_motion(data, tmp_path: Path) -> None:
    """The shape heads are supervised on a pure-noise readout: the same keypoints and shapes with a
    different true motion give the same shape losses (the x0 loss, which must see it, differs)."""
    trainer = make_trainer(data, tmp_path)
    trainer.model.eval()  # no dropout, so the two passes differ only by their inputs
    batch = estimation_batch(data, [2, 3], generator=torch.Generator().manual_seed(0), min_frames=16)
    other = dataclasses.replace(batch, x0=torch.randn(batch.x0.shape, generator=torch.Generator().manual_seed(1)))
    first, second = (trainer.objective(None, b, torch.Generator().manual_seed(5)) for b in (batch, other))
    assert torch.equal(first["betas"], second["betas"]) and torch.equal(first["gender"], second["gender"])
    assert not torch.equal(first["estimation"], second["estimation"])


def test_training_lowers_the_loss_and_saves_a_loadable_checkpoint(data, tmp_path: Path) -> None:
    trainer = make_trainer(data, tmp_path)
    first = trainer.train_step()["total"]
    trainer.fit(until=25, show_progress=False)
    assert trainer.history.losses["total"][-1] < first
    model = Odoriko.from_pretrained(tmp_path / "checkpoint")
    assert model.checkpoint.metadata["step"] == 25
    # The inference weights are the EMA weights, which lag the raw ones.
    raw = dict(trainer.model.named_parameters())
    for name, value in trainer.ema.items():
        assert torch.equal(model.model.state_dict()[name], value)
    assert any(not torch.equal(trainer.ema[name], raw[name]) for name in trainer.ema)


def test_train_only_moves_the_named_parameters_and_nothing_else(data, tmp_path: Path) -> None:
    heads_only = dataclasses.replace(TINY_TRAINING, batch_size=0, train_only=("estimator.shape_head",))
    estimator = dataclasses.replace(TINY_MODEL.estimator, proportion_norm="batch")
    trainer = make_trainer(data, tmp_path, heads_only, dataclasses.replace(TINY_MODEL, estimator=estimator))
    before = {name: value.clone() for name, value in trainer.model.state_dict().items()}
    trainer.fit(until=4, show_progress=False)
    after = trainer.model.state_dict()
    moved = {name for name in before if not torch.equal(before[name], after[name])}
    assert moved and all(name.startswith("estimator.shape_head") for name in moved)
    # Buffers too: the frozen BatchNorm of the proportions keeps its statistics, so the motion cannot move.
    assert any("running_mean" in name for name in before) and not any("running" in name for name in moved)
    with pytest.raises(ValueError, match="matches no parameter"):
        make_trainer(data, tmp_path / "none", dataclasses.replace(heads_only, train_only=("estimator.absent",)))


def test_train_only_gathers_the_statistics_of_a_trained_path(data, tmp_path: Path) -> None:
    """The direct path's BatchNorm has no parameters, yet it is under the trained prefix: it must learn the
    proportions' scaling (the frozen token path's layers must not)."""
    direct_only = dataclasses.replace(TINY_TRAINING, batch_size=0, train_only=("estimator.proportion_shape",))
    estimator = dataclasses.replace(TINY_MODEL.estimator, proportion_shape_head=True, dropout=0.1)
    trainer = make_trainer(data, tmp_path, direct_only, dataclasses.replace(TINY_MODEL, estimator=estimator))
    before = {name: value.clone() for name, value in trainer.model.state_dict().items()}
    trainer.fit(until=3, show_progress=False)
    after = trainer.model.state_dict()
    moved = {name for name in before if not torch.equal(before[name], after[name])}
    assert "estimator.proportion_shape.net.0.running_mean" in moved
    assert all(name.startswith("estimator.proportion_shape.") for name in moved)
    dropouts = [module for module in trainer.model.estimator.modules() if isinstance(module, torch.nn.Dropout)]
    assert dropouts and not any(module.training for module in dropouts)
    # Batch statistics need a batch: one window a step is refused up front, not deep inside BatchNorm.
    with pytest.raises(ValueError, match="at least 2 estimation windows"):
        make_trainer(
            data,
            tmp_path / "one",
            dataclasses.replace(direct_only, estimation_batch_size=1),
            dataclasses.replace(TINY_MODEL, estimator=estimator),
        )


def test_prepared_data_round_trips_and_refuses_other_data(data, tmp_path: Path) -> None:
    path = tmp_path / "prepared.safetensors"
    save_prepared(data, path, key="corpus-a")
    assert load_prepared(path, key="corpus-b") is None and load_prepared(tmp_path / "absent", key="corpus-a") is None
    loaded = load_prepared(path, key="corpus-a")
    assert len(loaded.samples) == len(data.samples) and len(loaded.captions) == len(data.captions)
    for ours, theirs in zip(data.samples, loaded.samples, strict=True):
        for name in ("task", "gender", "shape_known", "caption_ids", "music_track", "music_offset"):
            assert getattr(ours, name) == getattr(theirs, name)
        for name in ("motion", "betas", "estimation_motion", "keypoints"):
            a, b = getattr(ours, name), getattr(theirs, name)
            assert (a is None and b is None) or torch.equal(a, b)
    for (tokens, sentence), (loaded_tokens, loaded_sentence) in zip(data.captions, loaded.captions, strict=True):
        assert torch.equal(tokens, loaded_tokens) and torch.equal(sentence, loaded_sentence)
    assert all(torch.equal(a, b) for a, b in zip(data.music, loaded.music, strict=True))
    assert torch.equal(loaded.generation_stats.std, data.generation_stats.std)
    # A run on the loaded data takes the same steps as one on the prepared data.
    first, second = make_trainer(data, tmp_path / "a"), make_trainer(loaded, tmp_path / "b")
    assert first.train_step() == second.train_step()


def test_a_time_budget_stops_and_saves(data, tmp_path: Path) -> None:
    """`max_seconds` (the CLI's --minutes) ends a session early with a checkpoint at the step reached."""
    trainer = make_trainer(data, tmp_path)
    trainer.fit(until=1000, max_seconds=0.0, show_progress=False)
    assert trainer.step == 1
    assert Odoriko.from_pretrained(tmp_path / "checkpoint").checkpoint.metadata["step"] == 1


def test_the_learning_rate_holds_then_cools_down_linearly_to_zero() -> None:
    config = TrainConfig(steps=10, learning_rate=1e-3, lr_decay_steps=4)
    rates = [learning_rate_at(step, config) for step in range(10)]
    assert rates == pytest.approx([1e-3] * 6 + [1e-3, 7.5e-4, 5e-4, 2.5e-4])
    assert learning_rate_at(12, config) == 0.0
    assert {learning_rate_at(step, TrainConfig(steps=10, learning_rate=1e-3)) for step in range(12)} == {1e-3}
    for bad in (-1, 11):
        with pytest.raises(ValueError, match="lr_decay_steps"):
            TrainConfig(steps=10, lr_decay_steps=bad)


def test_the_optimizer_takes_each_step_at_the_scheduled_rate(data, tmp_path: Path) -> None:
    """A resumed run takes its rate from the step it resumed at, not from the saved optimizer."""
    config = dataclasses.replace(TINY_TRAINING, steps=6, lr_decay_steps=4)
    trainer = make_trainer(data, tmp_path, config)
    trainer.fit(until=4, show_progress=False)
    assert trainer.optimizer.param_groups[0]["lr"] == pytest.approx(config.learning_rate * 3 / 4)
    resumed = make_trainer(data, tmp_path, config)
    assert resumed.resume() and resumed.step == 4
    resumed.train_step()
    assert resumed.optimizer.param_groups[0]["lr"] == pytest.approx(config.learning_rate * 2 / 4)


def test_resume_continues_exactly(data, tmp_path: Path) -> None:
    straight = make_trainer(data, tmp_path / "straight")
    straight.fit(show_progress=False)
    interrupted = make_trainer(data, tmp_path / "interrupted")
    interrupted.fit(until=3, show_progress=False)
    resumed = make_trainer(data, tmp_path / "interrupted")
    assert resumed.resume() and resumed.step == 3
    resumed.fit(show_progress=False)
    for name, value in parameters(straight).items():
        assert torch.equal(value, parameters(resumed)[name]), name
    assert straight.history.losses["total"] == resumed.history.losses["total"]


def test_a_run_saved_before_a_config_field_existed_resumes_as_it_began(data, tmp_path: Path) -> None:
    """Runs saved before `proportion_norm` existed hold no such key: the CLI rebuilds their LayerNorm
    estimator rather than today's default, and the trainer resumes it; a different generator is refused."""
    trainer = make_trainer(data, tmp_path)  # TINY_MODEL's estimator has the LayerNorm
    trainer.fit(until=2, show_progress=False)
    meta_path = tmp_path / "training_state.json"
    meta = json.loads(meta_path.read_text())
    del meta["model_config"]["estimator"]["proportion_norm"]
    meta_path.write_text(json.dumps(meta))
    today = dataclasses.replace(
        TINY_MODEL, estimator=dataclasses.replace(TINY_MODEL.estimator, proportion_norm="batch")
    )
    config = config_of_run(tmp_path, requested=today)
    assert config == TINY_MODEL
    resumed = Trainer(
        data, model_config=config, train_config=TINY_TRAINING, out_dir=tmp_path, body_model_id="odoriko-procedural-v1"
    )
    assert resumed.resume() and resumed.step == 2
    wider = dataclasses.replace(TINY_MODEL, generator=dataclasses.replace(TINY_MODEL.generator, frames_per_token=4))
    with pytest.raises(ValueError, match="another generator config"):
        config_of_run(tmp_path, requested=wider)
    assert config_of_run(tmp_path / "new", requested=today) == today
    # A new run warm-started from a checkpoint keeps that checkpoint's estimator (its weights' scaling).
    assert config_of_run(tmp_path / "new", requested=today, init_from=TINY_MODEL) == TINY_MODEL
    # --proportion-norm and --proportion-shape-head replace those fields of the checkpoint's estimator, and
    # cannot change a resumed run's.
    chosen = config_of_run(
        tmp_path / "new", requested=today, init_from=TINY_MODEL, estimator_changes={"proportion_norm": "batch"}
    )
    assert chosen == dataclasses.replace(TINY_MODEL, estimator=today.estimator)
    direct = config_of_run(
        tmp_path / "new", requested=today, init_from=TINY_MODEL, estimator_changes={"proportion_shape_head": True}
    )
    assert direct.estimator == dataclasses.replace(TINY_MODEL.estimator, proportion_shape_head=True)
    for changes in ({"proportion_norm": "batch"}, {"proportion_shape_head": True}):
        with pytest.raises(ValueError, match="holds a run whose estimator has"):
            config_of_run(tmp_path, requested=TINY_MODEL, estimator_changes=changes)
    assert config_of_run(tmp_path, requested=TINY_MODEL, estimator_changes={"proportion_norm": "layer"}) == TINY_MODEL


def test_warm_start_copies_what_fits_and_reports_the_rest(data, tmp_path: Path) -> None:
    """A run on a config with a wider music input starts from a trained run: every tensor that fits is
    copied (model and EMA), the reshaped music adapter keeps its fresh initialisation and is reported."""
    trained = make_trainer(data, tmp_path / "trained")
    trained.fit(until=2, show_progress=False)
    source = trained.inference_checkpoint()
    wider = dataclasses.replace(
        TINY_MODEL, generator=dataclasses.replace(TINY_MODEL.generator, music_dim=TINY_MODEL.generator.music_dim + 3)
    )
    started = make_trainer(data, tmp_path / "new", model_config=wider)
    fresh = started.warm_start(source)
    assert fresh == ["generator.conditions.music.adapter.0.weight", "generator.conditions.music.pooled.weight"]
    for name, value in started.model.state_dict().items():
        if name not in fresh:
            assert torch.equal(value, source.state_dict[name]), name
            assert name not in started.ema or torch.equal(started.ema[name], value)
    started.fit(until=1, show_progress=False)
    with pytest.raises(ValueError, match="before training"):
        started.warm_start(source)
    # The run's checkpoints keep the lineage of the one it started from, across a resume too.
    assert started.inference_checkpoint().metadata["started_from"] == source.metadata
    resumed = make_trainer(data, tmp_path / "new", model_config=wider)
    assert resumed.resume()
    assert resumed.inference_checkpoint().metadata["started_from"] == json.loads(json.dumps(source.metadata))
    assert "started_from" not in source.metadata


RUN_SCRIPT = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from odoriko_core.conditions import TextEncoder
    from odoriko_core.training import Trainer, init_distributed, prepare
    from training_fixtures import TINY_MODEL, TINY_TRAINING, tiny_samples

    init_distributed()
    data = prepare(tiny_samples(), text_encoder=TextEncoder(), show_progress=False)
    trainer = Trainer(data, model_config=TINY_MODEL, train_config=TINY_TRAINING, out_dir=Path(sys.argv[1]),
                      body_model_id="odoriko-procedural-v1")
    trainer.resume()
    trainer.fit(show_progress=False)
    if len(sys.argv) > 2:
        import torch
        import torch.distributed as dist
        flat = torch.cat([p.detach().flatten() for p in trainer.model.parameters()])
        Path(sys.argv[2], f"rank{dist.get_rank()}.txt").write_text(repr(flat.double().sum().item()) + " "
                                                                   + repr(flat.abs().double().sum().item()))
    """
)


def _environment() -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": f"{TESTS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "OMP_NUM_THREADS": "1",
    }


def test_killed_run_resumes_identically(tmp_path: Path) -> None:
    script = tmp_path / "run.py"
    script.write_text(RUN_SCRIPT)
    run_dir = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, str(script), str(run_dir)], env=_environment())
    state = run_dir / "training_state.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if state.is_file() and json.loads(state.read_text())["step"] >= 2:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    killed_at = json.loads(state.read_text())["step"]
    assert 1 <= killed_at < TINY_TRAINING.steps, "the run finished before it could be killed"
    subprocess.run([sys.executable, str(script), str(run_dir)], env=_environment(), check=True)
    # The reference runs in the same environment (thread count decides float reduction order).
    subprocess.run([sys.executable, str(script), str(tmp_path / "straight")], env=_environment(), check=True)
    resumed, straight = (
        load_file(str(path / "training_state.safetensors")) for path in (run_dir, tmp_path / "straight")
    )
    assert json.loads(state.read_text())["step"] == TINY_TRAINING.steps
    assert resumed.keys() == straight.keys()
    for name, value in straight.items():
        assert torch.equal(value, resumed[name]), name


def test_two_process_ddp_keeps_replicas_identical(tmp_path: Path) -> None:
    script = tmp_path / "run.py"
    script.write_text(RUN_SCRIPT)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--nproc-per-node=2",
            "--master-port=29533",
            str(script),
            str(tmp_path / "ddp"),
            str(tmp_path),
        ],
        env=_environment(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    rank0, rank1 = (tmp_path / "rank0.txt").read_text(), (tmp_path / "rank1.txt").read_text()
    assert rank0 == rank1
    assert json.loads((tmp_path / "ddp" / "training_state.json").read_text())["world_size"] == 2


def test_a_zero_generation_batch_trains_the_estimator_alone(data, tmp_path: Path) -> None:
    """With the proportions standardised per feature over the training windows, as the demo estimator."""
    model = dataclasses.replace(
        TINY_MODEL, estimator=dataclasses.replace(TINY_MODEL.estimator, proportion_norm="batch")
    )
    config = dataclasses.replace(TINY_TRAINING, batch_size=0, estimation_batch_size=4)
    trainer = Trainer(
        data, model_config=model, train_config=config, out_dir=tmp_path, body_model_id="odoriko-procedural-v1"
    )
    before = parameters(trainer)
    terms = trainer.train_step()
    assert "generation" not in terms and "gender" in terms
    after = parameters(trainer)
    assert all(torch.equal(after[name], value) for name, value in before.items() if name.startswith("generator."))
    assert any(not torch.equal(after[name], value) for name, value in before.items() if name.startswith("estimator."))
    running_mean = trainer.model.estimator.proportions[0].running_mean
    assert not torch.equal(running_mean, torch.zeros_like(running_mean))  # the windows' statistics, kept
    trainer.save()
    loaded = Odoriko.from_pretrained(tmp_path / "checkpoint").model.estimator
    torch.testing.assert_close(loaded.proportions[0].running_mean, running_mean)
    with pytest.raises(ValueError, match="one of them"):
        dataclasses.replace(TINY_TRAINING, batch_size=0, estimation_batch_size=0)
