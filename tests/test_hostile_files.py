"""Hostile files at every reader, one table per reader: tiny files whose headers lie (a terabyte array, a
member that claims gigabytes, 5,000 songs, an 8,000-frame clip) and damaged or ill-typed ones. Each must be
refused with the reader's own one-sentence error before anything large is allocated: the refusal is checked
with tracemalloc's peak (numpy reports its buffers to it), so a reader that allocates first fails here."""

from __future__ import annotations

import io
import json
import re
import struct
import tracemalloc
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from odoriko_core.body import Shape
from odoriko_core.conditions import ConditionInputError
from odoriko_core.conditions.keypoints import KeypointEncoder
from odoriko_core.export import load_npz
from odoriko_core.export.npz import npz_bytes
from odoriko_core.motion import MotionClip
from studio.project_file import Project, ProjectBody, ProjectError, project_bytes, read_project

PEAK_BYTES = 16 * 2**20
"""No refusal here may allocate more than this: the lies below claim gigabytes to terabytes."""


def _refused(call: Callable[[], object], error: type[Exception], message: str) -> None:
    tracemalloc.start()
    try:
        with pytest.raises(error, match=message) as raised:
            call()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < PEAK_BYTES, f"{peak / 2**20:.0f} MiB allocated before the refusal"
    assert "\n" not in str(raised.value) and len(str(raised.value)) < 400, str(raised.value)


# ------------------------------------------------------------------------------------------- builders
def _npy(array: np.ndarray | None = None, *, shape: tuple[int, ...] = (), descr: str = "<f8") -> bytes:
    """An .npy of `array`, or a bare header declaring `shape` and `descr` with no data behind it."""
    stream = io.BytesIO()
    if array is not None:
        np.save(stream, array, allow_pickle=array.dtype.hasobject)
    else:
        np.lib.format.write_array_header_1_0(stream, {"descr": descr, "fortran_order": False, "shape": shape})
    return stream.getvalue()


def _zip(members: dict[str, bytes], compression: int = zipfile.ZIP_DEFLATED) -> bytes:
    stream = io.BytesIO()
    with zipfile.ZipFile(stream, "w", compression=compression) as bundle:
        for name, data in members.items():
            bundle.writestr(name, data)
    return stream.getvalue()


def _patch(
    data: bytes, member: str, *, flags: int | None = None, method: int | None = None, size: int | None = None
) -> bytes:
    """The archive with one member's headers rewritten: its flag bits, compression method or declared size."""
    out = bytearray(data)
    encoded = member.encode()
    for signature, flag_at, size_at, name_at in ((b"PK\x03\x04", 6, 22, 30), (b"PK\x01\x02", 8, 24, 46)):
        start = out.find(signature)
        while start >= 0:
            if out[start + name_at : start + name_at + len(encoded)] == encoded:
                if flags is not None:
                    struct.pack_into("<H", out, start + flag_at, flags)
                if method is not None:
                    struct.pack_into("<H", out, start + flag_at + 2, method)
                if size is not None:
                    struct.pack_into("<I", out, start + size_at, size)
            start = out.find(signature, start + 4)
    return bytes(out)


def _damaged(data: bytes, member: str) -> bytes:
    """The archive with the middle of one member's compressed data overwritten."""
    info = zipfile.ZipFile(io.BytesIO(data)).getinfo(member)
    name_length, extra_length = struct.unpack_from("<HH", data, info.header_offset + 26)
    start = info.header_offset + 30 + name_length + extra_length
    middle = start + info.compress_size // 2
    return data[:middle] + b"\xff" * 8 + data[middle + 8 :]


def _clip(frames: int = 8) -> MotionClip:
    return MotionClip(
        global_orient=np.zeros((frames, 3)),
        body_pose=np.zeros((frames, 21, 3)),
        transl=np.zeros((frames, 3)),
        shape=Shape("female"),
        metadata={"prompt": "a person waves"},
    )


def _clip_members(**replaced: bytes) -> dict[str, bytes]:
    """The members of a good clip archive, some replaced."""
    source = zipfile.ZipFile(io.BytesIO(npz_bytes(_clip(), body_model_id="test")))
    return {name: replaced.get(name.removesuffix(".npy"), source.read(name)) for name in source.namelist()}


