"""Hostile inputs at every boundary, one table per boundary: each case must end in the boundary's own
clear error (naming the problem), never a raw exception from deep inside a library."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from odoriko_core.checkpoint import DEMO_CHECKPOINT, CheckpointError, load_checkpoint


# ------------------------------------------------------------------------------------------ checkpoints
def _config(directory: Path) -> dict:
    return json.loads((directory / "config.json").read_text())


def _write_config(directory: Path, config: object) -> None:
    (directory / "config.json").write_text(json.dumps(config))


def _edit_model(key: str, value: object) -> Callable[[Path], None]:
    def edit(directory: Path) -> None:
        config = _config(directory)
        config["model"]["generator"][key] = value
        _write_config(directory, config)

    return edit


def _nested(directory: Path) -> None:
    (directory / "config.json").write_text("[" * 100_000 + "]" * 100_000)


def _stats(name: str, dim: int) -> Callable[[Path], None]:
    def edit(directory: Path) -> None:
        save_file({"mean": torch.zeros(dim), "std": torch.ones(dim)}, str(directory / name))

    return edit


def _shrunk_weight(directory: Path) -> None:
    from safetensors.torch import load_file

    tensors = load_file(str(directory / "model.safetensors"))
    name = sorted(tensors)[0]
    tensors[name] = tensors[name].flatten()[:3].clone()
    save_file(tensors, str(directory / "model.safetensors"))


CHECKPOINT_CASES: list[tuple[str, Callable[[Path], None], str]] = [
    ("a JSON list", lambda d: _write_config(d, [1, 2]), "not an odoriko-checkpoint"),
    ("no model", lambda d: _write_config(d, {k: v for k, v in _config(d).items() if k != "model"}), "model config"),
    ("model is a list", lambda d: _write_config(d, {**_config(d), "model": []}), "model config"),
    ("not UTF-8", lambda d: (d / "config.json").write_bytes(b'{"format": "\xff\xfe"}'), "not UTF-8"),
    ("nested 100,000 deep", _nested, "nested too deeply"),
    ("metadata a list", lambda d: _write_config(d, {**_config(d), "metadata": [1]}), "'metadata' must be"),
    ("latent 32768", _edit_model("latent_dim", 32768), r"latent_dim must be in \[1, 8192\]"),
    ("latent as a string", _edit_model("latent_dim", "256"), "must be an integer"),
    ("patch size 0", _edit_model("frames_per_token", 0), "frames_per_token must be a positive integer"),
    ("dropout 2", _edit_model("dropout", 2.0), r"dropout must be in \[0, 1\)"),
    ("weights for another width", _edit_model("latent_dim", 96), "does not fit its config.json"),
    ("a cut weight", _shrunk_weight, "does not fit its config.json"),
    ("garbage weights", lambda d: (d / "model.safetensors").write_bytes(b"\x00" * 64), "model.safetensors"),
    ("10-d music statistics", _stats("stats_music.safetensors", 10), "10-d statistics"),
    ("no statistics", lambda d: (d / "stats_generation.safetensors").unlink(), "stats_generation"),
]


@pytest.mark.parametrize(("case", "spoil", "message"), CHECKPOINT_CASES, ids=[c[0] for c in CHECKPOINT_CASES])
def test_a_spoiled_checkpoint_is_a_checkpoint_error(
    tmp_path: Path, case: str, spoil: Callable[[Path], None], message: str
) -> None:
    directory = tmp_path / "checkpoint"
    shutil.copytree(DEMO_CHECKPOINT, directory)
    spoil(directory)
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(directory)


# ----------------------------------------------------------------------------------------------- API
@pytest.fixture(scope="module")
def model():  # noqa: ANN201
    from odoriko_core.pipeline import Odoriko

    return Odoriko.untrained()


TRACK = Path(__file__).resolve().parents[1] / "assets" / "audio" / "calm_acoustic_1.ogg"
GENERATE_CASES: list[tuple[str, dict, str]] = [
    ("guidance 1e9", {"guidance": 1e9}, r"guidance must be a number in \[0, 20\]"),
    ("guidance NaN", {"guidance": float("nan")}, "guidance must be"),
    ("guidance from t 51", {"guidance_min_timestep": 51}, r"guidance_min_timestep must be an integer in \[0, 50\]"),
    ("guidance from t 2.5", {"guidance_min_timestep": 2.5}, "guidance_min_timestep must be an integer"),
    ("shape guidance 'yes'", {"shape_guidance": "yes"}, "shape_guidance must be True or False"),
    ("smoothing 1e6", {"smoothing": 1e6}, r"smoothing must be a number in \[0, 10\]"),
    ("seed -1", {"seed": -1}, "seed must be an integer"),
    ("seed 2**64", {"seed": 2**64}, "seed must be an integer"),
    ("seed 1.5", {"seed": 1.5}, "seed must be an integer"),
    ("frames 10.5", {"num_frames": 10.5}, "num_frames must be an integer"),
    ("frames 10**9", {"num_frames": 10**9}, "num_frames must be an integer"),
    ("steps 2.5", {"steps": 2.5}, "steps must be an integer"),
    ("steps 0", {"steps": 0}, "steps must be an integer"),
    ("NUL prompt", {"text": "\x00\x00"}, "prompt is empty"),
    ("zero-width prompt", {"text": "\u200b\u200c\u2060"}, "prompt is empty"),
    ("punctuation prompt", {"text": "?!…"}, "prompt is empty"),
    ("music offset NaN", {"text": None, "music": str(TRACK), "music_offset_s": float("nan")}, "non-negative number"),
    ("no shapes", {"shapes": []}, "shapes must be 1 to"),
    ("lock noise 1", {"lock_noise": 1}, "lock_noise must be True or False"),
]


@pytest.mark.parametrize(("case", "arguments", "message"), GENERATE_CASES, ids=[c[0] for c in GENERATE_CASES])
def test_generate_refuses_out_of_range_arguments(model, case: str, arguments: dict, message: str) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match=message):
        model.generate(**{"text": "a person walks", "num_frames": 20, "steps": 2, **arguments})


NUMPY_GENERATE_CASES: list[tuple[str, dict]] = [
    ("seed int64", {"seed": np.int64(3)}),
    ("guidance float32", {"guidance": np.float32(2.5)}),
    ("smoothing float32", {"smoothing": np.float32(0.75)}),
    ("flags numpy bools", {"shape_guidance": np.True_, "raw": np.False_, "lock_noise": np.True_}),
]


@pytest.mark.parametrize(("case", "arguments"), NUMPY_GENERATE_CASES, ids=[c[0] for c in NUMPY_GENERATE_CASES])
def test_generate_takes_numpy_scalars_as_python_numbers(model, case: str, arguments: dict) -> None:  # noqa: ANN001
    common = {"text": "a person walks", "num_frames": 20, "steps": 2}
    expected = model.generate(**{**common, **{k: v.item() for k, v in arguments.items()}})[0]
    clip = model.generate(**{**common, **arguments})[0]
    np.testing.assert_array_equal(clip.body_pose, expected.body_pose)
    assert all("np." not in value for value in clip.metadata.values()), clip.metadata


def _keypoints() -> np.ndarray:
    return np.random.default_rng(0).uniform(0, 500, (30, 18, 3))


ESTIMATE_CASES: list[tuple[str, dict, str]] = [
    ("steps True", {"steps": True}, "steps must be an integer"),
    ("steps 0", {"steps": 0}, "steps must be an integer"),
    ("steps 2.5", {"steps": 2.5}, "steps must be an integer"),
    ("seed -1", {"seed": -1}, "seed must be an integer"),
    ("seed 1e30", {"seed": 10**30}, "seed must be an integer"),
    ("seed numpy True", {"seed": np.True_}, "seed must be an integer"),
    ("fps inf", {"source_fps": float("inf")}, r"source_fps must be a number in \[1, 1000\]"),
    ("fps NaN", {"source_fps": float("nan")}, "source_fps must be a number"),
    ("fps 1e-300", {"source_fps": 1e-300}, "source_fps must be a number"),
    ("fps 1e300", {"source_fps": 1e300}, "source_fps must be a number"),
    ("fps True", {"source_fps": True}, "source_fps must be a number"),
    ("fps '30'", {"source_fps": "30"}, "source_fps must be a number"),
    ("complex keypoints", {"keypoints": _keypoints().astype(complex)}, "real-valued"),
    ("string keypoints", {"keypoints": _keypoints().astype(str)}, "real-valued"),
    ("raw 1", {"raw": 1}, "raw must be True or False"),
]


@pytest.mark.parametrize(("case", "arguments", "message"), ESTIMATE_CASES, ids=[c[0] for c in ESTIMATE_CASES])
def test_estimate_refuses_out_of_range_arguments(model, case: str, arguments: dict, message: str) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match=message):
        model.estimate(**{"keypoints": _keypoints(), "steps": 2, **arguments})


def test_estimate_takes_numpy_scalars_as_python_numbers(model) -> None:  # noqa: ANN001
    numpy = model.estimate(keypoints=_keypoints(), steps=np.int64(2), seed=np.int32(4), source_fps=np.float32(30))
    python = model.estimate(keypoints=_keypoints(), steps=2, seed=4, source_fps=30.0)
    np.testing.assert_array_equal(numpy.clip.body_pose, python.clip.body_pose)
    assert numpy.clip.metadata["seed"] == "4"


def _clip_arguments(**changes: object) -> dict:
    return {
        "global_orient": np.zeros((5, 3)),
        "body_pose": np.zeros((5, 21, 3)),
        "transl": np.zeros((5, 3)),
        **changes,
    }


CLIP_CASES: list[tuple[str, dict, str]] = [
    ("complex poses", {"body_pose": np.zeros((5, 21, 3), dtype=complex) + 1j}, "body_pose must be real numbers"),
    ("complex root", {"global_orient": np.zeros((5, 3), dtype=np.complex64)}, "global_orient must be real"),
    ("complex translation", {"transl": np.zeros((5, 3)) + 0j}, "transl must be real numbers"),
    ("fps 1e-300", {"fps": 1e-300}, r"fps must be a number in \[1, 1000\]"),
    ("fps 1e300", {"fps": 1e300}, "fps must be a number"),
    ("fps inf", {"fps": float("inf")}, "fps must be a number"),
    ("fps True", {"fps": True}, "fps must be a number"),
]


@pytest.mark.parametrize(("case", "changes", "message"), CLIP_CASES, ids=[c[0] for c in CLIP_CASES])
def test_a_clip_of_complex_poses_or_absurd_fps_is_refused(case: str, changes: dict, message: str) -> None:
    import warnings

    from odoriko_core.motion import MotionClip

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a cast "with a warning" is not a refusal
        with pytest.raises(ValueError, match=message):
            MotionClip(**_clip_arguments(**changes))


@pytest.mark.parametrize("betas", [[1e9] + [0] * 9, [float("inf")] + [0] * 9, [0] * 9, ["tall"] * 10])
def test_a_shape_out_of_the_body_space_is_refused(betas: list) -> None:
    from odoriko_core.body import Shape

    with pytest.raises(ValueError, match="betas must"):
        Shape("female", betas)


def test_a_lone_surrogate_is_dropped_not_a_crash() -> None:
    from odoriko_core.conditions.text import clean_prompt

    assert clean_prompt("a person\ud800 walks\u200b\x00 away") == "a person walks away"


def test_keypoints_far_outside_any_image_are_refused() -> None:
    import numpy as np

    from odoriko_core.conditions import ConditionInputError
    from odoriko_core.conditions.keypoints import KeypointEncoder

    keypoints = np.random.default_rng(0).uniform(0, 500, (30, 18, 3))
    keypoints[3, 4, 0] = 1e308
    with pytest.raises(ConditionInputError, match="pixels from the origin"):
        KeypointEncoder().encode(keypoints)


# ------------------------------------------------------------------------------------------ CLI, files
def _one_clip(tmp_path: Path) -> Path:
    import numpy as np

    from odoriko_core.body import Shape
    from odoriko_core.export.npz import npz_bytes
    from odoriko_core.motion import MotionClip

    clip = MotionClip(
        global_orient=np.zeros((5, 3)), body_pose=np.zeros((5, 21, 3)), transl=np.zeros((5, 3)), shape=Shape("female")
    )
    path = tmp_path / "clip.npz"
    path.write_bytes(npz_bytes(clip, body_model_id="test"))
    return path


def _bvh_export(tmp_path: Path, out: Path, *flags: str) -> list[str]:
    return ["export", str(_one_clip(tmp_path)), "--format", "bvh", "--out", str(out), *flags]


def _cli_case(tmp_path: Path, case: str) -> list[str]:
    import numpy as np

    if case == "a .npy array":
        np.save(tmp_path / "arr.npy", np.zeros(3))
        return ["export", str(tmp_path / "arr.npy"), "--out", str(tmp_path / "out")]
    if case == "a folder":
        (tmp_path / "folder.npz").mkdir()
        return ["export", str(tmp_path / "folder.npz"), "--out", str(tmp_path / "out")]
    if case == "a text file":
        (tmp_path / "notes.npz").write_text("hello")
        return ["export", str(tmp_path / "notes.npz"), "--out", str(tmp_path / "out")]
    if case == "an output name too long":
        return _bvh_export(tmp_path, tmp_path / ("x" * 300))
    if case == "a device as the output":
        return ["export", str(_one_clip(tmp_path)), "--out", os.devnull, "--overwrite"]
    if case == "a device's name without the extension":  # would write /dev/null.npz beside it
        return ["export", str(_one_clip(tmp_path)), "--format", "npz", "--out", os.devnull]
    if case == "a pipe as the output":
        os.mkfifo(tmp_path / "pipe.bvh")
        return _bvh_export(tmp_path, tmp_path / "pipe.bvh", "--overwrite")
    if case == "a folder where the file would go":
        (tmp_path / "clip_out.bvh").mkdir()
        return _bvh_export(tmp_path, tmp_path / "clip_out", "--overwrite")
    raise AssertionError(case)


CLI_CASES = [
    ("a .npy array", "a single .npy array"),
    ("a folder", "cannot be read"),
    ("a text file", "not an .npz archive"),
    ("an output name too long", "File name too long"),
    ("a device as the output", "is neither a folder nor a regular file"),
    ("a device's name without the extension", "is neither a folder nor a regular file"),
    ("a pipe as the output", "is neither a folder nor a regular file"),
    ("a folder where the file would go", "is not a regular file; only a regular file is ever replaced"),
]


@pytest.mark.parametrize(("case", "message"), CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_the_cli_answers_bad_files_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, message: str
) -> None:
    from odoriko_core.cli import main

    assert main(_cli_case(tmp_path, case)) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert "unsafe" not in lines[0] and "pickle" not in lines[0]
    assert Path(os.devnull).is_char_device() and not Path(f"{os.devnull}.npz").exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_the_cli_refuses_non_finite_numbers(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    from odoriko_core.cli import main

    with pytest.raises(SystemExit) as exited:
        main(["generate", "--text", "a person walks", f"--seconds={value}"])
    assert exited.value.code == 2 and "finite" in capsys.readouterr().err


CLI_FLAG_CASES: list[tuple[str, list[str], str]] = [
    ("generate seed -1", ["generate", "--text", "a walk", "--seed", "-1"], r"seed must be an integer in \[0, "),
    ("estimate seed 10**30", ["estimate", "--keypoints", "k.npy", "--seed", str(10**30)], "seed must be an integer"),
    ("estimate fps 1e-300", ["estimate", "--keypoints", "k.npy", "--fps", "1e-300"], r"fps must be a number in \[1, "),
    ("estimate fps 1e300", ["estimate", "--keypoints", "k.npy", "--fps", "1e300"], "fps must be a number"),
    ("estimate steps 0", ["estimate", "--keypoints", "k.npy", "--steps", "0"], "must be an integer in"),
    ("generate smoothing inf", ["generate", "--text", "a walk", "--smoothing", "inf"], "finite"),
    (
        "blend weight nan",
        ["assemble-checkpoint", "--generator", "a", "--estimator", "b", "--out", "c", "--blend-weight", "nan"],
        "finite",
    ),
    ("train seed -1", ["train", "--out", "run", "--seed", "-1"], "seed must be an integer"),
    ("train batch -1", ["train", "--out", "run", "--batch-size", "-1"], r"batch size must be an integer in \[0, "),
    ("train lr nan", ["train", "--out", "run", "--lr", "nan"], "finite"),
    ("train threads -4", ["train", "--out", "run", "--threads", "-4"], r"threads must be an integer in \[0, "),
    ("corpus workers 0", ["build-corpus", "--out", "corpus", "--workers", "0"], "must be an integer in"),
    ("evaluators seed -5", ["train-evaluators", "--corpus", "c", "--seed", "-5"], "seed must be an integer"),
]


@pytest.mark.parametrize(("case", "argv", "message"), CLI_FLAG_CASES, ids=[c[0] for c in CLI_FLAG_CASES])
def test_the_cli_refuses_a_flag_the_api_would_refuse_before_any_work(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    case: str,
    argv: list[str],
    message: str,
) -> None:
    import re

    from odoriko_core.cli import main

    monkeypatch.chdir(tmp_path)  # nothing of a half-started run may land in the repository
    with pytest.raises(SystemExit) as exited:
        main(argv)
    errors = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert exited.value.code == 2 and len(errors) == 1 and re.search(message, errors[0]), errors
    assert list(tmp_path.iterdir()) == []


def test_train_takes_one_empty_batch_and_refuses_two_before_reading_data(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--estimation-batch-size 0` is the recipe's generator-only run; with both batches empty there is
    nothing to train, said before the corpus (here a folder that does not exist) is read."""
    from odoriko_core.cli import build_parser, main

    monkeypatch.chdir(tmp_path)
    generator_only = build_parser().parse_args(["train", "--out", "run", "--estimation-batch-size", "0"])
    assert generator_only.estimation_batch_size == 0
    argv = ["train", "--corpus", "absent", "--out", "run", "--batch-size", "0", "--estimation-batch-size", "0"]
    assert main(argv) == 2
    assert "one of them >= 1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_crafted_sparse_regressor_is_refused_before_it_is_made_dense(tmp_path: Path) -> None:
    import pickle

    import scipy.sparse
    from conftest import toy_body_arrays

    from odoriko_core.body.files import BodyModelFileError, read_body_model_file

    arrays = toy_body_arrays()
    sparse = scipy.sparse.csc_matrix(arrays["J_regressor"])
    sparse._shape = (24, 10**9)  # 128 GiB once dense
    arrays["J_regressor"] = sparse
    path = tmp_path / "SMPL_NEUTRAL.pkl"
    path.write_bytes(pickle.dumps(arrays, protocol=2))
    with pytest.raises(BodyModelFileError, match="not a body's"):
        read_body_model_file(path, gender="neutral")


