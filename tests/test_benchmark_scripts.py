"""Every script under benchmarks/ still imports, and every one with flags answers --help: the scripts
are run by hand, not by the suite, so a renamed function would otherwise break them unseen."""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((REPO / "benchmarks").rglob("*.py"))
RUN_BY_BLENDER = {REPO / "benchmarks" / "blender" / "render_rig.py"}  # imports bpy: Blender's own Python


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(REPO).with_suffix("").parts)


@pytest.mark.parametrize("path", [p for p in SCRIPTS if p not in RUN_BY_BLENDER], ids=_module_name)
def test_a_benchmark_script_imports_and_answers_help(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(REPO))
    module = importlib.import_module(_module_name(path))
    main = getattr(module, "main", None)
    if main is None or "argparse" not in path.read_text():
        return  # a helper module, or a script without flags (its main would run the benchmark)
    monkeypatch.setattr(sys, "argv", [path.name, "--help"])
    with pytest.raises(SystemExit) as exited:
        main(["--help"]) if inspect.signature(main).parameters else main()
    assert exited.value.code in (0, None)
