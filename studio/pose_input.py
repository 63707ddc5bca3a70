"""The video or keypoints behind an estimate: the upload checked and unpacked, then the estimation job,
whose result the session adds to the row as a new body."""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.conditions.video import MISSING_DETECTOR_MESSAGE, video_estimation_available
from odoriko_core.pipeline import EstimationResult, Odoriko
from studio.panels.condition_panel import KEYPOINT_SUFFIXES, VIDEO_SUFFIXES, ConditionPanel
from studio.server.jobs import JobContext
from studio.server.markup import literal
from studio.server.uploads import unpack_openpose
from studio.tab import Tab


class PoseInput:
    """Keeps one pose upload at a time on disk and estimates shape and motion from it."""

    def __init__(
        self,
        tab: Tab,
        *,
        model: Odoriko,
        conditions: ConditionPanel,
        on_estimated: Callable[[EstimationResult, Path], None],
    ) -> None:
        self._tab = tab
        self._model = model
        self._conditions = conditions
        self._on_estimated = on_estimated

    def upload(self, name: str, content: bytes) -> None:
        path = self._tab.keep_upload(name, content)
        if path is None:
            return
        previous = self._conditions.pose_source
        if previous is not None and previous != path:
            if previous.is_dir():
                shutil.rmtree(previous, ignore_errors=True)
            else:
                previous.unlink(missing_ok=True)
        suffix = path.suffix.lower()
        if suffix in VIDEO_SUFFIXES and not video_estimation_available():  # say so now, not after Estimate
            path.unlink(missing_ok=True)
            self._tab.notify("Video estimation is not installed", MISSING_DETECTOR_MESSAGE)
            return
        if suffix == ".zip":
            try:
                path = unpack_openpose(path, cancelled=self._closed)
            except (zipfile.BadZipFile, ConditionInputError) as error:
                self._tab.notify("Cannot read the upload", str(error))
                return
        elif suffix not in (*KEYPOINT_SUFFIXES, *VIDEO_SUFFIXES):
            path.unlink(missing_ok=True)
            self._tab.notify(
                "Unsupported upload",
                f"{name} is neither a video ({', '.join(VIDEO_SUFFIXES)}) nor "
                "keypoints (.npy, .npz, or a .zip of OpenPose JSON files).",
            )
            return
        kind = "video" if suffix in VIDEO_SUFFIXES else "keypoints"
        self._conditions.set_pose_source(path, f"Ready to estimate from **{literal(name)}** ({kind}).")

    def estimate(self) -> None:
        source = self._conditions.pose_source
        if source is None:
            self._tab.notify("Nothing to estimate from", "Upload a video or a keypoint file first.", color="yellow")
            return
        inputs = {"video": source} if source.suffix.lower() in VIDEO_SUFFIXES else {"keypoints": source}
        try:
            seed, smoothing, raw = self._conditions.estimation_settings()
        except ConditionInputError as error:
            self._tab.notify("Cannot estimate yet", str(error), color="yellow")
            return

        def work(context: JobContext) -> EstimationResult:
            return self._model.estimate(**inputs, seed=seed, smoothing=smoothing, raw=raw, progress=context.step)

        self._tab.submit(
            ("estimate", self._tab.key),
            work,
            lambda result: self._on_estimated(result, source),
            f"Estimating shape and motion from {source.name}",
        )

    def _closed(self) -> bool:
        with self._tab.lock:
            return self._tab.closed
