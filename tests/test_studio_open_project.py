"""Opening a project in a real tab is all or nothing: a file that cannot open is one message in that tab, and
the row, the scene, the panel, the status and Undo stay as they were."""

from __future__ import annotations

import io
import struct
import time
import zipfile
import zlib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from conftest import noisy_clip
from studio_clients import bare_tab, untrained_studio

import studio.project_file as project_file
import studio.projects as projects
import studio.server.uploads as uploads
import studio.session as session_module
from odoriko_core.body import Shape
from studio.project_file import Project, ProjectBody, ProjectCondition, project_bytes
from studio.server.app import Studio
from studio.session import Session


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    with untrained_studio() as running:
        yield running


@pytest.fixture
def tab(studio: Studio) -> Iterator[Session]:
    """A tab of two bodies (the second added by Row → Add), its status set to a line of its own."""
    with bare_tab(studio) as session:
        session.row_edits.edit("Add")
        session.tab.set_status("Before opening.")
        yield session


def _project(*, keypoint_frames: int = 12, noise_seed: int = 3, song: bytes | None = None) -> bytes:
    """Three bodies, one of them estimated (with its input keypoints), under a text condition."""
    condition = ProjectCondition(
        mode="text",
        prompt="a person waves",
        seconds=2.0,
        steps=4,
        guidance=2.5,
        smoothing=0.75,
        sampler="unipc",
        seed=11,
        lock_noise=True,
    )
    shapes = (Shape("female", [1.0] + [0.0] * 9), Shape("male"), Shape("female", [-1.0] + [0.0] * 9))
    keypoints = np.random.default_rng(1).uniform(-0.5, 0.5, (keypoint_frames, 18, 3)).astype(np.float32)
    bodies = tuple(
        ProjectBody(
            shape=shape,
            color=(86, 148, 220),
            noise_seed=noise_seed if index == 1 else index,
            clip=noisy_clip(shape),
            made_from="estimated from clip" if index == 2 else "a person waves",
            male_probability=0.2 if index == 2 else None,
            source_keypoints=keypoints if index == 2 else None,
            song="tune.ogg" if song is not None and index == 0 else None,
        )
        for index, shape in enumerate(shapes)
    )
    songs = {} if song is None else {"tune.ogg": song}
    return project_bytes(Project(bodies=bodies, selected=2, condition=condition, songs=songs), body_model_id="test")


def _spoiled_member(data: bytes, name: str, *, encrypt: bool = False) -> bytes:
    """`data` with member `name` damaged (its deflated bytes flipped) or marked encrypted (the flag bit in
    its local and central headers), the rest of the archive as it was."""
    out = bytearray(data)
    with zipfile.ZipFile(io.BytesIO(data)) as bundle:
        info = bundle.getinfo(name)
    start = info.header_offset
    name_length, extra_length = struct.unpack("<HH", out[start + 26 : start + 30])
    if not encrypt:
        body = start + 30 + name_length + extra_length
        out[body : body + info.compress_size] = bytes(b ^ 0x55 for b in out[body : body + info.compress_size])
        return bytes(out)
    out[start + 6] |= 0x1
    entry = out.find(b"PK\x01\x02")
    while entry >= 0:
        (length,) = struct.unpack("<H", out[entry + 28 : entry + 30])
        if out[entry + 46 : entry + 46 + length] == name.encode():
            out[entry + 8] |= 0x1
        entry = out.find(b"PK\x01\x02", entry + 1)
    return bytes(out)


def _state(session: Session) -> tuple:
    """All an opening that failed must leave as it was."""
    lineup = session.lineup
    return (
        tuple((body.uid, body.shape, body.version, id(body.clip), body.noise_seed) for body in lineup.bodies),
        lineup.selected,
        len(lineup._undo),
        session.tab.status.content,
        session.conditions.values(song=None),
        tuple(rig.uid for rig in session.viewport._rigs if rig.uid is not None),  # the bodies the scene shows
        session.bodies_panel.body.options,
        session.condition,
        session.lineup.requested,
    )


def _raising(error: BaseException) -> Callable[..., Any]:
    def fail(*_: Any, **__: Any) -> Any:
        raise error

    return fail


