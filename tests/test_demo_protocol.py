from pathlib import Path

import numpy as np
import pytest
from training_fixtures import TINY_MODEL

from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_MIN_TIMESTEP, GENERATION_SHAPE_GUIDANCE
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, run
from odoriko_core.evaluation.heldout import generate_for, heldout_samples
from odoriko_core.pipeline import GENERATION_SMOOTHING, Odoriko


@pytest.mark.slow  # about a minute: it generates held-out corpus clips and samples every task
def test_protocol_runs_end_to_end_on_a_tiny_model(tmp_path: Path) -> None:
    model = Odoriko.untrained(TINY_MODEL)
    config = ProtocolConfig(scan_limit=150, walks=2, jumps=1, dances=1, estimations=2, training_indices=50, steps=2)
    report = run(model, config=config, image_dir=tmp_path)
    for section in ("Prompts", "Shape awareness", "beat alignment", "Shape estimation"):
        assert section in report
    assert "| Odoriko estimator |" in report and list(tmp_path.glob("*.png"))
    assert "| HEA, female (m, mean) |" in report and "| jump height, male (m, mean) |" in report
    assert f"| generated, real music, smoothing {GENERATION_SMOOTHING:g} |" in report
    assert "| generated, shuffled music, raw output (smoothing 0) |" in report
    assert "Real minus shuffled music, dance by dance, raw output" in report


def test_protocolgenerate_fors_at_its_guidance_scale() -> None:
    model = Odoriko.untrained(TINY_MODEL)
    sample = next(s for s in heldout_samples(ProtocolConfig(scan_limit=100)) if s.task == "t2m")
    clips = {
        scale: generate_for(model, sample, [sample.clip.shape], ProtocolConfig(steps=2, guidance=scale))[0]
        for scale in (1.0, 2.5)
    }
    assert clips[1.0].metadata["guidance"] == "1" and clips[2.5].metadata["guidance"] == "2.5"
    assert not np.allclose(clips[1.0].body_pose, clips[2.5].body_pose)
    raw = generate_for(model, sample, [sample.clip.shape], ProtocolConfig(steps=2, guidance=2.5, smoothing=0.0))[0]
    assert clips[2.5].metadata["smoothing"] == f"{GENERATION_SMOOTHING:g}" and raw.metadata["smoothing"] == "0"
    assert not np.allclose(raw.body_pose, clips[2.5].body_pose)
    limited = generate_for(model, sample, [sample.clip.shape], ProtocolConfig(steps=2, guidance_min_timestep=50))[0]
    assert limited.metadata["guidance_min_timestep"] == "50" and clips[2.5].metadata["guidance_min_timestep"] == str(
        GENERATION_GUIDANCE_MIN_TIMESTEP
    )
    assert np.allclose(limited.body_pose, clips[1.0].body_pose)
    other = ProtocolConfig(steps=2, shape_guidance=not GENERATION_SHAPE_GUIDANCE)
    shape_guided = generate_for(model, sample, [sample.clip.shape], other)[0]
    assert shape_guided.metadata["shape_guidance"] == str(other.shape_guidance).lower()
    assert clips[2.5].metadata["shape_guidance"] == str(GENERATION_SHAPE_GUIDANCE).lower()
    assert not np.allclose(shape_guided.body_pose, clips[2.5].body_pose)


def test_protocols_generate_raw_when_asked() -> None:
    """`raw` reaches `Odoriko.generate` through the one set of sampling options both protocols share."""
    from odoriko_core.evaluation.results import ResultsConfig

    model = Odoriko.untrained(TINY_MODEL)
    sample = next(s for s in heldout_samples(ProtocolConfig(scan_limit=100)) if s.task == "t2m")
    (cleaned,) = generate_for(model, sample, [sample.clip.shape], ProtocolConfig(steps=2))
    (raw,) = generate_for(model, sample, [sample.clip.shape], ResultsConfig(steps=2, raw=True))
    assert cleaned.metadata["cleanup"] == "contacts" and raw.metadata["cleanup"] == "raw"
