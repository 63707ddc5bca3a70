"""Real-dataset loaders on small fixture files written in each dataset's own layout."""

from __future__ import annotations

import csv
import io
import logging
import os
import pickle
import struct
from pathlib import Path

import numpy as np
import pytest
import soundfile
import torch

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.aistpp import AistPP
from odoriko_core.data.amass import AmassHumanML3D, mirror_clip
from odoriko_core.data.datasets import LOADERS, iter_samples, load_dataset, open_dataset, open_datasets
from odoriko_core.data.emdb import EMDB
from odoriko_core.data.finedance import FineDance
from odoriko_core.data.pw3d import ThreeDPW
from odoriko_core.data.resample import Y_UP_TO_Z_UP, TimeGrid
from odoriko_core.data.safe_pickle import RestrictedUnpickler, load_pickle
from odoriko_core.data.sample import DatasetSample
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.rotations import axis_angle_to_matrix, axis_angle_to_rot6d, matrix_to_axis_angle
from odoriko_core.skeleton import LEFT_RIGHT_PAIRS, OPENPOSE18_NAMES


def smooth_rotations(frames: int, fps: float, joints: int, seed: int) -> np.ndarray:
    """(T, J, 3) axis-angle made of slow sinusoids, below a radian."""
    rng = np.random.default_rng(seed)
    time = np.arange(frames)[:, None, None] / fps
    return 0.6 * np.sin(2 * np.pi * rng.uniform(0.2, 1.0, (joints, 3)) * time + rng.uniform(0, 6, (joints, 3)))


def smooth_path(frames: int, fps: float) -> np.ndarray:
    time = np.arange(frames)[:, None] / fps
    return np.concatenate((0.5 * time, np.sin(time), 0.9 + 0.05 * np.cos(3 * time)), axis=1)


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest angle between corresponding axis-angle rotations."""
    relative = axis_angle_to_matrix(torch.as_tensor(a)).transpose(-1, -2) @ axis_angle_to_matrix(torch.as_tensor(b))
    return float(matrix_to_axis_angle(relative).norm(dim=-1).max())


def write_wav(path: Path, seconds: float, *, bpm: float | None = None) -> None:
    """Silence at 8 kHz (the loaders read only its length), or with `bpm` a 30 ms 440 Hz click on every
    beat from 0.25 s on (music the music encoder accepts: it refuses silence)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    samples = np.zeros(int(8000 * seconds))
    if bpm is not None:
        click = 0.8 * np.sin(2 * np.pi * 440 * np.arange(240) / 8000)
        for start in (8000 * np.arange(0.25, seconds - 0.03, 60.0 / bpm)).astype(int):
            samples[start : start + click.size] = click
    soundfile.write(path, samples, 8000)