# ---------------------------------------------------------------------------------------------- uploads
def _zip(path: Path, members: dict[str, bytes]) -> Path:
    import zipfile

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as bundle:
        for name, data in members.items():
            bundle.writestr(name, data)
    return path


def test_an_upload_over_the_limit_is_not_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from odoriko_core.conditions import ConditionInputError
    from studio.server import uploads

    monkeypatch.setattr(uploads, "MAX_UPLOAD_BYTES", 1000)
    with pytest.raises(ConditionInputError, match="at most"):
        uploads.save_upload(tmp_path, "song.ogg", b"x" * 1001)
    assert list(tmp_path.iterdir()) == []
    saved = uploads.save_upload(tmp_path, "../../etc/<b>.ogg", b"x" * 10)
    assert saved.parent == tmp_path and saved.suffix == ".ogg"


def test_a_zip_bomb_stops_at_the_unpacked_limit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from odoriko_core.conditions import ConditionInputError
    from studio.server import uploads

    monkeypatch.setattr(uploads, "MAX_UNPACKED_BYTES", 1 << 20)
    archive = _zip(tmp_path / "bomb.zip", {f"f{i}_keypoints.json": b"0" * (1 << 19) for i in range(5)})
    assert archive.stat().st_size < 20_000  # 2.5 MiB of zeros deflate to a few KiB
    with pytest.raises(ConditionInputError, match="unpacks to more than 1 MiB"):
        uploads.unpack_openpose(archive)
    assert list(tmp_path.iterdir()) == []  # neither the archive nor a half-unpacked folder is left


