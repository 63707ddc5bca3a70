"""Handlers that run one at a time, in the order their values arrived, each with the value it arrived with.

viser sets a control's value on its event loop in message order, but runs the handlers on a pool of 32
threads: two changes sent one after the other can be handled in either order, and a handler reads the
control's value when it runs, not when it arrived. Selecting a body loads its shape into the β controls;
a β typed right after the selection was overwritten by that load before its handler read it, and lost.
An `ArrivalOrder` takes the value on the event loop, as it arrives, and hands it to one worker thread.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import viser

__all__ = ["ArrivalOrder"]

logger = logging.getLogger(__name__)


class ArrivalOrder:
    """One tab's ordered handlers for a group of controls whose handlers depend on each other."""

    def __init__(self, *, name: str) -> None:
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)

    def on_update(self, control: Any, handler: Callable[[Any], None]) -> None:
        """Call `handler(value)` for each value the page sends `control`, in arrival order. The values the
        server sets itself are not the page's and do not call it."""

        async def arrived(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self._worker.submit(handler, control.value).add_done_callback(_log_failure)

        control.on_update(arrived)

    def close(self) -> None:
        """The tab went: what has not run yet never will."""
        self._worker.shutdown(wait=False, cancel_futures=True)


def _log_failure(done: Future[None]) -> None:
    if not done.cancelled() and done.exception() is not None:
        logger.error("a control's handler failed", exc_info=done.exception())
