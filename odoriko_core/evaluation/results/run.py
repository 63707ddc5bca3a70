"""`run_protocol`: every section in order, timed, as markdown and as the dictionary of results.json."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any

from odoriko_core.evaluation.evaluators import EvaluatorSet, TextMotionEmbedder
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results.heldout import HeldOut, ResultsConfig, collect
from odoriko_core.evaluation.results.keypoints import estimation_table
from odoriko_core.evaluation.results.music import biomechanics, music_to_dance
from odoriko_core.evaluation.results.physical import PHYSICAL_TITLE, physical
from odoriko_core.evaluation.results.reader import SHAPE_ROWS, Reader
from odoriko_core.evaluation.results.rules import SHAPE_RULES_TITLE, shape_rules
from odoriko_core.evaluation.results.text import per_family, samplers, text_to_motion
from odoriko_core.evaluation.shape_rules import COMPARISONS
from odoriko_core.pipeline import Odoriko


def _evaluator_lines(evaluators: EvaluatorSet) -> tuple[list[str], dict[str, Any]]:
    real = evaluators.metadata.get("heldout_real", {})
    lines = [
        "Each evaluator on the corpus's held-out *real* clips (`odoriko train-evaluators`); an evaluator that "
        "cannot read real clips cannot judge generated ones.",
        "",
        "| evaluator | held-out real score |",
        "|---|---:|",
    ]
    labels = {
        "gender_accuracy": "gender classifier, accuracy",
        "beta_bin_accuracy": "β-bin classifier, accuracy (10 bins)",
        "beta_mae": "β regressor, MAE",
        "beta_mae_of_zero": "β regressor baseline: always β = 0, MAE",
        "family_accuracy": "action-family classifier, accuracy (single-action clips)",
        "r_precision_other_families": "text–motion, R@1/2/3 (distractors of other families)",
        "r_precision_any": "text–motion, R@1/2/3 (any distractors)",
    }
    for key, label in labels.items():
        if key in real:
            value = real[key]
            text = " / ".join(f"{v:.3f}" for v in value) if isinstance(value, list) else f"{value:.3f}"
            lines.append(f"| {label} | {text} |")
    return lines, real


def run_protocol(
    model: Odoriko,
    evaluators: EvaluatorSet,
    *,
    config: ResultsConfig,
    skeleton: ReferenceSkeleton,
    held: HeldOut | None = None,
    text_motion: TextMotionEmbedder | None = None,
    log: Callable[[str], None] = print,
) -> tuple[str, dict[str, Any]]:
    """The markdown report and the same numbers as a dictionary (results.json). `held` defaults to the
    corpus's held-out conditions (`collect`); pass `collect_datasets(...)` for a real benchmark. A
    section whose conditions are absent (no dances, no keypoints) is left out and says so. `text_motion`
    replaces the shipped text–motion evaluator in the text metrics (for example by Guo et al.'s)."""
    started = time.perf_counter()
    corpus = held is None
    held = collect(config) if held is None else held
    reader = Reader(model, evaluators, skeleton, text_motion=text_motion)
    sections: list[tuple[str, list[str]]] = []
    document: dict[str, Any] = {"config": dataclasses.asdict(config)}

    def timed(
        title: str,
        key: str,
        needs: Sequence[object],
        build: Callable[[], tuple],
        absent: str = "(no such held-out conditions in this data)",
    ) -> tuple | None:
        if not needs:
            sections.append((title, [absent]))
            return None
        section_start = time.perf_counter()
        result = build()
        seconds = time.perf_counter() - section_start
        log(f"{title}: {seconds:.0f} s")
        sections.append((title, [*result[0], "", f"({seconds:.0f} s)"]))
        document[key] = {**result[1], "seconds": round(seconds, 1)}
        return result

    lines, real = _evaluator_lines(evaluators)
    sections.append(("Evaluators", lines))
    document["evaluators"] = real
    text = timed("Text to motion", "text_to_motion", held.text_b, lambda: text_to_motion(reader, held, config))
    if text is not None and any(c.families is not None for c in held.text_a):
        timed(
            "Per family (true shape)",
            "per_family",
            held.text_a,
            lambda: per_family(reader, held.text_a, text[2][SHAPE_ROWS[0]]),
        )
    dances = timed("Music to dance", "music_to_dance", held.dances_b, lambda: music_to_dance(reader, held, config))
    timed(
        "Gender and gait (Table 5)",
        "biomechanics",
        [*held.walks, *held.dances_a],
        lambda: biomechanics(reader, held, config, [] if dances is None else dances[2][SHAPE_ROWS[0]]),
    )
    timed(
        PHYSICAL_TITLE,
        "physical",
        [*held.text_a, *held.dances_a],
        lambda: physical(model, held, config, None if text is None else text[2], None if dances is None else dances[2]),
    )
    # The rules are the corpus's, on its bundled body's βs: a real benchmark's run leaves them to the corpus's.
    timed(
        SHAPE_RULES_TITLE,
        "shape_rules",
        COMPARISONS if corpus and config.shape_rule_seeds > 0 else [],
        lambda: shape_rules(model, config),
        absent="(the corpus protocol's section: run without dataset flags)" if not corpus else "(no seeds asked for)",
    )
    if config.sampler_rows:
        timed("Samplers and steps (Table 6)", "samplers", held.text_b, lambda: samplers(reader, held, config))
    else:
        sections.append(("Samplers and steps (Table 6)", ["(left out of the quick protocol)"]))
    timed(
        "Estimation and the body it is read on",
        "estimation",
        held.estimations,
        lambda: estimation_table(reader, held, config),
    )
    document["seconds"] = round(time.perf_counter() - started, 1)
    report = "\n\n".join(f"### {title}\n\n" + "\n".join(lines) for title, lines in sections)
    return report + "\n", document
