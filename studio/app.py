"""The studio's entry point: flags, the one shared model and job queue, and a `Session` per browser tab."""

from __future__ import annotations

import argparse
import logging
import shutil
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import viser

from odoriko_core.checkpoint import CheckpointError
from odoriko_core.pipeline import Odoriko
from studio.jobs import JobQueue
from studio.scene import camera_pose
from studio.session import Session

logger = logging.getLogger(__name__)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="launch_studio.py",
        description="Odoriko Studio: shape-aware motion in the browser. Each browser tab is its own session; "
        "all tabs share one model through one job queue.",
    )
    parser.add_argument("--checkpoint", type=Path, default=None, metavar="DIR",
                        help="checkpoint directory (config.json, model.safetensors, statistics); default: the "
                        "demo checkpoint in assets/checkpoints/demo, or an untrained model if it is missing")
    parser.add_argument("--smpl-dir", type=Path, default=None, metavar="DIR",
                        help="folder with real SMPL model files (SMPL_FEMALE/MALE/NEUTRAL .pkl or .npz); "
                        "default: $ODORIKO_SMPL_DIR, else the bundled body in assets/body")
    parser.add_argument("--host", default="127.0.0.1",
                        help="interface to listen on (default: 127.0.0.1, this machine only; 0.0.0.0 exposes the "
                        "studio to the network)")
    parser.add_argument("--port", type=int, default=8080, help="port to listen on (default: 8080)")
    return parser


def load_model(checkpoint: Path | None, *, smpl_dir: Path | None) -> tuple[Odoriko, bool]:
    """The named checkpoint, else the demo one; an untrained model (flagged True) when no demo exists.

    A named checkpoint that fails to load is an error: the user asked for it.
    """
    if checkpoint is not None:
        return Odoriko.from_pretrained(checkpoint, smpl_dir=smpl_dir), False
    try:
        return Odoriko.from_pretrained(smpl_dir=smpl_dir), False
    except CheckpointError as error:
        logger.warning("%s: starting with an untrained model", error)
        return Odoriko.untrained(smpl_dir=smpl_dir), True


class Studio:
    """A running studio: the viser server, the model, the job queue and the live sessions by client id."""

    def __init__(self, model: Odoriko, *, untrained: bool, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.model = model
        self.untrained = untrained
        self.jobs = JobQueue()
        self.sessions: dict[int, Session] = {}
        self._workdir = Path(tempfile.mkdtemp(prefix="odoriko-studio-"))
        self.server = viser.ViserServer(host=host, port=port, label="Odoriko Studio", verbose=False)
        self.server.scene.set_up_direction("+z")
        self.server.gui.configure_theme(control_width="large", show_share_button=False,
                                        brand_color=(86, 148, 220))
        position, look_at = camera_pose(1)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._warm_up()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def _connect(self, client: viser.ClientHandle) -> None:
        workdir = self._workdir / str(client.client_id)
        workdir.mkdir(parents=True, exist_ok=True)
        self.sessions[client.client_id] = Session(client, model=self.model, jobs=self.jobs,
                                                  untrained=self.untrained, workdir=workdir)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def _warm_up(self) -> None:
        """Load the text encoder on the worker now (a few seconds), not on the first Generate."""
        self.jobs.submit("warm-up", lambda _: self.model.text_encoder, on_done=lambda _: None,
                         on_error=lambda error: logger.warning("text encoder unavailable: %s", error))

    def stop(self) -> None:
        for session in list(self.sessions.values()):
            session.close()
        self.jobs.close()
        self.server.stop()
        shutil.rmtree(self._workdir, ignore_errors=True)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)  # one line per tab opened or closed
    started = time.monotonic()
    model, untrained = load_model(args.checkpoint, smpl_dir=args.smpl_dir)
    studio = Studio(model, untrained=untrained, host=args.host, port=args.port)
    note = " (untrained model: motions are noise until the demo checkpoint ships)" if untrained else ""
    print(f"Odoriko Studio at {studio.url} (model loaded in {time.monotonic() - started:.1f} s){note}", flush=True)
    try:
        studio.server.sleep_forever()
    except KeyboardInterrupt:
        studio.stop()
    return 0
