"""The studio's entry point: flags, the one shared model and job queue, and a `Session` per browser tab."""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import viser

from odoriko_core.body import GENDERS
from odoriko_core.body.files import BodyModelFileError
from odoriko_core.pipeline import CheckpointError, Odoriko
from studio.panels.condition_panel import MAX_SECONDS, demo_tracks
from studio.projects import ClosedTab
from studio.server.guard import AccessPolicy, check_token, guarded_server, is_loopback, new_token
from studio.server.jobs import JobQueue
from studio.server.launch import StudioStartError
from studio.session import Session
from studio.stage.audio import TrackLibrary
from studio.stage.camera import camera_pose

logger = logging.getLogger(__name__)


def load_model(checkpoint: Path | None, *, smpl_dir: Path | None) -> tuple[Odoriko, bool]:
    """The named checkpoint, else the demo one; an untrained model (flagged True) when no demo exists.

    A named checkpoint that fails to load is an error: the user asked for it. Every gender's body is
    loaded here, so that a body folder missing one fails the launch with its message instead of leaving
    each tab's panel inert.
    """
    if checkpoint is not None:
        model, untrained = Odoriko.from_pretrained(checkpoint, smpl_dir=smpl_dir), False
    else:
        try:
            model, untrained = Odoriko.from_pretrained(smpl_dir=smpl_dir), False
        except CheckpointError as error:
            logger.warning("%s: starting with an untrained model", error)
            model, untrained = Odoriko.untrained(smpl_dir=smpl_dir), True
    for gender in GENDERS:
        model.body(gender)
    return model, untrained


class Studio:
    """A running studio: the viser server, the model, the job queue and the live sessions by client id.

    Only pages of the studio's own origin may connect (`studio.server.guard`); with `token`, only those opened
    through `url`, which carries it. `port` 0 picks a free port; any other port must be free. `shadows` is
    every new tab's first View setting.
    """

    def __init__(
        self,
        model: Odoriko,
        *,
        untrained: bool,
        host: str = "127.0.0.1",
        port: int = 8080,
        token: str | None = None,
        shadows: bool = False,
    ) -> None:
        self.model = model
        self.shadows = shadows
        self.untrained = untrained
        self.token = None if token is None else check_token(token)
        self.jobs = JobQueue()
        self.sessions: dict[int, Session] = {}
        self.tracks = TrackLibrary()
        self.closed_tab: ClosedTab | None = None
        """The project of the tab that closed last (with a motion), offered to the next tab to restore."""
        with guarded_server(AccessPolicy(loopback=is_loopback(host), token=token)):
            self.server = viser.ViserServer(host=host, port=port, label="Odoriko Studio", verbose=False)
        if port != 0 and self.server.get_port() != port:  # viser moves on to the next free port by itself
            self.server.stop()
            self.jobs.close()
            raise StudioStartError(f"port {port} is already in use: stop what holds it, or pass another --port")
        self._workdir = Path(tempfile.mkdtemp(prefix="odoriko-studio-"))
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", show_share_button=False, brand_color=(86, 148, 220))
        position, look_at = camera_pose(1)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._stopping = threading.Event()
        self._warm_up()

    @property
    def url(self) -> str:
        """The address to open; with a token, the link that carries it."""
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "::") else host
        if ":" in host:  # an IPv6 address goes in brackets in a URL
            host = f"[{host}]"
        base = f"http://{host}:{self.server.get_port()}"
        return f"{base}/?token={self.token}" if self.token else base

    def _connect(self, client: viser.ClientHandle) -> None:
        workdir = self._workdir / str(client.client_id)
        workdir.mkdir(parents=True, exist_ok=True)
        self.sessions[client.client_id] = Session(
            client,
            model=self.model,
            jobs=self.jobs,
            untrained=self.untrained,
            workdir=workdir,
            tracks=self.tracks,
            closed_tab=self.closed_tab,
            shadows=self.shadows,
        )

    def _disconnect(self, client: viser.ClientHandle) -> None:
        session = self.sessions.pop(client.client_id, None)
        if session is not None:
            try:  # kept for the next tab to offer back: a reload then restores
                self.closed_tab = session.projects.closed_tab() or self.closed_tab
            except Exception:  # a project that cannot be written must not keep the tab from closing
                logger.exception("could not keep the closed tab's project")
            session.close()

    def _warm_up(self) -> None:
        """Now rather than on a first click: load the text encoder on the worker (a few seconds), and read the
        bundled songs' beats and samples on a thread of their own, so that neither waits for the other and
        no tab's first job waits behind a song."""
        self.jobs.submit(
            "warm-up",
            lambda _: self.model.text_encoder,
            on_done=lambda _: None,
            on_error=lambda error: logger.warning("text encoder unavailable: %s", error),
        )

        def read_tracks() -> None:
            for path in demo_tracks().values():
                if self._stopping.is_set():
                    return
                try:
                    self.tracks.read(self.model, [path], max_seconds=MAX_SECONDS)
                except Exception as error:  # one unreadable song must not keep the others from the tabs
                    logger.warning("bundled track %s unreadable: %s", path.name, error)

        self._track_reader = threading.Thread(target=read_tracks, name="bundled-tracks", daemon=True)
        self._track_reader.start()

    def stop(self) -> None:
        # The song reader finishes the song it is in (seconds at most): a thread left inside librosa's
        # compiled kernels when the interpreter exits aborts the process.
        self._stopping.set()
        self._track_reader.join()
        for session in list(self.sessions.values()):
            session.close()
        self.jobs.close()
        self.server.stop()
        shutil.rmtree(self._workdir, ignore_errors=True)


def run(args: argparse.Namespace) -> int:
    """Load the model and serve until interrupted; `studio.server.launch.main` has checked the flags and the address."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)  # one line per tab opened or closed
    started = time.monotonic()
    token = (args.token or new_token()) if args.token is not None else None
    if token is None and not is_loopback(args.host):
        print(
            f"warning: {args.host} exposes the studio to the network with no access token; add --token", file=sys.stderr
        )
    try:
        model, untrained = load_model(args.checkpoint, smpl_dir=args.smpl_dir)
        studio = Studio(model, untrained=untrained, host=args.host, port=args.port, token=token, shadows=args.shadows)
    except (CheckpointError, BodyModelFileError, StudioStartError) as error:
        print(f"launch_studio.py: error: {error}", file=sys.stderr)
        return 2
    note = " (untrained model: motions are noise until the demo checkpoint ships)" if untrained else ""
    print(f"Odoriko Studio at {studio.url} (model loaded in {time.monotonic() - started:.1f} s){note}", flush=True)
    try:
        studio.server.sleep_forever()
    except KeyboardInterrupt:
        studio.stop()
    return 0