# -------------------------------------------------------------------------------------------- clip .npz
def _dicts() -> bytes:
    return _npy(np.array([{"a": 1}, {"b": 2}], dtype=object))


NPZ_CASES: list[tuple[str, Callable[[], bytes], str]] = [
    ("poses claim 10 TB", lambda: _zip(_clip_members(poses=_npy(shape=(2**33, 156)))), "declares 10,720,238,370,816"),
    ("poses claim more than their member", lambda: _zip(_clip_members(poses=_npy(shape=(2000, 156)))), "declares"),
    (
        "an 8,000-frame clip",
        lambda: _zip(_clip_members(poses=_npy(np.zeros((8000, 156))))),
        "8000 frames; at most 2400",
    ),
    ("trans of 8,000 frames", lambda: _zip(_clip_members(trans=_npy(np.zeros((8000, 3))))), "8000 frames"),
    ("poses an object array of dicts", lambda: _zip(_clip_members(poses=_dicts())), "never Python objects"),
    ("complex poses", lambda: _zip(_clip_members(poses=_npy(np.zeros((8, 156), complex)))), "complex128 values"),
    (
        "2-D string metadata",
        lambda: _zip(
            _clip_members(metadata_keys=_npy(np.array([["a", "b"]])), metadata_values=_npy(np.array([["c", "d"]])))
        ),
        "metadata_keys must be one row of text",
    ),
    ("numeric metadata", lambda: _zip(_clip_members(metadata_keys=_npy(np.zeros(1)))), "one row of text"),
    ("a member that claims 3 GB", lambda: _patch(_zip(_clip_members()), "poses.npy", size=3 << 30), "bytes declared"),
    ("an encrypted member", lambda: _patch(_zip(_clip_members()), "poses.npy", flags=1), "'poses.npy' is encrypted"),
    ("an unknown compression", lambda: _patch(_zip(_clip_members()), "poses.npy", method=99), "compression 99"),
    ("a damaged member", lambda: _damaged(_zip(_clip_members()), "poses.npy"), "'poses.npy' is damaged"),
    (
        "65 members",
        lambda: _zip({**_clip_members(), **{f"x{i}.npy": _npy(np.zeros(1)) for i in range(60)}}),
        "at most 64",
    ),
    ("a bare npy header", lambda: _npy(shape=(2**40,)), "a single .npy array"),
]


@pytest.mark.parametrize(("case", "build", "message"), NPZ_CASES, ids=[c[0] for c in NPZ_CASES])
def test_a_lying_clip_archive_is_refused_before_it_is_unpacked(
    tmp_path: Path, case: str, build: Callable[[], bytes], message: str
) -> None:
    path = tmp_path / "clip.npz"
    path.write_bytes(build())
    assert path.stat().st_size < 200_000
    _refused(lambda: load_npz(path), ValueError, message)


