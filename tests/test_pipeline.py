from pathlib import Path

import numpy as np
import pytest
import soundfile
import torch
from training_fixtures import TINY_MODEL

from odoriko_core.body import Shape
from odoriko_core.checkpoint import CheckpointError
from odoriko_core.motion import MAX_WINDOW_FRAMES, clip_joints
from odoriko_core.pipeline import Odoriko


@pytest.fixture(scope="module")
def model() -> Odoriko:
    return Odoriko.untrained(TINY_MODEL)


def test_generate_gives_one_grounded_clip_per_shape(model: Odoriko) -> None:
    shapes = [Shape("female"), Shape("male", betas=[2.0] + [0.0] * 9), Shape()]
    clips = model.generate(text="a person walks forward", shapes=shapes, num_frames=30, steps=5)
    assert [clip.shape for clip in clips] == shapes and all(clip.num_frames == 30 for clip in clips)
    assert clips[0].metadata["prompt"] == "a person walks forward"
    lowest = min(
        float(
            model.body(c.shape.gender)
            .forward(
                global_orient=c.global_orient,
                body_pose=c.body_pose,
                betas=np.tile(c.shape.betas_array(), (30, 1)),
                transl=c.transl,
            )
            .vertices[..., 2]
            .min()
        )
        for c in clips
    )
    assert abs(lowest) < 1e-6


def test_same_seed_same_motion_and_locked_noise_differs_only_by_shape(model: Odoriko) -> None:
    shapes = [Shape("female"), Shape("female")]
    first = model.generate(text="a person jumps", shapes=shapes, num_frames=20, steps=5, seed=3)
    again = model.generate(text="a person jumps", shapes=shapes, num_frames=20, steps=5, seed=3)
    assert np.array_equal(first[0].body_pose, again[0].body_pose)
    assert np.allclose(first[0].body_pose, first[1].body_pose, atol=1e-4)  # identical bodies, shared noise
    free = model.generate(text="a person jumps", shapes=shapes, num_frames=20, steps=5, seed=3, lock_noise=False)
    assert not np.allclose(free[0].body_pose, free[1].body_pose, atol=1e-3)


def test_shape_guidance_is_on_by_default_and_the_cli_can_turn_it_off(model: Odoriko) -> None:
    from odoriko_core.cli import build_parser
    from odoriko_core.cli.flags import given

    shapes = [Shape("female", [1.5] + [0.0] * 9)]
    guided = model.generate(text="a person walks", shapes=shapes, num_frames=20, steps=3)[0]
    plain = model.generate(text="a person walks", shapes=shapes, num_frames=20, steps=3, shape_guidance=False)[0]
    assert guided.metadata["shape_guidance"] == "true" and plain.metadata["shape_guidance"] == "false"
    assert not np.allclose(guided.body_pose, plain.body_pose)
    command = ["generate", "--text", "a person walks", "--out", "walk.npz"]
    assert given(build_parser().parse_args(command), "shape_guidance") == {}
    off = build_parser().parse_args([*command, "--no-shape-guidance"])
    assert given(off, "shape_guidance") == {"shape_guidance": False}


def test_guidance_flags_reach_generate_and_evaluate_only_when_given() -> None:
    from odoriko_core.cli import build_parser
    from odoriko_core.cli.flags import given

    flags = ("guidance", "guidance_min_timestep", "shape_guidance")
    for command in (["generate", "--text", "a person walks", "--out", "walk.npz"], ["evaluate", "--quick"]):
        assert given(build_parser().parse_args(command), *flags) == {}
        asked = build_parser().parse_args([*command, "--guidance", "3.5", "--guidance-min-timestep", "0"])
        assert given(asked, *flags) == {"guidance": 3.5, "guidance_min_timestep": 0}


def test_long_requests_are_windowed_and_report_progress(model: Odoriko) -> None:
    reports: list[float] = []
    frames = MAX_WINDOW_FRAMES + 100
    (clip,) = model.generate(text="a person walks", num_frames=frames, steps=4, progress=reports.append)
    assert clip.num_frames == frames
    assert reports == sorted(reports) and reports[-1] == pytest.approx(1.0) and len(reports) == 2 * 4
    joints = clip_joints(clip, model.body("neutral"))
    assert torch.isfinite(joints).all()


