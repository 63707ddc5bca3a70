"""Every numbered example runs to the end (with few denoising steps) and says what it made."""

from __future__ import annotations

import runpy
import socket
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


CASES = {
    "01_two_bodies_one_prompt.py": (["--steps", "2", "--seconds", "2"], "wrote"),
    "02_beta_sweep_stride.py": (["--steps", "2", "--bodies", "3", "--seconds", "3"], "stride_against_beta0.png"),
    "03_music_to_dance.py": (["--steps", "2", "--seconds", "3"], "motion beats"),
    "04_estimate_then_drive.py": (["--steps", "2"], "estimated shape"),
    "05_real_smpl_and_checkpoint.py": (["--steps", "2"], "generated 80 frames"),
    "06_embedded_studio.py": (["--seconds", "1"], "tab(s) open at the end"),
}


def test_every_example_is_listed() -> None:
    assert sorted(path.name for path in EXAMPLES.glob("[0-9][0-9]_*.py")) == sorted(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_example_runs(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """In this process, as `python examples/NAME` would run it (torch is imported once for all six)."""
    arguments, expected = CASES[name]
    if name.startswith(("01", "02")):
        arguments = [*arguments, "--out", str(tmp_path)]
    if name.startswith("06"):
        arguments = [*arguments, "--port", str(_free_port())]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [name, *arguments])
    runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    assert expected in capsys.readouterr().out