@pytest.mark.parametrize(("case", "build", "message"), NPZ_CASES, ids=[c[0] for c in NPZ_CASES])
def test_the_cli_refuses_each_lying_clip_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, build: Callable[[], bytes], message: str
) -> None:
    from odoriko_core.cli import main

    path = tmp_path / "clip.npz"
    path.write_bytes(build())
    assert main(["export", str(path), "--format", "bvh", "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), lines
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_clip_at_the_frame_limit_still_reads() -> None:
    from odoriko_core.io import MAX_CLIP_FRAMES

    clip = load_npz(io.BytesIO(npz_bytes(_clip(MAX_CLIP_FRAMES), body_model_id="test")))
    assert clip.num_frames == MAX_CLIP_FRAMES and clip.metadata == {"prompt": "a person waves"}


# ------------------------------------------------------------------------------------------- keypoints
KEYPOINT_CASES: list[tuple[str, str, Callable[[], bytes], str]] = [
    ("an .npy claiming 1 TB", "k.npy", lambda: _npy(shape=(2**36, 18, 2)), "declares"),
    ("an .npy of dicts", "k.npy", _dicts, "never Python objects"),
    (
        "an .npz unpacking to 2.7 GB",
        "k.npz",
        lambda: _zip({"keypoints.npy": _npy(shape=(12_500_000, 18, 3), descr="<f4")}),
        "declares",
    ),
    (
        "an .npz member claiming 2.7 GB",
        "k.npz",
        lambda: _patch(_zip({"keypoints.npy": _npy(np.zeros((10, 18, 3)))}), "keypoints.npy", size=2_700_000_000),
        "bytes declared",
    ),
    ("complex keypoints", "k.npy", lambda: _npy(np.zeros((10, 18, 3), complex)), "complex128"),
    (
        "fps inf",
        "k.npz",
        lambda: _zip({"keypoints.npy": _npy(np.ones((10, 18, 3))), "fps.npy": _npy(np.array(np.inf))}),
        r"must be a number in \[1, 1000\]",
    ),
    ("three minutes at 20 fps", "k.npy", lambda: _npy(np.ones((3600, 18, 3))), "at most 120 s"),
    (
        "a damaged .npz",
        "k.npz",
        lambda: _damaged(_zip({"keypoints.npy": _npy(np.ones((900, 18, 3)))}), "keypoints.npy"),
        "is damaged",
    ),
]


@pytest.mark.parametrize(("case", "file", "build", "message"), KEYPOINT_CASES, ids=[c[0] for c in KEYPOINT_CASES])
def test_a_lying_keypoint_file_is_refused_before_it_is_unpacked(
    tmp_path: Path, case: str, file: str, build: Callable[[], bytes], message: str
) -> None:
    path = tmp_path / file
    path.write_bytes(build())
    _refused(lambda: KeypointEncoder().encode(path), ConditionInputError, message)


# -------------------------------------------------------------------------------------------- projects
def _project_members(**replaced: bytes) -> dict[str, bytes]:
    body = ProjectBody(
        shape=Shape("female"),
        color=(1, 2, 3),
        noise_seed=0,
        clip=_clip(),
        song="song.ogg",
        source_keypoints=np.zeros((8, 18, 3), np.float32),
    )
    data = project_bytes(Project(bodies=(body,), selected=0, songs={"song.ogg": b"OggS"}), body_model_id="test")
    source = zipfile.ZipFile(io.BytesIO(data))
    return {name: replaced.get(name, source.read(name)) for name in source.namelist()}


def _with_seed(digits: str) -> bytes:
    """project.json with the body's noise seed written as these digits (json.dumps cannot write 5,000)."""
    manifest = json.loads(_project_members()["project.json"])
    manifest["bodies"][0]["noise_seed"] = "SEED"
    return json.dumps(manifest).replace('"SEED"', digits).encode()


def _songs(count: int) -> bytes:
    return _zip({**_project_members(), **{f"songs/s{i}.ogg": b"" for i in range(count)}})


PROJECT_CASES: list[tuple[str, Callable[[], bytes], str]] = [
    ("5,000 songs", lambda: _songs(5000), "holds 5,004 files; at most 20"),
    ("eight songs", lambda: _songs(7), "at most 7 songs, this one 8"),
    (
        "a clip claiming 1 TB",
        lambda: _zip(_project_members(**{"clips/0.npz": _zip(_clip_members(poses=_npy(shape=(2**33, 156))))})),
        "declares",
    ),
    (
        "an 8,000-frame clip",
        lambda: _zip(_project_members(**{"clips/0.npz": npz_bytes(_clip(8000), body_model_id="test")})),
        "8000 frames",
    ),
    (
        "keypoints claiming 1 TB",
        lambda: _zip(_project_members(**{"inputs/0.npy": _npy(shape=(2**36, 18, 3))})),
        "declares",
    ),
    (
        "8,000 frames of keypoints",
        lambda: _zip(_project_members(**{"inputs/0.npy": _npy(np.zeros((8000, 18, 3), np.float32))})),
        "8000 frames",
    ),
    ("keypoints of dicts", lambda: _zip(_project_members(**{"inputs/0.npy": _dicts()})), "never Python objects"),
    (
        "2-D string metadata",
        lambda: _zip(_project_members(**{"clips/0.npz": _zip(_clip_members(metadata_values=_npy(np.array([["a"]]))))})),
        "one row of text",
    ),
    ("a damaged member", lambda: _damaged(_zip(_project_members()), "clips/0.npz"), "'clips/0.npz' is damaged"),
    ("a damaged manifest", lambda: _damaged(_zip(_project_members()), "project.json"), "'project.json' is damaged"),
    ("an encrypted member", lambda: _patch(_zip(_project_members()), "project.json", flags=1), "is encrypted"),
    ("an unknown compression", lambda: _patch(_zip(_project_members()), "songs/song.ogg", method=99), "compression 99"),
    (
        "a member claiming 3 GB",
        lambda: _patch(_zip(_project_members()), "songs/song.ogg", size=3 << 30),
        r"unpacks to more than 256 MiB \(3,221,2\d\d,\d{3} bytes declared\)",
    ),
    ("a 5,000-digit seed", lambda: _zip(_project_members(**{"project.json": _with_seed("7" * 5000)})), "5000 digits"),
]


@pytest.mark.parametrize(("case", "build", "message"), PROJECT_CASES, ids=[c[0] for c in PROJECT_CASES])
def test_a_lying_project_is_refused_before_it_is_unpacked(case: str, build: Callable[[], bytes], message: str) -> None:
    data = build()
    assert len(data) < 2_000_000
    _refused(lambda: read_project(data), ProjectError, message)


def test_the_built_project_opens() -> None:
    project = read_project(_zip(_project_members()))
    assert project.bodies[0].clip is not None and project.bodies[0].source_keypoints is not None
    assert project.songs == {"song.ogg": b"OggS"}


# ---------------------------------------------------------------------------------------- OpenPose zips
def _openpose(**patch: int) -> bytes:
    frame = json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 54}]}).encode()
    data = _zip({f"clip_{i:06d}_keypoints.json": frame for i in range(30)})
    return _patch(data, "clip_000007_keypoints.json", **patch) if patch else data


