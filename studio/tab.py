"""What every part of one browser tab shares: its client, its slice of the job queue, one lock, the status
line and the progress bar.

Three kinds of thread touch a tab (viser's callback pool, the job worker, the playback clock), so every
change to its state happens under `lock`. Jobs are keyed by `(kind, tab key, ...)` tuples, which is how a
tab cancels its own jobs and no one else's.
"""

from __future__ import annotations

import functools
import logging
import threading
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import ParamSpec, TypeVar

import viser

from odoriko_core.conditions.base import ConditionInputError
from studio.server.jobs import JobContext, JobQueue
from studio.server.markup import literal
from studio.server.uploads import save_upload

logger = logging.getLogger(__name__)
T = TypeVar("T")
P = ParamSpec("P")


class Tab:
    """A tab's shared services. It adds the status line and the progress bar to the panel when made."""

    def __init__(self, client: viser.ClientHandle, *, jobs: JobQueue, workdir: Path) -> None:
        self.client = client
        self.jobs = jobs
        self.workdir = workdir
        self.lock = threading.RLock()
        self.closed = False
        self._pending = 0
        self.status = client.gui.add_markdown("Ready. Type a prompt and press **Generate**.")
        # The bar and Cancel stay in place when idle (empty, disabled): appearing, they pushed the panel down.
        self.progress = client.gui.add_progress_bar(0.0, animated=False)
        self.cancel_button = client.gui.add_button(
            "Cancel",
            icon=viser.Icon.PLAYER_STOP,
            color="red",
            disabled=True,
            hint="Stop this tab's running and queued jobs; the bodies keep the motion they show",
        )
        self.cancel_button.on_click(lambda _: self.cancel_all())

    @property
    def key(self) -> int:
        return self.client.client_id

    def job_key(self, kind: str, *parts: Hashable) -> tuple[Hashable, ...]:
        """The key of this tab's job of `kind` ("motion", "body", "draft", ...), `parts` naming which one."""
        return (kind, self.key, *parts)

    def owns(self, key: Hashable, *kinds: str) -> bool:
        """Whether a job key is this tab's (and, with `kinds`, of one of those kinds)."""
        return isinstance(key, tuple) and len(key) > 1 and key[1] == self.key and (not kinds or key[0] in kinds)

    def submit(
        self,
        key: Hashable,
        work: Callable[[JobContext], T],
        done: Callable[[T], None],
        label: str,
        *,
        on_settled: Callable[[], None] | None = None,
    ) -> None:
        """Queue a job with this tab's progress bar and error reporting wired in. `on_settled` runs once the
        job is over, however it ended: delivered, failed, cancelled or replaced."""
        with self.lock:
            self._pending += 1

        def start() -> None:
            self.set_status(f"Working: {literal(label)}…")
            self.progress.value = 0.0
            self.progress.animated = True
            self.cancel_button.disabled = False

        def settled() -> None:
            with self.lock:
                self._pending -= 1
                idle = self._pending == 0
            if idle:
                self.progress.value, self.progress.animated = 0.0, False
                self.cancel_button.disabled = True
            if on_settled is not None:
                on_settled()

        self.jobs.submit(
            key,
            work,
            owner=self.key,
            on_done=done,
            on_error=self.report,
            on_start=start,
            on_progress=lambda fraction: setattr(self.progress, "value", 100.0 * fraction),
            on_settled=settled,
        )
        ahead = self.jobs.jobs_ahead(key)
        if ahead:
            self.set_status(f"Queued: {literal(label)} ({ahead} job(s) ahead).")

    def cancel_all(self) -> None:
        """Cancel: queued jobs are dropped, a running one stops at its next denoising step."""
        self.jobs.cancel(lambda key: self.owns(key))
        self.set_status("Cancelled. The bodies keep the motion they show.")

    def report(self, error: BaseException) -> None:
        if isinstance(error, ConditionInputError):  # written for users: shown verbatim
            self.notify("Check the input", str(error))
        elif isinstance(error, ValueError):
            self.notify("Cannot do that", str(error))
        else:
            logger.error("job failed", exc_info=error)
            self.notify("Something went wrong", f"{type(error).__name__}: {error}. The server log has details.")
        self.set_status("The last request failed; see the message.")

    def guarded(self, action: Callable[P, None]) -> Callable[P, None]:
        """`action` as a control's handler: an error no check foresaw is one message in this tab (and the
        trace in the server log), not a traceback in viser's thread pool and a tab that says nothing."""

        @functools.wraps(action)
        def run(*args: P.args, **kwargs: P.kwargs) -> None:
            try:
                action(*args, **kwargs)
            except Exception as error:
                self.report(error)

        return run

    def refuse(self, message: str) -> None:
        """A value arrived that no control could have sent (only a hand-made socket message can): one
        message, and the tab stays as it was."""
        self.notify("Value refused", message)

    def notify(self, title: str, body: str, *, color: str = "red") -> None:
        self.client.add_notification(title, body, color=color, auto_close_seconds=12.0)  # type: ignore[arg-type]

    def set_status(self, text: str) -> None:
        """Show `text` (markdown: a user's string in it must go through `literal`)."""
        self.status.content = text

    def keep_upload(self, name: str, content: bytes) -> Path | None:
        """The upload in this tab's folder, or None (and a message) when it cannot be kept."""
        try:
            return save_upload(self.workdir, name, content)
        except ConditionInputError as error:
            self.notify("Cannot keep the upload", str(error))
            return None
