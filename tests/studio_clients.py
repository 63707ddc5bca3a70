"""Ways to open a real studio's tab without a browser, and the text condition it generates under, shared by the
studio tests, benchmarks/bench_studio and the probes."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import msgspec
import viser
from viser._messages import CommandTriggerMessage, GuiUpdateMessage, ViewerCameraMessage
from websockets.sync.client import ClientConnection, connect

from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_MIN_TIMESTEP, GENERATION_SHAPE_GUIDANCE
from studio.panels.condition_panel import ConditionSpec
from studio.server.app import Studio
from studio.session import Session

WAIT_S = 60.0
_SOCKETS: dict[int, ClientConnection] = {}
"""The bare client's socket of each open bare tab, by the session object's id (client ids start at 0 in
every studio, so two studios' tabs share keys)."""


def text_spec(text: str, *, num_frames: int, steps: int) -> ConditionSpec:
    """A text condition as the studio's panel would send it: UniPC, guidance 2.5 from the pipeline's
    timestep, no smoothing, feet on the floor, seed 3, one noise for all bodies."""
    return ConditionSpec(
        mode="text",
        text=text,
        music=None,
        num_frames=num_frames,
        steps=steps,
        guidance=2.5,
        guidance_min_timestep=GENERATION_GUIDANCE_MIN_TIMESTEP,
        shape_guidance=GENERATION_SHAPE_GUIDANCE,
        smoothing=0.0,
        raw=False,
        sampler="unipc",
        seed=3,
        lock_noise=True,
    )


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def untrained_studio() -> Iterator[Studio]:
    """A studio on an untrained model and a free port, stopped on the way out."""
    from odoriko_core.pipeline import Odoriko

    studio = Studio(Odoriko.untrained(), untrained=True, port=free_port())
    try:
        yield studio
    finally:
        studio.stop()


@contextlib.contextmanager
def bare_tab(studio: Studio) -> Iterator[Session]:
    """A tab opened by a bare WebSocket client that reads and drops what the server sends, as a browser
    would read it: the server's whole per-tab cost (bodies, meshes, messages) without a browser's
    software WebGL. The session is the studio's own, driven from the server side."""
    port = studio.server.get_port()
    before = set(studio.sessions)
    client = connect(
        f"ws://127.0.0.1:{port}",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        origin=f"http://127.0.0.1:{port}",
        max_size=None,
    )
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set():
            try:
                client.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return

    threading.Thread(target=drain, daemon=True).start()
    camera = ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.0, -4.0, 1.0),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=800,
        image_width=1280,
        look_at=(0.0, 0.0, 1.0),
        up_direction=(0.0, 0.0, 1.0),
    )
    client.send(msgspec.msgpack.encode(camera.as_serializable_dict()))  # viser's "this tab is live"
    deadline = time.monotonic() + WAIT_S
    while not set(studio.sessions) - before and time.monotonic() < deadline:
        time.sleep(0.05)
    opened = set(studio.sessions) - before
    if len(opened) != 1:
        stop.set()
        client.close()
        raise TimeoutError(f"the bare client's tab did not open within {WAIT_S:.0f} s")
    session = studio.sessions[opened.pop()]
    _SOCKETS[id(session)] = client
    try:
        yield session
    finally:
        _SOCKETS.pop(id(session), None)
        stop.set()
        client.close()


def send_value(session: Session, control: Any, value: object) -> None:
    """Send `control` a value over the bare tab's socket, as a hand-made browser message would: the
    server's own casting and callbacks run, in viser's callback threads (wait for their effect)."""
    message = GuiUpdateMessage(control._impl.uuid, {"value": value})
    _SOCKETS[id(session)].send(msgspec.msgpack.encode(message.as_serializable_dict()))


def trigger_command(session: Session, command: Any) -> None:
    """Press a command's hotkey over the bare tab's socket, as the page does (its callback runs in viser's
    callback threads: wait for its effect)."""
    message = CommandTriggerMessage(command._impl.uuid)
    _SOCKETS[id(session)].send(msgspec.msgpack.encode(message.as_serializable_dict()))