def _patched(
    target: object, name: str, value: object, data: Callable[[], bytes]
) -> Callable[[pytest.MonkeyPatch], bytes]:
    """A case whose file is `data()`, opened while `target.name` is `value`."""

    def make(patch: pytest.MonkeyPatch) -> bytes:
        patch.setattr(target, name, value)
        return data()

    return make


OPEN_CASES: list[tuple[str, Callable[[pytest.MonkeyPatch], bytes], str]] = [
    ("not a zip", lambda _: b"junk, not an archive", "not a zip"),
    ("truncated", lambda _: _project()[:300], "not a zip"),
    ("corrupt project.json", lambda _: _spoiled_member(_project(), "project.json"), "damaged"),
    ("corrupt clip member", lambda _: _spoiled_member(_project(), "clips/0.npz"), "damaged"),
    ("encrypted clip member", lambda _: _spoiled_member(_project(), "clips/1.npz", encrypt=True), "encrypted"),
    ("encrypted project.json", lambda _: _spoiled_member(_project(), "project.json", encrypt=True), "encrypted"),
    ("over the size limit", _patched(project_file, "MAX_PROJECT_BYTES", 2000, _project), "unpacks to more than"),
    ("an estimated body with 0 keypoint frames", lambda _: _project(keypoint_frames=0), "frames ≥ 1"),
    ("noise seed 10**30", lambda _: _project(noise_seed=10**30), "'noise_seed' must be an integer"),
    (
        "a song over the upload limit",
        _patched(uploads, "MAX_UPLOAD_BYTES", 10, lambda: _project(song=b"OggS" + b"x" * 100)),
        "at most",
    ),
    ("a reader out of memory", _patched(projects, "read_project", _raising(MemoryError()), bytes), "MemoryError"),
    ("zlib error in a reader", _patched(projects, "read_project", _raising(zlib.error("bad")), bytes), "error"),
    (
        "the row's measures fail",
        _patched(session_module, "measure", _raising(RuntimeError("measuring failed")), _project),
        "RuntimeError",
    ),
]


@pytest.mark.parametrize(("case", "make", "message"), OPEN_CASES, ids=[c[0] for c in OPEN_CASES])
def test_a_project_that_cannot_open_leaves_the_tab_as_it_was(
    tab: Session, monkeypatch: pytest.MonkeyPatch, case: str, make: Callable[[pytest.MonkeyPatch], bytes], message: str
) -> None:
    shown: list[tuple[str, str]] = []
    monkeypatch.setattr(tab.tab, "notify", lambda title, body, **_: shown.append((title, body)))
    data = make(monkeypatch)
    before = _state(tab)
    tab.projects.open(data)
    assert len(shown) == 1 and shown[0][0] == "Cannot open the project" and message in shown[0][1], shown
    assert _state(tab) == before
    assert list(tab.tab.workdir.glob("*.ogg")) == []  # no song of a project that did not open stays behind


def test_the_project_of_these_cases_opens(tab: Session) -> None:
    """The cases above spoil this project one way each; unspoiled, it opens whole."""
    tab.projects.open(_project())
    assert [body.shape.gender for body in tab.lineup.bodies] == ["female", "male", "female"]
    assert tab.lineup.selected == tab.lineup.bodies[2].uid and tab.lineup.bodies[2].source_keypoints is not None
    assert tuple(rig.uid for rig in tab.viewport._rigs[:3]) == tuple(body.uid for body in tab.lineup.bodies)
    assert tab.tab.status.content == "Opened a project of 3 bodies."
    assert tab.conditions.seed.value == 11 and tab.condition is not None


def test_a_saved_project_is_named_after_what_its_row_was_made_from(
    tab: Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    sent: list[str] = []
    monkeypatch.setattr(tab.tab.client, "send_file_download", lambda name, data, **_: sent.append(name))
    tab.projects.open(_project())
    tab.projects.save()
    deadline = time.monotonic() + 30
    while not sent and time.monotonic() < deadline:
        time.sleep(0.05)
    assert sent == ["comparison_project.odoriko"]  # two bodies waved, one was estimated
    tab.row_edits.edit("Remove")  # the estimated one (selected) goes
    sent.clear()
    tab.projects.save()
    while not sent and time.monotonic() < deadline + 30:
        time.sleep(0.05)
    assert sent == ["a_person_waves_project.odoriko"]
    assert tab.tab.status.content.startswith(r"Saved the project as a\_person\_waves\_project\.odoriko")