def truncated_copy(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(source.read_bytes()[: source.stat().st_size // 2])


class _System:
    """Unpickles to os.system(command): a file that runs code when loaded with plain pickle."""

    def __init__(self, command: str) -> None:
        self.command = command

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.system, (self.command,)


class _Python2Pickler(pickle._Pickler):
    """Writes every str and bytes as a Python 2 byte string (BINSTRING), as 3DPW's Python 2 pickles hold them."""

    dispatch = pickle._Pickler.dispatch.copy()

    def _save_python2_string(self, obj: str | bytes) -> None:
        data = obj.encode("latin1") if isinstance(obj, str) else obj
        if len(data) < 256:
            self.write(pickle.SHORT_BINSTRING + bytes([len(data)]) + data)
        else:
            self.write(pickle.BINSTRING + struct.pack("<i", len(data)) + data)
        self.memoize(obj)

    dispatch[str] = _save_python2_string
    dispatch[bytes] = _save_python2_string


def python2_pickle(obj: object) -> bytes:
    buffer = io.BytesIO()
    _Python2Pickler(buffer, protocol=2).dump(obj)
    return buffer.getvalue().replace(b"cnumpy._core.multiarray\n", b"cnumpy.core.multiarray\n")


# ---------------------------------------------------------------------------------------------- resampling


def test_resampling_60_to_20_keeps_every_third_source_frame_exactly() -> None:
    rotations, path = smooth_rotations(61, 60.0, 22, seed=0), smooth_path(61, 60.0)
    grid = TimeGrid.between(num_frames=61, source_fps=60.0)
    assert len(grid) == 21 and grid.source_range() == (0, 61)
    np.testing.assert_array_equal(grid.axis_angle(rotations), rotations[::3])
    np.testing.assert_array_equal(grid.linear(path), path[::3])


def test_resampling_between_frames_is_slerp_and_linear() -> None:
    # A constant angular velocity about a fixed axis and a linear path: slerp and lerp are exact on them.
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    source_fps, frames = 50.0, 101
    time = np.arange(frames) / source_fps
    rotations = (0.2 + 1.1 * time)[:, None, None] * axis
    path = np.stack((time, -2 * time, 0 * time + 1), axis=1)
    grid = TimeGrid.between(num_frames=frames, source_fps=source_fps)
    target_time = np.arange(len(grid)) / 20.0
    assert len(grid) == 41
    expected = (0.2 + 1.1 * target_time)[:, None, None] * axis
    assert rotation_error(grid.axis_angle(rotations), expected) < 1e-9
    np.testing.assert_allclose(grid.linear(path), np.stack((target_time, -2 * target_time, 0 * target_time + 1), 1))

    keypoints = np.zeros((3, 1, 3))
    keypoints[:, 0] = [[0, 0, 1.0], [2, 4, 0.0], [4, 8, 1.0]]
    half = TimeGrid.between(num_frames=3, source_fps=30.0)  # output times fall on 0, 1.5, (3 is past the end)
    np.testing.assert_allclose(half.keypoints(keypoints)[:, 0], [[0, 0, 1.0], [3, 6, 0.0]])


def test_resampling_respects_a_slice_like_stop() -> None:
    grid = TimeGrid.between(num_frames=600, source_fps=120.0, start_s=63 * 6 / 120, stop_s=70 * 6 / 120)
    np.testing.assert_array_equal(grid.lower, np.arange(63, 70) * 6)
    assert np.all(grid.weight == 0)


# ---------------------------------------------------------------------------------------------- safe pickles


def test_restricted_unpickler_refuses_code_and_reads_numpy(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"smpl_poses": _System(f"touch {marker}")}, protocol=2))
    with pytest.raises(pickle.UnpicklingError, match=r"evil\.pkl.*refusing to load posix\.system"):
        load_pickle(evil)
    assert not marker.exists()
    for refused in ({1, 2}, __import__("collections").OrderedDict(a=1)):
        with pytest.raises(pickle.UnpicklingError, match="refusing"):
            RestrictedUnpickler(io.BytesIO(pickle.dumps(refused))).load()

    value = {"a": np.arange(6.0).reshape(2, 3), "b": [np.float32(1.5), np.bool_(True)], "c": ("x", 1, None)}
    for protocol in (2, 4, 5):
        path = tmp_path / f"ok{protocol}.pkl"
        path.write_bytes(pickle.dumps(value, protocol=protocol))
        loaded = load_pickle(path)
        np.testing.assert_array_equal(loaded["a"], value["a"])
        assert loaded["b"] == value["b"] and loaded["c"] == value["c"]
    truncated = tmp_path / "truncated.pkl"
    truncated_copy(tmp_path / "ok4.pkl", truncated)
    with pytest.raises(pickle.UnpicklingError, match="truncated.pkl"):
        load_pickle(truncated)


# ---------------------------------------------------------------------------------------------- AMASS + HumanML3D


def write_amass(path: Path, *, frames: int, fps: float, gender: object, seed: int, columns: int = 156) -> dict:
    path.parent.mkdir(parents=True, exist_ok=True)
    poses = np.zeros((frames, columns))
    poses[:, :66] = smooth_rotations(frames, fps, 22, seed).reshape(frames, 66)
    arrays = {
        "poses": poses,
        "trans": smooth_path(frames, fps),
        "betas": np.linspace(-1, 1, 16),
        "gender": gender,
        "mocap_framerate": np.array(fps),
        "dmpls": np.zeros((frames, 8)),
    }
    np.savez(path, **arrays)
    return arrays


@pytest.fixture()
def humanml3d(tmp_path: Path) -> tuple[Path, Path, dict[str, dict]]:
    amass, hml = tmp_path / "amass", tmp_path / "HumanML3D"
    files = {
        "kit": write_amass(
            amass / "KIT/3/kick_high_left02_poses.npz", frames=300, fps=60.0, gender=np.array("male"), seed=1
        ),
        "eyes": write_amass(
            amass / "Eyes_Japan_Dataset/aita/turn-03-look at-aita_poses.npz",
            frames=1200,
            fps=120.0,
            gender=np.array(b"female"),
            seed=2,
        ),
    }
    write_amass(amass / "CMU/01/01_01_poses.npz", frames=200, fps=120.0, gender=np.array("male"), seed=3)
    truncated_copy(amass / "CMU/01/01_01_poses.npz", amass / "CMU/01/01_02_poses.npz")
    write_amass(amass / "CMU/02/02_01_poses.npz", frames=200, fps=120.0, gender=np.array("male"), seed=4, columns=150)
    rows = [
        ("./pose_data/KIT/3/kick_high_left02_poses.npy", 0, 80, "000000.npy"),
        ("./pose_data/humanact12/humanact12/P11G01R02F1812T1847A0402.npy", 0, -1, "000001.npy"),
        ("./pose_data/Eyes_Japan_Dataset/aita/turn-03-look at-aita_poses.npy", 10, 110, "000002.npy"),
        ("./pose_data/CMU/01/01_02_poses.npy", 0, 30, "000003.npy"),
        ("./pose_data/CMU/02/02_01_poses.npy", 0, 30, "000004.npy"),
        ("./pose_data/CMU/99/99_01_poses.npy", 0, 30, "000005.npy"),
    ]
    tokens = "a/DET man/NOUN kick/VERB"
    texts = {
        "000000": f"a man kicks with his left leg.#{tokens}#0.0#0.0\n"
        f"someone kicks high.#{tokens}#0.0#0.0\n"
        f"the man lowers his leg.#{tokens}#1.0#3.5\n",
        "M000000": f"a man kicks with his right leg.#{tokens}#0.0#0.0\n",
        "000002": f"a person walks forward.#{tokens}#nan#nan\n",
        "M000002": "no fields here\n",
    }
    write_humanml3d(hml, rows, texts)
    return amass, hml, files


def write_humanml3d(
    folder: Path,
    rows: list[tuple[str, int, int, str]],
    texts: dict[str, str],
    *,
    splits: dict[str, list[str]] | None = None,
) -> None:
    """HumanML3D's files: index.csv (source_path, start_frame, end_frame, new_name) a level above `folder`,
    as the HumanML3D repository keeps it; texts/<name>.txt; and <split>.txt listing names."""
    (folder / "texts").mkdir(parents=True)
    with (folder.parent / "index.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["source_path", "start_frame", "end_frame", "new_name"])
        writer.writerows(rows)
    for name, lines in texts.items():
        (folder / "texts" / f"{name}.txt").write_text(lines)
    for split, names in (splits or {}).items():
        (folder / f"{split}.txt").write_text("".join(f"{name}\n" for name in names))


def test_amass_humanml3d_frames_trims_captions_and_skips(humanml3d: tuple[Path, Path, dict]) -> None:
    amass, hml, files = humanml3d
    loader = AmassHumanML3D(amass, humanml3d=hml, min_frames=10)
    samples = {sample.clip.metadata["name"] + str(sample.clip.num_frames): sample for sample in loader}
    assert sorted(samples) == ["00000050", "00000080", "000002100", "M00000080"]

    kit = samples["00000080"]  # 60 fps: HumanML3D frame k is source frame 3k
    assert kit.task == "t2m" and kit.captions == ["a man kicks with his left leg.", "someone kicks high."]
    source = files["kit"]
    np.testing.assert_array_equal(kit.clip.global_orient, source["poses"][0:240:3, :3])
    np.testing.assert_array_equal(kit.clip.body_pose, source["poses"][0:240:3, 3:66].reshape(-1, 21, 3))
    np.testing.assert_array_equal(kit.clip.transl, source["trans"][0:240:3])
    assert kit.clip.shape == Shape("male", np.linspace(-1, 1, 16)[:10]) and kit.shape_known
    assert kit.source.endswith("kick_high_left02_poses.npz[0:238]")

    sub = samples["00000050"]  # "#1.0#3.5": frames int(20):int(70) of the clip
    assert sub.captions == ["the man lowers his leg."]
    np.testing.assert_array_equal(sub.clip.body_pose, kit.clip.body_pose[20:70])

    eyes = samples["000002100"]  # 120 fps, stride 6, and HumanML3D's 3 s trim for Eyes_Japan_Dataset
    first = (60 + 10) * 6
    np.testing.assert_array_equal(eyes.clip.global_orient, files["eyes"]["poses"][first : first + 600 : 6, :3])
    assert eyes.clip.shape.gender == "female" and eyes.captions == ["a person walks forward."]

    assert samples["M00000080"].captions == ["a man kicks with his right leg."]
    assert [item.path.name for item in loader.excluded] == ["P11G01R02F1812T1847A0402.npy"]
    skipped = {item.path.name: item.reason for item in loader.skipped}
    assert set(skipped) == {"01_02_poses.npz", "02_01_poses.npz", "99_01_poses.npz", "M000002.txt"}
    assert "not a readable .npz" in skipped["01_02_poses.npz"]
    assert "(T, 156)" in skipped["02_01_poses.npz"] and "not found" in skipped["99_01_poses.npz"]


def test_amass_split_and_length_bounds(humanml3d: tuple[Path, Path, dict]) -> None:
    amass, hml, _ = humanml3d
    (hml / "train.txt").write_text("000000\nM000000\n")
    loader = AmassHumanML3D(amass, humanml3d=hml, split="train", min_frames=60, max_frames=90)
    assert [(s.clip.metadata["name"], s.clip.num_frames) for s in loader] == [("000000", 80), ("M000000", 80)]
    assert any(item.reason.startswith("'the man lowers his leg.' [20:70]: 50 frames") for item in loader.excluded)
    # As in HumanML3D's loader, a whole clip out of bounds takes its sub-range captions with it.
    loader = AmassHumanML3D(amass, humanml3d=hml, split="train", min_frames=10, max_frames=60)
    assert list(loader) == [] and any(item.reason.startswith("000000: 80 frames") for item in loader.excluded)
    with pytest.raises(FileNotFoundError, match="split file"):
        AmassHumanML3D(amass, humanml3d=hml, split="test")


def test_mirroring_reflects_the_body_through_x(toy_smpl_dir: Path) -> None:
    body = BodyModel.load("male", smpl_dir=toy_smpl_dir)  # the toy skeleton is left/right symmetric
    rotations = smooth_rotations(12, 20.0, 22, seed=5)
    clip = MotionClip(rotations[:, 0], rotations[:, 1:], smooth_path(12, 20.0), shape=Shape("male"))
    joints = clip_joints(clip, body).numpy()
    mirrored = clip_joints(mirror_clip(clip), body).numpy()
    swap = list(range(24))
    for left, right in LEFT_RIGHT_PAIRS:
        swap[left], swap[right] = right, left
    np.testing.assert_allclose(mirrored, joints[:, swap] * [-1, 1, 1], atol=1e-9)
    np.testing.assert_allclose(mirror_clip(mirror_clip(clip)).body_pose, clip.body_pose)


# ---------------------------------------------------------------------------------------------- AIST++


def write_aistpp_motion(path: Path, *, frames: int, seed: int, root: np.ndarray | None = None) -> dict:
    path.parent.mkdir(parents=True, exist_ok=True)
    poses = smooth_rotations(frames, 60.0, 24, seed) * 0.3
    if root is not None:
        poses[:, 0] = root
    data = {
        "smpl_poses": poses.reshape(frames, 72),
        "smpl_trans": 90.0 * smooth_path(frames, 60.0),
        "smpl_scaling": np.array([90.0]),
        "smpl_loss": 0.1,
    }
    path.write_bytes(pickle.dumps(data, protocol=pickle.HIGHEST_PROTOCOL))  # as run_estimate_smpl.py writes
    return data


def test_aistpp_scaling_axes_music_genders_and_refusals(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    root = tmp_path / "aist_plusplus_final"
    source = write_aistpp_motion(root / "motions/gBR_sBM_cAll_d04_mBR0_ch01.pkl", frames=120, seed=6)
    write_aistpp_motion(root / "motions/gPO_sFM_cAll_d05_mPO1_ch02.pkl", frames=60, seed=7)
    # Stored z-up by mistake: after the y-up → z-up rotation the body lies on its back.
    write_aistpp_motion(
        root / "motions/gJB_sBM_cAll_d08_mJB0_ch01.pkl", frames=60, seed=8, root=np.array([np.pi / 2, 0, 0])
    )
    (root / "motions/gBR_sBM_cAll_d06_mBR0_ch03.pkl").write_bytes(
        pickle.dumps({"smpl_poses": _System(f"touch {tmp_path}/ran")})
    )
    truncated_copy(root / "motions/gBR_sBM_cAll_d04_mBR0_ch01.pkl", root / "motions/gBR_sBM_cAll_d07_mBR0_ch04.pkl")
    write_aistpp_motion(root / "motions/gBR_sBM_cAll_d09_mBR0_ch05.pkl", frames=60, seed=9)
    (root / "ignore_list.txt").write_text("gBR_sBM_cAll_d09_mBR0_ch05\n")
    write_wav(root / "wavs/mBR0.wav", 1.5)
    write_wav(root / "wavs/mPO1.wav", 5.0)
    write_wav(root / "wavs/mJB0.wav", 5.0)

    with caplog.at_level(logging.WARNING, logger="odoriko_core.data"):
        loader = AistPP(root, dancer_genders={"d04": "f", "d08": "male"})
        samples = {sample.clip.metadata["dancer"]: sample for sample in loader}
    assert sorted(samples) == ["d04", "d05", "d08"]
    d04 = samples["d04"]
    assert d04.task == "m2d" and d04.music_path == root / "wavs/mBR0.wav" and d04.music_offset_s == 0.0
    assert d04.clip.num_frames == 30  # 2 s of motion, cut to the 1.5 s of music
    assert d04.clip.shape == Shape("female") and d04.shape_known
    assert not samples["d05"].shape_known and samples["d05"].clip.num_frames == 20
    expected_transl = source["smpl_trans"][0:90:3] / 90.0 @ Y_UP_TO_Z_UP.T
    np.testing.assert_allclose(d04.clip.transl, expected_transl, atol=1e-12)
    expected_root = matrix_to_axis_angle(
        torch.from_numpy(Y_UP_TO_Z_UP) @ axis_angle_to_matrix(torch.from_numpy(source["smpl_poses"][0:90:3, :3]))
    )
    assert rotation_error(d04.clip.global_orient, expected_root.numpy()) < 1e-9
    np.testing.assert_allclose(d04.clip.body_pose, source["smpl_poses"].reshape(-1, 24, 3)[0:90:3, 1:22])

    upright_warnings = [r.getMessage() for r in caplog.records if "up axis" in r.getMessage()]
    assert len(upright_warnings) == 1 and "d08" in upright_warnings[0]
    skipped = {item.path.name: item.reason for item in loader.skipped}
    assert set(skipped) == {"gBR_sBM_cAll_d06_mBR0_ch03.pkl", "gBR_sBM_cAll_d07_mBR0_ch04.pkl"}
    assert "refusing to load posix.system" in skipped["gBR_sBM_cAll_d06_mBR0_ch03.pkl"]
    assert not (tmp_path / "ran").exists()
    assert [item.path.name for item in loader.excluded] == ["gBR_sBM_cAll_d09_mBR0_ch05.pkl"]


# ---------------------------------------------------------------------------------------------- FineDance


def write_finedance(path: Path, rotations: np.ndarray, transl: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = rotations.shape[0]
    rot6d = axis_angle_to_rot6d(torch.from_numpy(rotations)).numpy().reshape(frames, -1)
    np.save(path, np.concatenate((transl, rot6d), axis=1).astype(np.float32))


def test_finedance_layout_resampling_splits_and_skips(tmp_path: Path) -> None:
    root = tmp_path / "finedance"
    axis = np.array([0.0, 0.6, 0.8])
    time = np.arange(45) / 30.0
    rotations = np.repeat(((0.1 + 0.9 * time)[:, None] * axis)[:, None], 52, axis=1)  # every joint turns steadily
    rotations[:, 30:] = 0.0  # hands
    write_finedance(root / "motion/001.npy", rotations, smooth_path(45, 30.0))
    write_finedance(root / "motion/063.npy", rotations, smooth_path(45, 30.0))  # FineDance@Genre test
    write_finedance(root / "motion/116.npy", rotations, smooth_path(45, 30.0))  # ignored
    np.save(root / "motion/002.npy", np.zeros((45, 300), dtype=np.float32))
    broken = np.load(root / "motion/001.npy")
    broken[5, 7] = np.nan
    np.save(root / "motion/003.npy", broken)
    write_finedance(root / "motion/004.npy", rotations, smooth_path(45, 30.0))  # no music
    for name in ("001", "063", "116", "002", "003"):
        write_wav(root / f"music_wav/{name}.wav", 3.0)

    loader = FineDance(root)
    samples = {sample.clip.metadata["name"]: sample for sample in loader}
    assert sorted(samples) == ["001", "063"]
    clip = samples["001"].clip
    assert clip.num_frames == 30 and not samples["001"].shape_known and samples["001"].task == "m2d"
    # Output time k/20 is source frame 1.5k: even k on a frame, odd k halfway (exact for a steady turn).
    expected_local = (0.1 + 0.9 * np.arange(30) / 20.0)[:, None, None] * axis
    assert rotation_error(clip.body_pose, np.repeat(expected_local, 21, axis=1)) < 1e-5  # float32 storage
    root_y_up = axis_angle_to_matrix(torch.from_numpy(expected_local[:, 0]))
    expected_root = matrix_to_axis_angle(torch.from_numpy(Y_UP_TO_Z_UP) @ root_y_up).numpy()
    assert rotation_error(clip.global_orient, expected_root) < 1e-5
    assert samples["001"].music_path == root / "music_wav/001.wav"

    skipped = {item.path.name: item.reason for item in loader.skipped}
    assert set(skipped) == {"002.npy", "003.npy", "004.npy"}
    assert "(T, 315)" in skipped["002.npy"] and "NaN" in skipped["003.npy"] and "music" in skipped["004.npy"]
    assert [item.path.name for item in loader.excluded] == ["116.npy"]
    assert [s.clip.metadata["name"] for s in FineDance(root, split="test")] == ["063"]
    assert "063" not in {s.clip.metadata["name"] for s in FineDance(root, split="train")}


# ---------------------------------------------------------------------------------------------- 3DPW and EMDB


def test_3dpw_python2_pickles_runs_keypoints_and_cameras(tmp_path: Path) -> None:
    frames = 60
    folder = tmp_path / "3DPW/sequenceFiles"
    rng = np.random.default_rng(10)
    yaw = np.linspace(0, 0.5, frames)
    cam_poses = np.tile(np.eye(4), (frames, 1, 1))
    cam_poses[:, :3, :3] = axis_angle_to_matrix(torch.from_numpy(yaw[:, None] * [0.0, 1.0, 0.0])).numpy()
    cam_poses[:, :3, 3] = [0.1, 0.2, 3.0]
    poses = [smooth_rotations(frames, 30.0, 24, seed=11 + actor).reshape(frames, 72) * 0.3 for actor in range(2)]
    valid = [np.ones(frames), np.ones(frames)]
    valid[0][30:36] = 0
    poses2d = [rng.uniform(0, 1000, (frames, 3, 18)) for _ in range(2)]
    for keypoints in poses2d:
        keypoints[:, 2] = rng.uniform(0, 1, (frames, 18))
    sequence = {
        "sequence": "courtyard_basketball_00",
        "poses": poses,
        "trans": [smooth_path(frames, 30.0), smooth_path(frames, 30.0) + 1],
        "betas": [np.linspace(0, 1, 300), np.linspace(-1, 0, 300)],
        "genders": ["m", "f"],
        "poses2d": poses2d,
        "campose_valid": valid,
        "cam_poses": cam_poses,
        "cam_intrinsics": np.array([[1961.0, 0, 540], [0, 1969.0, 960], [0, 0, 1]]),
        "img_frame_ids": np.arange(frames),
        "jointPositions": [np.zeros((frames, 72))] * 2,
    }
    data = python2_pickle(sequence)
    assert b"cnumpy.core.multiarray\n_reconstruct" in data
    with pytest.raises(UnicodeDecodeError):  # raw array bytes as Python 2 str: only latin1 reads them
        pickle.loads(data)
    (folder / "train").mkdir(parents=True)
    (folder / "train/courtyard_basketball_00.pkl").write_bytes(data)
    (folder / "test").mkdir()
    (folder / "test/broken.pkl").write_bytes(data[: len(data) // 3])
    sequence["poses"] = [pose[:, :69] for pose in poses]
    (folder / "test/wrong.pkl").write_bytes(python2_pickle(sequence))

    loader = ThreeDPW(tmp_path / "3DPW")
    samples = list(loader)
    assert [(s.source.rsplit(" ", 2)[-2:], s.clip.num_frames) for s in samples] == [
        (["actor", "0[0:30]"], 20),
        (["actor", "0[36:60]"], 16),
        (["actor", "1[0:60]"], 40),
    ]
    first, _, second_actor = samples
    assert first.task == "v2m" and first.clip.shape == Shape("male", np.linspace(0, 1, 300)[:10])
    assert second_actor.clip.shape.gender == "female"
    np.testing.assert_allclose(first.keypoints_2d[::2], poses2d[0][0:30:3].transpose(0, 2, 1))
    np.testing.assert_allclose(first.camera_rotation[::2], cam_poses[0:30:3, :3, :3] @ Y_UP_TO_Z_UP.T, atol=1e-12)
    # The camera-aligned root R_camera · R_root is what it was in the source's own frame.
    source_root = axis_angle_to_matrix(torch.from_numpy(poses[0][0:30:3, :3])).numpy()
    aligned = first.camera_rotation[::2] @ axis_angle_to_matrix(torch.from_numpy(first.clip.global_orient[::2])).numpy()
    np.testing.assert_allclose(aligned, cam_poses[0:30:3, :3, :3] @ source_root, atol=1e-9)
    assert set(item.path.name for item in loader.skipped) == {"broken.pkl", "wrong.pkl"}
    assert [s.clip.num_frames for s in ThreeDPW(tmp_path / "3DPW", split="train", min_frames=17)] == [20, 40]


def write_emdb(path: Path, *, frames: int, emdb1: bool) -> dict:
    path.parent.mkdir(parents=True, exist_ok=True)
    kp2d = np.random.default_rng(12).uniform(0, 1000, (frames, 24, 2))
    kp2d[:, 4] = [-5.0, 10.0]  # the left knee is out of view
    data = {
        "gender": "female",
        "name": path.parent.parent.name + "_" + path.parent.name,
        "emdb1": emdb1,
        "emdb2": False,
        "n_frames": frames,
        "good_frames_mask": np.arange(frames) != 10,
        "camera": {
            "intrinsics": np.eye(3),
            "extrinsics": np.tile(np.eye(4), (frames, 1, 1)),
            "width": 1440,
            "height": 1920,
        },
        "smpl": {
            "poses_root": np.zeros((frames, 3)),
            "poses_body": smooth_rotations(frames, 30.0, 23, 13).reshape(frames, 69) * 0.3,
            "trans": smooth_path(frames, 30.0),
            "betas": np.linspace(0, 2, 10),
        },
        "kp2d": kp2d,
        "bboxes": {"bboxes": np.zeros((frames, 4)), "invalid_idxs": np.array([10])},
    }
    path.write_bytes(pickle.dumps(data, protocol=4))
    return data


def test_emdb_layout_holdout_and_keypoint_mapping(tmp_path: Path) -> None:
    root = tmp_path / "EMDB"
    source = write_emdb(root / "P0/00_walk_stairs/P0_00_walk_stairs_data.pkl", frames=61, emdb1=False)
    write_emdb(root / "P1/14_outdoor_climb/P1_14_outdoor_climb_data.pkl", frames=61, emdb1=True)
    loader = EMDB(root)
    samples = list(loader)
    # Bad frame 10 splits the sequence: [0, 10) is 7 output frames (< 16, excluded), [11, 61) is 33.
    assert [(s.clip.metadata["name"], s.clip.num_frames) for s in samples] == [("P0_00_walk_stairs", 33)]
    assert [item.path.name for item in loader.excluded] == [
        "P0_00_walk_stairs_data.pkl",
        "P1_14_outdoor_climb_data.pkl",
    ]
    sample = samples[0]
    assert sample.clip.shape == Shape("female", np.linspace(0, 2, 10)) and sample.task == "v2m"
    keypoints = sample.keypoints_2d
    assert np.all(keypoints[:, [OPENPOSE18_NAMES.index(n) for n in ("nose", "left_eye", "right_ear")], 2] == 0)
    assert np.all(keypoints[:, OPENPOSE18_NAMES.index("left_knee"), 2] == 0)
    np.testing.assert_allclose(keypoints[::2, OPENPOSE18_NAMES.index("right_wrist"), :2], source["kp2d"][11::3, 21])
    assert len(list(EMDB(root, exclude_emdb1=False))) == 2


# ---------------------------------------------------------------------------------------------- registry, samples


def test_registry_and_sample_checks(tmp_path: Path) -> None:
    assert set(LOADERS) == {"amass", "aistpp", "finedance", "3dpw", "emdb"}
    with pytest.raises(ValueError, match="unknown dataset"):
        open_dataset("kit", tmp_path)
    with pytest.raises(ValueError, match="go together"):
        open_datasets(amass=tmp_path)
    root = tmp_path / "finedance"
    write_finedance(root / "motion/001.npy", np.zeros((30, 52, 3)), smooth_path(30, 30.0))
    write_wav(root / "music_wav/001.wav", 2.0)
    assert [s.clip.num_frames for s in load_dataset("finedance", root)] == [20]
    assert [s.task for s in iter_samples(open_datasets(finedance=root))] == ["m2d"]

    clip = MotionClip(np.zeros((4, 3)), np.zeros((4, 21, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="caption"):
        DatasetSample(clip=clip, task="t2m", source="x")
    with pytest.raises(ValueError, match="keypoints_2d"):
        DatasetSample(clip=clip, task="v2m", source="x", camera_rotation=np.eye(3))
    with pytest.raises(ValueError, match="keypoints_2d must have shape"):
        DatasetSample(clip=clip, task="v2m", source="x", camera_rotation=np.eye(3), keypoints_2d=np.zeros((3, 18, 3)))
    with pytest.raises(ValueError, match="20 fps"):
        DatasetSample(
            clip=MotionClip(np.zeros((4, 3)), np.zeros((4, 21, 3)), np.zeros((4, 3)), fps=30),
            task="m2d",
            source="x",
            music_path=Path("a.wav"),
        )
