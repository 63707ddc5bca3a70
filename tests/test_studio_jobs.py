"""The studio's job queue: newest job per key wins, stale results are never delivered, errors reach
their owner, and the worker survives everything."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from studio.server.jobs import Cancelled, Debouncer, JobContext, JobQueue

WAIT_S = 5.0


@pytest.fixture()
def queue() -> Iterator[JobQueue]:
    jobs = JobQueue()
    yield jobs
    jobs.close()


class Gate:
    """A job that blocks until released, to hold the worker while the test queues more."""

    def __init__(self) -> None:
        self.started = threading.Event()
        self.release = threading.Event()

    def __call__(self, context: JobContext) -> str:
        self.started.set()
        assert self.release.wait(WAIT_S)
        return "gate"


def record(into: list[object]):  # noqa: ANN201 - a callback
    return lambda value: into.append(value)


def test_jobs_run_in_order_and_deliver(queue: JobQueue) -> None:
    delivered: list[object] = []
    jobs = [
        queue.submit(key, lambda _, k=key: k * 10, on_done=record(delivered), on_error=record(delivered))
        for key in (1, 2, 3)
    ]
    assert all(job.wait(WAIT_S) for job in jobs)
    assert delivered == [10, 20, 30]


def test_newest_pending_job_replaces_older(queue: JobQueue) -> None:
    gate = Gate()
    delivered: list[object] = []
    ran: list[int] = []
    queue.submit("hold", gate, on_done=record(delivered), on_error=record(delivered))
    assert gate.started.wait(WAIT_S)

    def work(version: int):  # noqa: ANN202
        def run(_: JobContext) -> int:
            ran.append(version)
            return version

        return run

    old = queue.submit("body", work(1), on_done=record(delivered), on_error=record(delivered))
    new = queue.submit("body", work(2), on_done=record(delivered), on_error=record(delivered))
    assert old.stale and old.wait(0)  # dropped at once, never run
    gate.release.set()
    assert new.wait(WAIT_S)
    assert ran == [2] and delivered == ["gate", 2]


def test_running_job_replaced_is_discarded(queue: JobQueue) -> None:
    """A stale running job's result is dropped even though it finishes after the newer one was queued."""
    gate = Gate()
    delivered: list[object] = []
    running = queue.submit("body", gate, on_done=record(delivered), on_error=record(delivered))
    assert gate.started.wait(WAIT_S)
    newer = queue.submit("body", lambda _: "newer", on_done=record(delivered), on_error=record(delivered))
    assert running.stale and not newer.stale
    gate.release.set()
    assert newer.wait(WAIT_S)
    assert delivered == ["newer"]


def test_progress_cancels_a_replaced_job(queue: JobQueue) -> None:
    """A windowed generation stops at its next progress report once replaced."""
    started, replaced = threading.Event(), threading.Event()
    reports: list[float] = []
    finished: list[str] = []

    def long_job(context: JobContext) -> str:
        context.progress(0.25)
        started.set()
        assert replaced.wait(WAIT_S)
        try:
            context.progress(0.5)
        except Cancelled:
            finished.append("cancelled")
            raise
        finished.append("ran on")
        return "old"

    delivered: list[object] = []
    errors: list[BaseException] = []
    old = queue.submit(
        "motion", long_job, on_done=record(delivered), on_error=errors.append, on_progress=reports.append
    )
    assert started.wait(WAIT_S)
    new = queue.submit("motion", lambda _: "new", on_done=record(delivered), on_error=errors.append)
    replaced.set()
    assert old.wait(WAIT_S) and new.wait(WAIT_S)
    assert finished == ["cancelled"] and reports == [0.25]
    assert delivered == ["new"] and errors == []


def test_errors_reach_their_owner_and_the_worker_survives(queue: JobQueue) -> None:
    errors: list[BaseException] = []
    delivered: list[object] = []

    def broken(_: JobContext) -> None:
        raise ValueError("the prompt is empty")

    queue.submit("a", broken, on_done=record(delivered), on_error=errors.append).wait(WAIT_S)
    queue.submit("b", lambda _: "after", on_done=record(delivered), on_error=errors.append).wait(WAIT_S)
    assert [str(error) for error in errors] == ["the prompt is empty"] and delivered == ["after"]