def test_too_many_members_and_a_closed_tab_stop_the_unpacking(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from odoriko_core.conditions import ConditionInputError
    from studio.server import uploads

    monkeypatch.setattr(uploads, "MAX_ARCHIVE_MEMBERS", 3)
    members = {f"../../x/{i:03d}_keypoints.json": b"{}" for i in range(4)}
    with pytest.raises(ConditionInputError, match="at most 3"):
        uploads.unpack_openpose(_zip(tmp_path / "many.zip", members))
    with pytest.raises(ConditionInputError, match="cancelled"):
        uploads.unpack_openpose(_zip(tmp_path / "few.zip", dict(list(members.items())[:2])), cancelled=lambda: True)
    folder = uploads.unpack_openpose(_zip(tmp_path / "ok.zip", dict(list(members.items())[:2])))
    assert sorted(p.name for p in folder.iterdir()) == ["000_keypoints.json", "001_keypoints.json"]
    assert folder.parent == tmp_path and not (tmp_path / "ok.zip").exists()


def test_audio_with_more_channels_than_music_is_refused_before_decoding(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import numpy as np
    import soundfile

    from odoriko_core.conditions import ConditionInputError
    from odoriko_core.conditions.music import load_audio

    path = tmp_path / "wide.wav"
    soundfile.write(path, np.zeros((100, 40), dtype=np.float32), 8000)
    with pytest.raises(ConditionInputError, match="40 channels"):
        load_audio(path)
    six = tmp_path / "six.wav"
    rng = np.random.default_rng(0)
    samples = rng.uniform(-0.5, 0.5, (4000, 6)).astype(np.float32)
    soundfile.write(six, samples, 8000)
    from odoriko_core.conditions import music

    for whole_read in (10**9, 0):  # one read, then block by block
        monkeypatch.setattr(music, "_WHOLE_READ_SAMPLES", whole_read)
        mono, rate = load_audio(six)
        assert rate == 8000 and mono.shape == (4000,)
        np.testing.assert_allclose(mono, samples.mean(axis=1), atol=1e-4)


def test_an_out_folder_that_does_not_exist_yet_is_a_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from odoriko_core.cli import main

    monkeypatch.chdir(tmp_path)
    clip = _one_clip(tmp_path)
    assert main(["export", str(clip), "--format", "bvh", "--out", "fresh/"]) == 0
    assert [p.parent.name for p in tmp_path.rglob("*.bvh")] == ["fresh"]


def test_assemble_takes_each_half_from_its_checkpoint(tmp_path: Path) -> None:
    from odoriko_core.checkpoint import assemble
    from odoriko_core.cli import main
    from odoriko_core.pipeline import Odoriko

    Odoriko.untrained(seed=1).save_pretrained(tmp_path / "a")
    Odoriko.untrained(seed=2).save_pretrained(tmp_path / "b")
    halves = ["--generator", str(tmp_path / "a"), "--estimator", str(tmp_path / "b"), "--out", str(tmp_path / "c")]
    assert main(["assemble-checkpoint", *halves]) == 0
    a, b, c = (load_checkpoint(tmp_path / name) for name in "abc")
    for name, tensor in c.state_dict.items():
        source = a if name.startswith("generator.") else b
        assert torch.equal(tensor, source.state_dict[name]), name
    assert set(c.state_dict) == set(a.state_dict)
    other = a.__class__(**{**a.__dict__, "body_model_id": "another body"})
    with pytest.raises(CheckpointError, match="different bodies"):
        assemble(generator=other, estimator=b)


def test_a_blend_interpolates_the_generator_and_refuses_what_does_not_match(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from odoriko_core.checkpoint import blend_generators
    from odoriko_core.cli import main
    from odoriko_core.motion.normalization import MotionStats
    from odoriko_core.pipeline import Odoriko

    for seed, name in ((1, "a"), (2, "b"), (3, "e")):
        Odoriko.untrained(seed=seed).save_pretrained(tmp_path / name)
    common = ["assemble-checkpoint", "--generator", str(tmp_path / "a"), "--estimator", str(tmp_path / "e")]
    assert main([*common, "--blend", str(tmp_path / "b"), "--blend-weight", "0.25", "--out", str(tmp_path / "c")]) == 0
    a, b, e, c = (load_checkpoint(tmp_path / name) for name in "abec")
    for name, tensor in c.state_dict.items():
        expected = 0.75 * a.state_dict[name] + 0.25 * b.state_dict[name] if name.startswith("generator.") else None
        if expected is None:
            assert torch.equal(tensor, e.state_dict[name]), name
        elif tensor.is_floating_point():
            torch.testing.assert_close(tensor, expected, rtol=0, atol=1e-6)
    assert main([*common, "--blend", str(tmp_path / "b"), "--blend-weight", "1.5", "--out", str(tmp_path / "d")]) == 2
    assert "[0, 1]" in capsys.readouterr().err and not (tmp_path / "d").exists()
    stats = a.generation_stats
    restated = b.__class__(**{**b.__dict__, "generation_stats": MotionStats(stats.mean + 1.0, stats.std)})
    with pytest.raises(CheckpointError, match="different generation stats"):
        blend_generators(a, restated, weight=0.5)


def test_an_export_stopped_by_sigterm_leaves_no_temporary_file(tmp_path: Path) -> None:
    """SIGTERM (a service manager, a CI timeout) unwinds the CLI as Ctrl-C does: the MP4 being written is
    removed with its hidden temporary name, and the output never appears."""
    import signal
    import subprocess
    import sys
    import time

    import numpy as np

    from odoriko_core.body import Shape
    from odoriko_core.export.npz import npz_bytes
    from odoriko_core.motion import MotionClip

    frames = 2000  # minutes of rendering here: the signal always arrives mid-write
    clip = MotionClip(
        global_orient=np.zeros((frames, 3)),
        body_pose=np.zeros((frames, 21, 3)),
        transl=np.zeros((frames, 3)),
        shape=Shape("female"),
    )
    (tmp_path / "long.npz").write_bytes(npz_bytes(clip, body_model_id="test"))
    out = tmp_path / "out"
    out.mkdir()
    command = [sys.executable, "-m", "odoriko_core.cli", "export", str(tmp_path / "long.npz"), "--format", "mp4"]
    process = subprocess.Popen([*command, "--out", str(out / "long.mp4")], stderr=subprocess.PIPE, text=True)
    try:
        # Frames going into the temporary file: past the rasteriser's first compile (numba, tens of seconds
        # on a fresh clone, where a signal waits for the compile to return).
        deadline = time.monotonic() + 600

        def writing() -> bool:
            try:
                return any(p.name.startswith(".long.mp4.") and p.stat().st_size > 0 for p in out.iterdir())
            except FileNotFoundError:  # listed, then gone
                return False

        while not writing() and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert writing(), "no frame reached the temporary file"
        process.send_signal(signal.SIGTERM)
        _, errors = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 130 and "interrupted" in errors, errors
    assert list(out.iterdir()) == []
