"""One job queue for the whole server: the model runs on one worker thread, off viser's event loop.

Every job has a key (for example one session's motion, or one body of it). Submitting a job under a key
that already has one makes the older job stale: if it has not started it is dropped, and if it is running
its result is discarded and its next progress report raises `Cancelled`, so a long windowed generation
stops at the next window. A stale job's result is never delivered, so an older motion can never replace a
newer one; errors of current jobs are delivered to `on_error` instead of killing the worker.

Jobs have owners (a session each) and the owners take turns: the next job is the oldest of the owner after
the one that ran last, so a tab that queues many jobs delays another tab's next job by at most one of its
own. A long job reports its steps with `JobContext.step` (an export after each frame, a generation after
each denoising step), where the jobs other owners queued meanwhile run before it goes on, so one tab's
30 s video or six-body generation does not keep another tab's β edit waiting. Every job's cost is
bounded by the ranges its inputs are checked against: the controls' own (`studio.server.bounds`), then
`Odoriko.generate`'s.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

logger = logging.getLogger(__name__)

T = TypeVar("T")


class Cancelled(Exception):
    """Raised inside a job (by `JobContext.progress`) once a newer job has replaced it."""


@dataclass(eq=False)
class Job(Generic[T]):
    """A submitted unit of work; `stale` turns True when a newer job with the same key arrives."""

    key: Hashable
    owner: Hashable
    work: Callable[[JobContext], T]
    on_done: Callable[[T], None]
    on_error: Callable[[BaseException], None]
    on_progress: Callable[[float], None] | None = None
    on_start: Callable[[], None] | None = None
    on_settled: Callable[[], None] | None = None
    """Called exactly once however the job ends: delivered, failed, dropped or discarded."""
    _stale: threading.Event = field(default_factory=threading.Event, repr=False)
    _finished: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def stale(self) -> bool:
        return self._stale.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the job has been run, dropped or discarded; True unless the timeout passed."""
        return self._finished.wait(timeout)


@dataclass(frozen=True)
class JobContext:
    """What a running job may use: progress reports, which double as cancellation points."""

    job: Job[Any]
    queue: JobQueue | None = None

    def progress(self, fraction: float) -> None:
        """Report progress in [0, 1]; raises `Cancelled` when the job has been replaced."""
        if self.job.stale:
            raise Cancelled
        if self.job.on_progress is not None:
            self.job.on_progress(min(max(float(fraction), 0.0), 1.0))

    def step(self, fraction: float) -> None:
        """`progress`, then run the jobs other owners have queued since, here on the worker thread: for
        work that holds nothing between its steps but what those jobs may take again on this thread (the
        model's lock is re-entrant: a generation steps at each denoising step)."""
        self.progress(fraction)
        if self.queue is not None:
            self.queue.run_others(self.job)
            self.progress(fraction)  # cancelled while the others ran