OPENPOSE_CASES: list[tuple[str, Callable[[], bytes], str]] = [
    ("not a zip", lambda: b"PK\x03\x04 but nothing after", "not a zip archive"),
    ("an encrypted frame", lambda: _openpose(flags=1), "is encrypted"),
    ("an unknown compression", lambda: _openpose(method=99), "compression 99"),
    ("a frame claiming 3 GB", lambda: _openpose(size=3 << 30), "unpacks to more than 256 MiB"),
    ("a damaged frame", lambda: _damaged(_openpose(), "clip_000007_keypoints.json"), "is damaged"),
]


@pytest.mark.parametrize(("case", "build", "message"), OPENPOSE_CASES, ids=[c[0] for c in OPENPOSE_CASES])
def test_a_lying_openpose_zip_is_refused_and_leaves_nothing(
    tmp_path: Path, case: str, build: Callable[[], bytes], message: str
) -> None:
    from studio.server.uploads import unpack_openpose

    archive = tmp_path / "poses.zip"
    archive.write_bytes(build())
    _refused(lambda: unpack_openpose(archive), ConditionInputError, message)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("upload", "folder"), [("poses.zip", "poses_openpose"), ("walk_openpose.zip", "walk_openpose")]
)
def test_an_openpose_zip_unpacks_beside_itself_under_one_suffix(tmp_path: Path, upload: str, folder: str) -> None:
    """The folder (and so the status and the estimate's name) says "openpose" once, whatever the upload."""
    from studio.server.uploads import unpack_openpose

    archive = tmp_path / upload
    archive.write_bytes(_openpose())
    unpacked = unpack_openpose(archive)
    assert unpacked.name == folder and len(list(unpacked.iterdir())) == 30 and not archive.exists()


# --------------------------------------------------------------------- body model files and datasets
def _body_npz(path: Path) -> None:
    from conftest import toy_body_arrays

    members = {f"{key}.npy": _npy(np.asarray(value)) for key, value in toy_body_arrays().items()}
    path.write_bytes(_zip({**members, "shapedirs.npy": _npy(shape=(6890, 3, 2**30))}))


