from pathlib import Path

import pytest
from training_fixtures import TINY_MODEL

from odoriko_core.evaluation.demo_protocol import ProtocolConfig, run
from odoriko_core.pipeline import Odoriko


@pytest.mark.slow  # about a minute: it generates held-out corpus clips and samples every task
def test_protocol_runs_end_to_end_on_a_tiny_model(tmp_path: Path) -> None:
    model = Odoriko.untrained(TINY_MODEL)
    config = ProtocolConfig(scan_limit=150, walks=2, jumps=1, dances=1, estimations=2, training_indices=50, steps=2)
    report = run(model, config=config, image_dir=tmp_path)
    for section in ("Prompts", "Shape awareness", "beat alignment", "Shape estimation"):
        assert section in report
    assert "| Odoriko estimator |" in report and list(tmp_path.glob("*.png"))
    assert "| HEA, female (m, mean) |" in report and "| jump height, male (m, mean) |" in report
