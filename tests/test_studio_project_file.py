"""The `.odoriko` project file: what is saved opens equal, and a hostile file is refused with a reason."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from conftest import noisy_clip

import studio.project_file as project_file
from odoriko_core.body import Shape
from studio.project_file import (
    Project,
    ProjectBody,
    ProjectCondition,
    ProjectError,
    project_bytes,
    read_project,
    song_member,
)

TALL = Shape("female", [2.0, -1.0] + [0.0] * 8)


def _project() -> Project:
    condition = ProjectCondition(
        mode="text + music",
        prompt="a person <b>waves</b>",
        seconds=4.5,
        steps=25,
        guidance=2.5,
        guidance_min_timestep=25,
        shape_guidance=True,
        smoothing=1.0,
        feet_cleanup=True,
        sampler="unipc",
        seed=7,
        lock_noise=True,
        song="song.ogg",
    )
    bodies = (
        ProjectBody(
            shape=TALL,
            color=(86, 148, 220),
            noise_seed=0,
            made_from="a person waves",
            clip=noisy_clip(TALL, metadata={"prompt": "a person waves"}),
            song="song.ogg",
        ),
        ProjectBody(
            shape=Shape("male"),
            color=(231, 111, 81),
            noise_seed=3,
            male_probability=0.8,
            source_keypoints=np.random.default_rng(1).uniform(-0.5, 0.5, (12, 18, 3)).astype(np.float32),
        ),
    )
    return Project(bodies=bodies, selected=1, condition=condition, songs={"song.ogg": b"OggS fake audio"})


def test_a_saved_project_opens_equal() -> None:
    saved = _project()
    opened = read_project(project_bytes(saved, body_model_id="bundled"))
    assert opened.selected == 1 and opened.condition == saved.condition and opened.songs == saved.songs
    for mine, theirs in zip(saved.bodies, opened.bodies, strict=True):
        assert (
            theirs.shape,
            theirs.color,
            theirs.noise_seed,
            theirs.made_from,
            theirs.male_probability,
            theirs.song,
        ) == (mine.shape, mine.color, mine.noise_seed, mine.made_from, mine.male_probability, mine.song)
    np.testing.assert_array_equal(opened.bodies[1].source_keypoints, saved.bodies[1].source_keypoints)
    assert opened.bodies[0].source_keypoints is None
    first = opened.bodies[0].clip
    assert first is not None and opened.bodies[1].clip is None
    original = saved.bodies[0].clip
    for name in ("global_orient", "body_pose", "transl"):
        np.testing.assert_array_equal(getattr(first, name), getattr(original, name))
    assert first.metadata == original.metadata


def test_song_members_are_safe_file_names() -> None:
    assert song_member("../../etc/My Song!.ogg") == "etc_My_Song.ogg"
    assert song_member("a/b.wav") == "a_b.wav" and song_member("plain.flac") == "plain.flac"
    assert project_file._MEMBER.match(f"songs/{song_member('../../etc/My Song!.ogg')}")


def _rewrite(data: bytes, *, manifest: dict | None = None, extra: dict[str, bytes] | None = None) -> bytes:
    source = zipfile.ZipFile(io.BytesIO(data))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as bundle:
        for name in source.namelist():
            content = source.read(name)
            if name == "project.json" and manifest is not None:
                content = json.dumps(manifest).encode()
            bundle.writestr(name, content)
        for name, content in (extra or {}).items():
            bundle.writestr(name, content)
    return out.getvalue()


def _manifest(data: bytes) -> dict:
    return json.loads(zipfile.ZipFile(io.BytesIO(data)).read("project.json"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: m.update(version=2), "version 2"),
        (lambda m: m.update(format="other"), "not an Odoriko project"),
        (lambda m: m["bodies"][0].update(color=[300, 0, 0]), "color"),
        (lambda m: m["bodies"][0].update(betas=[1e9] * 10), "betas"),
        (lambda m: m["bodies"][0].update(gender="robot"), "gender"),
        (lambda m: m["bodies"][0].update(clip="clips/9.npz"), "not in the file"),
        (lambda m: m["bodies"][1].update(male_probability=3.0), "male_probability"),
        (lambda m: m.update(selected=5), "selected"),
        (lambda m: m["condition"].update(seed="7"), "seed"),
        (lambda m: m["condition"].update(guidance_min_timestep=2.5), "guidance_min_timestep"),
        (lambda m: m["condition"].update(shape_guidance="yes"), "shape_guidance"),
        (lambda m: m["condition"].update(feet_cleanup=1), "feet_cleanup"),
        (lambda m: m["condition"].update(song="songs/missing.ogg"), "not in the file"),
        (lambda m: m.update(bodies=[]), "1 to 6 bodies"),
        (lambda m: m["bodies"][0].update(input="inputs/7.npy"), "input keypoints .* not in the file"),
    ],
)
def test_an_ill_formed_manifest_is_refused_with_its_reason(change, message: str) -> None:
    data = project_bytes(_project(), body_model_id="bundled")
    manifest = _manifest(data)
    change(manifest)
    with pytest.raises(ProjectError, match=message):
        read_project(_rewrite(data, manifest=manifest))


def test_a_project_saved_before_the_guidance_interval_opens_guided_at_every_step() -> None:
    data = project_bytes(_project(), body_model_id="bundled")
    manifest = _manifest(data)
    del manifest["condition"]["guidance_min_timestep"], manifest["condition"]["shape_guidance"]
    del manifest["condition"]["feet_cleanup"]
    condition = read_project(_rewrite(data, manifest=manifest)).condition
    assert condition is not None and condition.guidance_min_timestep == 0 and not condition.shape_guidance
    assert not condition.feet_cleanup  # its motion was the network's own, and opens as it was


def test_hostile_archives_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    data = project_bytes(_project(), body_model_id="bundled")
    with pytest.raises(ProjectError, match="not a zip"):
        read_project(b"not a zip at all")
    with pytest.raises(ProjectError, match="unexpected member"):
        read_project(_rewrite(data, extra={"../../evil.sh": b"rm -rf /"}))
    with pytest.raises(ProjectError, match="unexpected member"):
        read_project(_rewrite(data, extra={"clips/0.pkl": b"\x80\x04"}))
    pickled = io.BytesIO()
    np.save(pickled, np.array([object()], dtype=object), allow_pickle=True)
    bad_clip = io.BytesIO()
    with zipfile.ZipFile(bad_clip, "w") as bundle:
        for name in ("poses", "trans", "betas", "gender", "mocap_framerate"):
            bundle.writestr(f"{name}.npy", pickled.getvalue())
    source = zipfile.ZipFile(io.BytesIO(data))
    swapped = io.BytesIO()
    with zipfile.ZipFile(swapped, "w") as bundle:
        for name in source.namelist():
            bundle.writestr(name, bad_clip.getvalue() if name == "clips/0.npz" else source.read(name))
    with pytest.raises(ProjectError, match="cannot be read"):
        read_project(swapped.getvalue())
    monkeypatch.setattr(project_file, "MAX_PROJECT_BYTES", 1000)
    with pytest.raises(ProjectError, match="more than"):
        read_project(data)


def _with_member(data: bytes, name: str, content: bytes) -> bytes:
    source = zipfile.ZipFile(io.BytesIO(data))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as bundle:
        for member in source.namelist():
            bundle.writestr(member, content if member == name else source.read(member))
    return out.getvalue()


def _clip_at(fps: float) -> bytes:
    """The first body's clip member, declaring `fps`."""
    from odoriko_core.export.npz import npz_bytes

    clip = _project().bodies[0].clip
    assert clip is not None
    arrays = dict(np.load(io.BytesIO(npz_bytes(clip, body_model_id="bundled")), allow_pickle=False))
    arrays["mocap_framerate"] = np.float64(fps)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _keypoints_of(dtype: type, *, frames: int = 12) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.zeros((frames, 18, 3), dtype=dtype), allow_pickle=False)
    return buffer.getvalue()


