"""How much CPU the hypervisor took from this machine while a benchmark ran.

On a shared virtual machine the host can "steal" cycles: a timing taken while it did is slower than the
code. Every benchmark that prints wall times here prints this share beside them (from `/proc/stat`'s
steal column, over all CPUs), so a reader can tell a slow run from slow code.
"""

from __future__ import annotations

from pathlib import Path


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies since boot, over all CPUs; (0, 0) where /proc/stat is not there."""
    stat = Path("/proc/stat")
    if not stat.is_file():
        return 0, 0
    fields = [int(value) for value in stat.read_text().splitlines()[0].split()[1:]]
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


class StealMeter:
    """Started at construction; `share()` is the stolen fraction of CPU time since then."""

    def __init__(self) -> None:
        self._steal, self._total = cpu_times()

    def share(self) -> float:
        steal, total = cpu_times()
        return (steal - self._steal) / max(total - self._total, 1)