def test_music_conditions_and_names_the_clip(model: Odoriko, tmp_path: Path) -> None:
    rate = 22050
    time = np.arange(4 * rate) / rate
    audio = (np.sin(2 * np.pi * 220 * time) * (np.mod(time, 0.5) < 0.05)).astype(np.float32)
    soundfile.write(tmp_path / "clicks.wav", audio, rate)
    (clip,) = model.generate(music=tmp_path / "clicks.wav", steps=3)
    assert clip.num_frames == 80 and clip.metadata["music"] == "clicks.wav"
    with pytest.raises(ValueError, match="shorter than"):
        model.generate(music=tmp_path / "clicks.wav", num_frames=100, steps=3)


def test_estimate_returns_a_shape_and_a_motion(model: Odoriko) -> None:
    keypoints = np.concatenate([np.random.default_rng(0).uniform(100, 900, (24, 18, 2)), np.ones((24, 18, 1))], -1)
    result = model.estimate(keypoints=keypoints, steps=3)
    assert result.clip.num_frames == 24 and 0.0 <= result.male_probability <= 1.0
    assert result.shape.gender in ("female", "male") and len(result.shape.betas) == 10
    assert result.keypoints is not None and result.keypoints.shape == (24, 18, 3)  # what the studio shows
    assert np.abs(result.keypoints[..., :2]).max() <= 0.5 and result.seen_fraction == 1.0


def test_estimation_windows_are_as_long_as_the_trained_ones(model: Odoriko, monkeypatch: pytest.MonkeyPatch) -> None:
    """A checkpoint trained on ≤ 32-frame windows estimates a 100-frame clip in overlapping 32-frame windows."""
    assert model.estimation_window == MAX_WINDOW_FRAMES  # no training record: the generator's window
    monkeypatch.setitem(model.checkpoint.metadata, "train_config", {"estimation_max_frames": 32})
    lengths: list[int] = []
    hook = model.model.estimator.register_forward_hook(lambda _module, args, _out: lengths.append(args[0].shape[1]))
    pixels = np.random.default_rng(1).uniform(100, 900, (100, 18, 2))
    try:
        keypoints = np.concatenate([pixels, np.ones((100, 18, 1))], -1)
        result = model.estimate(keypoints=keypoints, steps=2)
    finally:
        hook.remove()
    assert result.clip.num_frames == 100 and set(lengths) == {32} and len(lengths) == 2 * 4  # starts 0, 24, 48, 68


def test_bad_requests_raise_clear_errors(model: Odoriko, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="text prompt, music"):
        model.generate(shapes=[Shape()])
    with pytest.raises(ValueError, match="shapes"):
        model.generate(text="walk", shapes=[Shape()] * 9)
    with pytest.raises(ValueError, match="num_frames"):
        model.generate(text="walk", num_frames=1)
    with pytest.raises(ValueError, match="noise"):
        model.generate(text="walk", num_frames=10, noise=torch.zeros(1, 11, 136))
    with pytest.raises(ValueError, match="exactly one"):
        model.estimate()
    with pytest.raises(CheckpointError, match="config.json"):
        Odoriko.from_pretrained(tmp_path)


def test_the_shipped_demo_checkpoint_loads() -> None:
    model = Odoriko.from_pretrained()
    assert model.checkpoint.metadata["step"] > 0 and model.body_model_id == model.checkpoint.body_model_id


def test_parts_loaded_on_first_use_are_made_once_when_threads_ask_at_once() -> None:
    """The studio warms the text encoder up on its worker while other threads may already ask for it."""
    import threading

    model = Odoriko.untrained()
    start = threading.Barrier(4)
    found: list[object] = []

    def ask() -> None:
        start.wait()
        found.extend([model.text_encoder, model.body("female")])

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(found) == 8
    assert len({id(part) for part in found[0::2]}) == 1 and len({id(part) for part in found[1::2]}) == 1