ABSURD_VALUE_CASES: list[tuple[str, object, str]] = [
    ("noise seed 10**30", lambda m: m["bodies"][0].update(noise_seed=10**30), r"'noise_seed' must be .* to 2147483647"),
    ("noise seed -10**30", lambda m: m["bodies"][0].update(noise_seed=-(10**30)), "'noise_seed' must be an integer"),
    ("noise seed -1", lambda m: m["bodies"][1].update(noise_seed=-1), "'noise_seed' must be an integer from 0"),
    ("noise seed 2**31", lambda m: m["bodies"][1].update(noise_seed=2**31), "'noise_seed' must be an integer"),
    ("clip at 1e-300 fps", ("clips/0.npz", _clip_at(1e-300)), r"fps must be a number in \[1, 1000\]"),
    ("clip at 1e300 fps", ("clips/0.npz", _clip_at(1e300)), r"fps must be a number in \[1, 1000\]"),
    ("clip at 0.5 fps", ("clips/0.npz", _clip_at(0.5)), "fps must be a number"),
    ("complex input keypoints", ("inputs/1.npy", _keypoints_of(np.complex128)), "complex128"),
    ("bool input keypoints", ("inputs/1.npy", _keypoints_of(np.bool_)), "finite real"),
    ("no input keypoint frames", ("inputs/1.npy", _keypoints_of(np.float32, frames=0)), "frames ≥ 1"),
]


@pytest.mark.parametrize(("case", "change", "message"), ABSURD_VALUE_CASES, ids=[c[0] for c in ABSURD_VALUE_CASES])
def test_an_absurd_value_is_refused_with_its_reason(case: str, change: object, message: str) -> None:
    import warnings

    data = project_bytes(_project(), body_model_id="bundled")
    if callable(change):
        manifest = _manifest(data)
        change(manifest)
        data = _rewrite(data, manifest=manifest)
    else:
        data = _with_member(data, *change)  # type: ignore[misc]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a cast with a warning is not a refusal
        with pytest.raises(ProjectError, match=message):
            read_project(data)