def _read_body(path: Path) -> object:
    from odoriko_core.body.files import read_body_model_file

    return read_body_model_file(path, gender="female")


def _read_dataset_npz(path: Path) -> object:
    from odoriko_core.data.sample import load_npz as load_dataset_npz

    return load_dataset_npz(path, ("poses", "trans"))


def _read_dataset_npy(path: Path) -> object:
    from odoriko_core.data.sample import load_npy

    return load_npy(path)


def _errors() -> dict[str, type[Exception]]:
    from odoriko_core.body.files import BodyModelFileError
    from odoriko_core.data.sample import DatasetFileError

    return {"body": BodyModelFileError, "dataset": DatasetFileError}


OTHER_CASES: list[tuple[str, str, Callable[[Path], None], Callable[[Path], object], str, str]] = [
    ("a body whose shapedirs claim 177 TB", "SMPL_FEMALE.npz", _body_npz, _read_body, "body", "declares"),
    (
        "an AMASS file whose poses claim 10 TB",
        "01_poses.npz",
        lambda p: p.write_bytes(_zip({"poses.npy": _npy(shape=(2**33, 156)), "trans.npy": _npy(np.zeros((4, 3)))})),
        _read_dataset_npz,
        "dataset",
        "declares",
    ),
    (
        "a FineDance motion claiming 1 TB",
        "001.npy",
        lambda p: p.write_bytes(_npy(shape=(2**31, 315))),
        _read_dataset_npy,
        "dataset",
        "declares",
    ),
]


@pytest.mark.parametrize(
    ("case", "file", "build", "read", "kind", "message"), OTHER_CASES, ids=[c[0] for c in OTHER_CASES]
)
def test_a_lying_body_or_dataset_file_is_refused_before_it_is_unpacked(
    tmp_path: Path,
    case: str,
    file: str,
    build: Callable[[Path], None],
    read: Callable[[Path], object],
    kind: str,
    message: str,
) -> None:
    path = tmp_path / file
    build(path)
    _refused(lambda: read(path), _errors()[kind], message)


# ------------------------------------------------------------------------------- OpenPose JSON folders
_FRAME = json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 54}]})
FOLDER_CASES: list[tuple[str, dict[str, str], str]] = [
    (
        "a 2 MiB frame",
        {"a_0_keypoints.json": _FRAME[:-1] + ', "pad": "' + "x" * (2 << 20) + '"}'},
        "more than the 1048576",
    ),
    ("a 5,000-digit number", {"a_0_keypoints.json": _FRAME.replace("1.0", "9" * 5000, 1)}, "5000 digits"),
    (
        "four frames over a limit of three",
        {f"a_{i}_keypoints.json": _FRAME for i in range(4)},
        "4 keypoint files; at most 3",
    ),
]


@pytest.mark.parametrize(("case", "files", "message"), FOLDER_CASES, ids=[c[0] for c in FOLDER_CASES])
def test_a_lying_openpose_folder_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, case: str, files: dict[str, str], message: str
) -> None:
    from odoriko_core.conditions import keypoints

    monkeypatch.setattr(keypoints, "MAX_KEYPOINT_FILES", 3)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    with pytest.raises(ConditionInputError, match=message):
        KeypointEncoder().encode(tmp_path)


@pytest.mark.parametrize(
    "array",
    [
        np.asfortranarray(np.arange(24.0).reshape(2, 3, 4)),
        np.arange(6, dtype=">i4").reshape(3, 2),
        np.zeros((0, 3)),
        np.array("female"),
        np.array([True, False]),
        np.array([b"a", b"bc"]),
    ],
    ids=["fortran", "big-endian", "empty", "text scalar", "bools", "bytes"],
)
def test_the_bounded_reader_reads_what_numpy_writes(array: np.ndarray) -> None:
    from odoriko_core.io import read_npy

    read = read_npy(io.BytesIO(_npy(array)), name="x.npy")
    assert read.dtype == array.dtype and read.shape == array.shape and np.array_equal(read, array)
    assert read.flags.writeable