class JobQueue:
    """Jobs run on one daemon thread, owners in turn and each owner's in order; newest job per key wins."""

    def __init__(self, *, name: str = "studio-jobs") -> None:
        self._pending: dict[Hashable, deque[Job[Any]]] = {}
        self._turns: deque[Hashable] = deque()  # owners with pending jobs, the next to run first
        self._latest: dict[Hashable, Job[Any]] = {}
        self._running: Job[Any] | None = None
        self._host: Job[Any] | None = None  # the long job whose step other owners' jobs are running in
        self._condition = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(
        self,
        key: Hashable,
        work: Callable[[JobContext], T],
        *,
        owner: Hashable = None,
        on_done: Callable[[T], None],
        on_error: Callable[[BaseException], None],
        on_progress: Callable[[float], None] | None = None,
        on_start: Callable[[], None] | None = None,
        on_settled: Callable[[], None] | None = None,
    ) -> Job[T]:
        """Queue `work` for `owner`; it replaces (makes stale) any earlier job with the same key."""
        job = Job(
            key=key,
            owner=owner,
            work=work,
            on_done=on_done,
            on_error=on_error,
            on_progress=on_progress,
            on_start=on_start,
            on_settled=on_settled,
        )
        with self._condition:
            if self._closed:
                raise RuntimeError("the job queue is closed")
            dropped = self._retire(key)
            self._latest[key] = job
            if owner not in self._pending:
                self._pending[owner] = deque()
                self._turns.append(owner)
            self._pending[owner].append(job)
            self._condition.notify()
        _settle(dropped)
        return job

    def cancel(self, predicate: Callable[[Hashable], bool]) -> None:
        """Make every job whose key matches stale (a closed session's jobs, say)."""
        with self._condition:
            dropped = [self._retire(key) for key in [key for key in self._latest if predicate(key)]]
        for job in dropped:
            _settle(job)

    def jobs_ahead(self, key: Hashable) -> int:
        """How many jobs will run before the current job of `key` starts (0 when it is running)."""
        with self._condition:
            job = self._latest.get(key)
            if job is None or job is self._running or job is self._host:
                return 0
            queues = {owner: list(jobs) for owner, jobs in self._pending.items()}
            turns, ahead = deque(self._turns), 0
            while turns:  # replay the turns until this job would start
                owner = turns.popleft()
                if queues[owner].pop(0) is job:
                    break
                ahead += 1
                if queues[owner]:
                    turns.append(owner)
            return ahead + (self._running is not None)

    def close(self, *, timeout: float | None = 5.0) -> None:
        """Stop accepting jobs, drop the pending ones and wait for the running one to end."""
        with self._condition:
            self._closed = True
            dropped = [self._retire(key) for key in list(self._latest)]
            self._condition.notify_all()
        for job in dropped:
            _settle(job)
        self._thread.join(timeout)

    def _retire(self, key: Hashable) -> Job[Any] | None:
        """Mark the current job of `key` stale. A pending one leaves the queue and is returned, for the
        caller to settle once it has released the lock; a running one settles when it returns."""
        previous = self._latest.pop(key, None)
        if previous is None:
            return None
        previous._stale.set()
        if previous is self._running or previous is self._host:
            return None
        queue = self._pending[previous.owner]
        queue.remove(previous)
        if not queue:
            del self._pending[previous.owner]
            self._turns.remove(previous.owner)
        return previous

    def run_others(self, host: Job[Any]) -> None:
        """On the worker, inside `host`'s step: run every job queued by other owners, each in full, then
        hand back to `host`. Jobs run this way do not step in turn (no nesting)."""
        if self._host is not None or threading.current_thread() is not self._thread:
            return
        with self._condition:
            self._host = host
        try:
            while True:
                with self._condition:
                    owner = next((o for o in self._turns if o != host.owner), None)
                    if owner is None or self._closed:
                        return
                    job = self._take(owner)
                    self._running = job
                self._finish(job)
        finally:
            with self._condition:
                self._running, self._host = host, None

    def _take(self, owner: Hashable) -> Job[Any]:
        """The oldest pending job of `owner`, out of the queue; the owner's turn goes to the back."""
        job = self._pending[owner].popleft()
        self._turns.remove(owner)
        if self._pending[owner]:
            self._turns.append(owner)
        else:
            del self._pending[owner]
        return job

    def _finish(self, job: Job[Any]) -> None:
        try:
            self._run(job)
        finally:
            with self._condition:
                self._running = None
                if self._latest.get(job.key) is job:
                    del self._latest[job.key]
            _settle(job)

    def _loop(self) -> None:
        while True:
            with self._condition:
                while not self._pending and not self._closed:
                    self._condition.wait()
                if self._closed and not self._pending:
                    return
                job = self._take(self._turns[0])
                self._running = job
            self._finish(job)

    def _run(self, job: Job[Any]) -> None:
        try:
            if job.on_start is not None:
                job.on_start()
            result = job.work(JobContext(job, self))
        except Cancelled:
            return
        except Exception as error:  # the worker must survive any job; the error goes to its owner
            if not job.stale:
                _deliver(job.on_error, error)
            return
        if not job.stale:
            _deliver(job.on_done, result)


def _settle(job: Job[Any] | None) -> None:
    if job is None:
        return
    try:
        if job.on_settled is not None:
            job.on_settled()
    except Exception:
        logger.exception("a job's on_settled callback failed")
    finally:
        job._finished.set()


def _deliver(callback: Callable[[Any], None], value: Any) -> None:
    try:
        callback(value)
    except Exception:  # a broken callback (a tab closed mid-delivery) must not stop other sessions' jobs
        logger.exception("a job callback failed")


class Debouncer:
    """Call `action` once input has been quiet for `delay_s`: a slider drag sends many updates."""

    def __init__(self, action: Callable[[], None], *, delay_s: float = 0.25) -> None:
        self._action = action
        self._delay_s = delay_s
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    def trigger(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = threading.Timer(self._delay_s, self._action)
            self._timer.daemon = True
            self._timer.start()

    def cancel(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