def test_stale_errors_are_not_reported(queue: JobQueue) -> None:
    started, gate = threading.Event(), threading.Event()
    errors: list[BaseException] = []

    def failing(_: JobContext) -> None:
        started.set()
        assert gate.wait(WAIT_S)
        raise RuntimeError("old failure")

    old = queue.submit("k", failing, on_done=lambda _: None, on_error=errors.append)
    assert started.wait(WAIT_S)
    new = queue.submit("k", lambda _: None, on_done=lambda _: None, on_error=errors.append)
    gate.set()
    assert old.wait(WAIT_S) and new.wait(WAIT_S)
    assert errors == []


def test_a_failing_callback_does_not_stop_the_queue(queue: JobQueue) -> None:
    def explode(_: object) -> None:
        raise RuntimeError("tab closed")

    delivered: list[object] = []
    queue.submit("a", lambda _: 1, on_done=explode, on_error=explode).wait(WAIT_S)
    assert queue.submit("b", lambda _: 2, on_done=record(delivered), on_error=record(delivered)).wait(WAIT_S)
    assert delivered == [2]


def test_settled_is_called_once_however_a_job_ends(queue: JobQueue) -> None:
    gate = Gate()
    settled: list[str] = []

    def submit(key: str, work, name: str):  # noqa: ANN001, ANN202
        return queue.submit(
            key, work, on_done=lambda _: None, on_error=lambda _: None, on_settled=lambda: settled.append(name)
        )

    submit("hold", gate, "delivered")
    assert gate.started.wait(WAIT_S)
    submit("x", lambda _: None, "dropped")
    submit("x", lambda _: 1 / 0, "failed")
    cancelled = submit("y", lambda _: None, "cancelled")
    queue.cancel(lambda key: key == "y")
    gate.release.set()
    assert queue.submit("z", lambda _: None, on_done=lambda _: None, on_error=lambda _: None).wait(WAIT_S)
    assert cancelled.stale
    assert sorted(settled) == ["cancelled", "delivered", "dropped", "failed"]


def test_jobs_ahead_counts_the_queue(queue: JobQueue) -> None:
    gate = Gate()
    queue.submit("hold", gate, on_done=lambda _: None, on_error=lambda _: None)
    assert gate.started.wait(WAIT_S)
    queue.submit("a", lambda _: None, on_done=lambda _: None, on_error=lambda _: None)
    queue.submit("b", lambda _: None, on_done=lambda _: None, on_error=lambda _: None)
    assert queue.jobs_ahead("hold") == 0 and queue.jobs_ahead("a") == 1 and queue.jobs_ahead("b") == 2
    gate.release.set()


def test_owners_take_turns(queue: JobQueue) -> None:
    """A tab that queues five jobs delays another tab's job by one of its own, not by all five."""
    gate = Gate()
    ran: list[str] = []
    queue.submit("hold", gate, owner="busy", on_done=lambda _: None, on_error=lambda _: None)
    assert gate.started.wait(WAIT_S)
    busy = [
        queue.submit(
            f"busy-{i}",
            lambda _, i=i: ran.append(f"busy-{i}"),
            owner="busy",
            on_done=lambda _: None,
            on_error=lambda _: None,
        )
        for i in range(5)
    ]
    other = queue.submit(
        "other", lambda _: ran.append("other"), owner="other", on_done=lambda _: None, on_error=lambda _: None
    )
    assert queue.jobs_ahead("other") == 2 and queue.jobs_ahead("busy-4") == 6
    gate.release.set()
    assert other.wait(WAIT_S) and all(job.wait(WAIT_S) for job in busy)
    assert ran == ["busy-0", "other", "busy-1", "busy-2", "busy-3", "busy-4"]


def test_close_drops_pending_jobs() -> None:
    queue = JobQueue()
    gate = Gate()
    ran: list[str] = []
    queue.submit("hold", gate, on_done=lambda _: None, on_error=lambda _: None)
    assert gate.started.wait(WAIT_S)
    pending = queue.submit("later", lambda _: ran.append("later"), on_done=lambda _: None, on_error=lambda _: None)
    queue.close(timeout=0)  # closes while the gate still holds the worker
    gate.release.set()
    assert pending.wait(WAIT_S) and pending.stale and ran == []
    with pytest.raises(RuntimeError, match="closed"):
        queue.submit("again", lambda _: None, on_done=lambda _: None, on_error=lambda _: None)


def test_debouncer_fires_once_after_quiet() -> None:
    fired: list[float] = []
    debouncer = Debouncer(lambda: fired.append(time.monotonic()), delay_s=0.1)
    start = time.monotonic()
    for _ in range(5):
        debouncer.trigger()
        time.sleep(0.03)
    time.sleep(0.3)
    assert len(fired) == 1 and fired[0] - start >= 0.1 + 4 * 0.03
    debouncer.trigger()
    debouncer.cancel()
    time.sleep(0.2)
    assert len(fired) == 1


def test_bundled_songs_are_read_while_the_worker_is_busy(monkeypatch: pytest.MonkeyPatch) -> None:
    """The songs are read at launch beside the model's queue, not in it: with the worker held by the text
    encoder's load, the first song still becomes ready."""
    from studio_clients import free_port

    from odoriko_core.pipeline import Odoriko
    from studio.panels.condition_panel import demo_tracks
    from studio.server.app import Studio

    loading = threading.Event()
    monkeypatch.setattr(Odoriko, "text_encoder", property(lambda _: loading.wait(60.0)))
    running = Studio(Odoriko.untrained(), untrained=True, port=free_port())
    try:
        first = next(iter(demo_tracks().values()))
        deadline = time.monotonic() + 60.0
        while running.tracks.get(first) is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert running.tracks.get(first) is not None, "the first song waited behind the worker"
        assert not loading.is_set()
    finally:
        loading.set()
        running.stop()


class Steps:
    """A long job of many short steps that holds nothing between them (an export, frame by frame)."""

    def __init__(self, steps: int = 400, step_s: float = 0.01) -> None:
        self.steps, self.step_s = steps, step_s
        self.started = threading.Event()
        self.done_steps = 0

    def __call__(self, context: JobContext) -> str:
        self.started.set()
        for index in range(self.steps):
            time.sleep(self.step_s)
            self.done_steps = index + 1
            context.step(self.done_steps / self.steps)
        return "long"


def test_another_tabs_job_runs_within_a_long_jobs_step(queue: JobQueue) -> None:
    """A 4 s job of one tab holds another tab's short job for one step, not until it ends; the long job
    then goes on and delivers."""
    long_job, delivered = Steps(), []
    job = queue.submit("video", long_job, owner="a", on_done=record(delivered), on_error=record(delivered))
    assert long_job.started.wait(WAIT_S)
    submitted = time.monotonic()
    short = queue.submit("edit", lambda _: time.monotonic(), owner="b", on_done=record(delivered), on_error=print)
    assert short.wait(WAIT_S)
    finished = delivered[0]
    assert isinstance(finished, float) and finished - submitted < 1.0, finished - submitted
    assert long_job.done_steps < long_job.steps  # it ran inside the long job, not after it
    assert job.wait(WAIT_S * 4) and delivered[1:] == ["long"]


def test_a_long_job_does_not_step_aside_for_its_own_tab_nor_inside_another_step(queue: JobQueue) -> None:
    """The owner's own later jobs keep their order behind it, and a job run inside a step does not run a
    third job inside its own steps."""
    ran: list[str] = []
    jobs = []
    outer = Steps(steps=100)
    jobs.append(queue.submit("video", outer, owner="a", on_done=lambda _: ran.append("video"), on_error=print))
    assert outer.started.wait(WAIT_S)
    then = queue.submit("a-next", lambda _: ran.append("a-next"), owner="a", on_done=lambda _: None, on_error=print)
    jobs.append(then)

    def inner(context: JobContext) -> None:
        jobs.append(queue.submit("c", lambda _: ran.append("c"), owner="c", on_done=lambda _: None, on_error=print))
        context.step(0.5)  # no nesting: "c" waits for its turn
        ran.append("b")

    jobs.append(queue.submit("b", inner, owner="b", on_done=lambda _: None, on_error=print))
    assert jobs[-1].wait(WAIT_S)
    assert all(job.wait(WAIT_S) for job in jobs)
    assert ran.index("b") < ran.index("video") < ran.index("a-next")
    assert ran.index("b") < ran.index("c")


def test_cancel_stops_a_stepping_job_at_its_next_step(queue: JobQueue) -> None:
    long_job, delivered = Steps(steps=1000), []
    job = queue.submit(("export", 1), long_job, owner=1, on_done=record(delivered), on_error=record(delivered))
    assert long_job.started.wait(WAIT_S)
    cancelled = time.monotonic()
    queue.cancel(lambda key: key == ("export", 1))
    assert job.wait(1.0) and time.monotonic() - cancelled < 1.0
    assert delivered == [] and long_job.done_steps < long_job.steps
