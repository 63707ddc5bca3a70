"""The shape rules of docs/corpus.md as one list of comparisons, measured on the corpus and on a generator.

A `Comparison` names a rule, two bodies (A, B), what they perform and the measure read from their
(T, 22, 3) joints; its ratio is measure(A) / measure(B). The corpus side renders each performance with the
corpus's own generators (`data.corpus.performances`) on one random stream for both bodies; the generator
side generates both bodies under the same condition from the same initial noise (the pipeline's locked
noise), once per seed. Both read ratios through `ratio` below, so the table says how much of each rule
the generator reproduces: its ratios over seeds, how many seeds keep the corpus's direction, and the
effect ratio (generated − 1) / (corpus − 1).

Beside the rules, three checks of how much of the motion shape explains at all (`ShapeRuleReport`): the
joint-rotation distance between the β0 −2 and +2 walkers of one stream against that between two streams
of one body, the stride-time variability of walks, and the distance walked, jogged and run.

A new rule is one `Comparison` in `COMPARISONS`; a new action is one `Performance` with its corpus
renderer, its prompt or track, and the part of the clip to measure.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from odoriko_core.body import Shape
from odoriko_core.data.corpus.music import track
from odoriko_core.data.corpus.performances import (
    DANCE_TRACK,
    forward_walk,
    in_place_dance,
    quiet_stand,
    standing_jump,
    straight_gait,
)
from odoriko_core.data.corpus.rules import BodyStyle
from odoriko_core.data.corpus.solve import SolvedMotion
from odoriko_core.data.corpus.subject import make_subject
from odoriko_core.evaluation.heldout import SamplingFields, sampling_options
from odoriko_core.motion import MOTION_FPS, MotionClip, clip_joints
from odoriko_core.motion.biomechanics import (
    gait_parameters,
    hip_excursion,
    jump_apex,
    mediolateral_pelvis_range,
    stride_times,
    travel,
)

if TYPE_CHECKING:
    from odoriko_core.pipeline import Odoriko

FPS = MOTION_FPS
GENDERS = ("female", "male")


@dataclass(frozen=True)
class Performance:
    """One thing two bodies do: how the corpus renders it, what the generator is asked, what is measured."""

    name: str
    frames: int
    render: Callable[..., SolvedMotion]
    """The corpus's performance of a subject, called with `frames=`."""
    text: str | None = None
    music: str | None = None
    """A bundled track (`assets/audio`), from its start; music alone when there is no text."""
    locomotion: bool = False
    """Measured on the steady middle (start and stop ramps cut), HEA/HSA/MCD in the treadmill frame."""


WALK = Performance(
    "walk", 200, functools.partial(straight_gait, family="walk"), text="a person walks forward", locomotion=True
)
JOG = Performance("jog", 200, functools.partial(straight_gait, family="jog"), text="a person jogs forward")
RUN = Performance("run", 200, functools.partial(straight_gait, family="run"), text="a person runs forward")
JUMP = Performance("standing jump", 60, standing_jump, text="a person jumps in place")
DANCE = Performance("dance", 196, in_place_dance, music=DANCE_TRACK)
STAND = Performance("quiet stance", 160, quiet_stand, text="a person stands still")
GAITS = (WALK, JOG, RUN)
"""The performances whose travelled distance is compared."""


@dataclass(frozen=True)
class Performed:
    joints: np.ndarray  # (T, 22, 3) world, z up
    rotations: np.ndarray  # (T, 22, 3) axis-angle: the root orientation, then the 21 body joints


def _steady(joints: np.ndarray) -> np.ndarray:
    """The middle three fifths of a gait, clear of its start and stop ramps."""
    cut = len(joints) // 5
    return joints[cut:-cut]


def _gait(name: str) -> Callable[[np.ndarray, bool], float]:
    def read(joints: np.ndarray, walking: bool) -> float:
        try:
            return float(getattr(gait_parameters(joints, fps=FPS), name))
        except ValueError:  # fewer than two plants of a foot: no gait to read
            return float("nan")

    return read


def _excursion(name: str) -> Callable[[np.ndarray, bool], float]:
    return lambda joints, walking: hip_excursion(joints, walking=walking)[name]


METRICS: dict[str, Callable[[np.ndarray, bool], float]] = {
    "cadence": _gait("cadence"),
    "stride length": _gait("stride_length"),
    "speed": _gait("speed"),
    "step width": _gait("step_width"),
    "jump apex": lambda joints, walking: jump_apex(joints),
    "pelvis sway": lambda joints, walking: mediolateral_pelvis_range(joints),
    "HEA": _excursion("HEA"),
    "HSA": _excursion("HSA"),
    "MCD": _excursion("MCD"),
}
"""Measures of (T, 22, 3) joints; the flag says whether the clip is locomotion (treadmill frame)."""


def measure(performed: Performed, performance: Performance, metric: str) -> float:
    joints = _steady(performed.joints) if performance.locomotion else performed.joints
    return METRICS[metric](joints, performance.locomotion)


def _signed(value: float) -> str:
    return f"{value:+g}".replace("-", "−")


def _betas(shape: Shape) -> str:
    parts = [f"β{k} {_signed(v)}" for k, v in enumerate(shape.betas) if v != 0]
    return ", ".join(parts) or "β = 0"


@dataclass(frozen=True)
class Comparison:
    rule: str
    a: Shape
    b: Shape
    performance: Performance
    metric: str
    predict: Callable[[BodyStyle], float] | None = None
    """The rule's size for one body, so the expected ratio is predict(A) / predict(B); None where the rule
    gives only the direction (A > B)."""

    @property
    def bodies(self) -> str:
        """A label such as "female β0 −2 / +2" or "female / male, β = 0"."""
        differing = [k for k in range(len(self.a.betas)) if self.a.betas[k] != self.b.betas[k]]
        if self.a.gender == self.b.gender and len(differing) == 1:
            k = differing[0]
            return f"{self.a.gender} β{k} {_signed(self.a.betas[k])} / {_signed(self.b.betas[k])}"
        if not differing:
            return f"{self.a.gender} / {self.b.gender}, {_betas(self.a)}"
        return f"{self.a.gender} {_betas(self.a)} / {self.b.gender} {_betas(self.b)}"

    @property
    def expected(self) -> float:
        if self.predict is None:
            return float("nan")
        return self.predict(make_subject(self.a).style) / self.predict(make_subject(self.b).style)


def _body(gender: str, index: int | None = None, value: float = 0.0) -> Shape:
    shape = Shape(gender)
    return shape if index is None else shape.with_beta(index, value)


def _short(g: str) -> Shape:
    return _body(g, 0, -2.0)


def _tall(g: str) -> Shape:
    return _body(g, 0, 2.0)


def _slim(g: str) -> Shape:
    return _body(g, 1, -2.0)


def _heavy(g: str) -> Shape:
    return _body(g, 1, 2.0)


def _stride(s: BodyStyle) -> float:
    return s.leg_scale * s.amplitude_scale


FEMALE, MALE = Shape("female"), Shape("male")
COMPARISONS: tuple[Comparison, ...] = (
    *(Comparison("R1 cadence", _short(g), _tall(g), WALK, "cadence", lambda s: s.cadence_scale) for g in GENDERS),
    *(Comparison("R2 stride length", _tall(g), _short(g), WALK, "stride length", _stride) for g in GENDERS),
    *(
        Comparison("R1 × R2 walking speed", _heavy(g), _slim(g), WALK, "speed", lambda s: s.cadence_scale * _stride(s))
        for g in GENDERS
    ),
    *(Comparison("R3 step width", _heavy(g), _slim(g), WALK, "step width", lambda s: s.step_width) for g in GENDERS),
    Comparison("R4 MCD (walk, treadmill frame)", FEMALE, MALE, WALK, "MCD", lambda s: s.ml_sway),
    Comparison("R5 HEA (walk, treadmill frame)", FEMALE, MALE, WALK, "HEA"),
    Comparison("R5 HSA (walk, treadmill frame)", FEMALE, MALE, WALK, "HSA"),
    *(
        Comparison("R8 jump apex", a(g), b(g), JUMP, "jump apex", lambda s: s.jump_scale)
        for g in GENDERS
        for a, b in ((_tall, _short), (_heavy, _slim))
    ),
    Comparison("R8 jump apex", FEMALE, MALE, JUMP, "jump apex", lambda s: s.jump_scale),
    Comparison("R10 HEA (dance)", FEMALE, MALE, DANCE, "HEA"),
    Comparison("R10 HSA (dance)", FEMALE, MALE, DANCE, "HSA"),
    Comparison("R10 MCD (dance)", FEMALE, MALE, DANCE, "MCD"),
    *(
        Comparison("R11 idle sway", _heavy(g), _slim(g), STAND, "pelvis sway", lambda s: s.idle_sway_scale)
        for g in GENDERS
    ),
)
"""docs/corpus.md's shape-rule table, row by row."""


# --- the two sides ---------------------------------------------------------------------------------


def _performed(joints: np.ndarray, global_orient: np.ndarray, body_pose: np.ndarray) -> Performed:
    return Performed(joints=joints[:, :22], rotations=np.concatenate((global_orient[:, None], body_pose), axis=1))


def _solved(motion: SolvedMotion | None) -> Performed:
    assert motion is not None
    return _performed(motion.pose.positions, motion.global_orient, motion.body_pose)


@functools.lru_cache(maxsize=128)
def corpus_performed(performance: Performance, shape: Shape) -> Performed:
    """The corpus's performance by one body (deterministic: the same stream for every body)."""
    return _solved(performance.render(make_subject(shape), frames=performance.frames))


def _clip_performed(model: Odoriko, clip: MotionClip) -> Performed:
    joints = clip_joints(clip, model.body(clip.shape.gender)).numpy()
    return _performed(joints, clip.global_orient, clip.body_pose)


def generate_performed(
    model: Odoriko, performance: Performance, shapes: Sequence[Shape], seeds: Iterable[int], config: SamplingFields
) -> dict[tuple[Shape, int], Performed]:
    """Every body performing under one condition from one seed's noise, shared by all of them (bodies run
    in batches of the pipeline's limit; the locked noise is drawn from the seed alone, so the batching does
    not change it), sampled as `config` says."""
    from odoriko_core.pipeline import MAX_BODIES

    condition: dict[str, object] = {"text": performance.text}
    if performance.music is not None:
        condition["music"] = model.encode_music(track(performance.music).path)
    shapes = list(dict.fromkeys(shapes))
    performed = {}
    for seed in seeds:
        for start in range(0, len(shapes), MAX_BODIES):
            batch = shapes[start : start + MAX_BODIES]
            clips = model.generate(
                **condition, shapes=batch, num_frames=performance.frames, seed=seed, **sampling_options(config)
            )
            performed.update(
                {(shape, seed): _clip_performed(model, clip) for shape, clip in zip(batch, clips, strict=True)}
            )
    return performed


def ratio(comparison: Comparison, a: Performed, b: Performed) -> float:
    """measure(A) / measure(B): the one reading of a comparison, on either side (NaN where B reads 0)."""
    over, under = (measure(m, comparison.performance, comparison.metric) for m in (a, b))
    return over / under if under != 0 else float("nan")


def sign_agreement(corpus: float, generated: Sequence[float]) -> int:
    """How many generated ratios lie on the corpus's side of 1 (a ratio of exactly 1 or NaN agrees with none)."""
    direction = np.sign(corpus - 1.0)
    return int(sum(1 for value in generated if np.isfinite(value) and np.sign(value - 1.0) == direction != 0))


def _summary(values: Iterable[float]) -> dict[str, float | int]:
    array = np.asarray(list(values), dtype=np.float64)
    array = array[np.isfinite(array)]
    if not array.size:
        return {"mean": float("nan"), "min": float("nan"), "max": float("nan"), "n": 0}
    return {"mean": float(array.mean()), "min": float(array.min()), "max": float(array.max()), "n": int(array.size)}


@dataclass(frozen=True)
class RuleRow:
    comparison: Comparison
    expected: float
    corpus: float
    generated: tuple[float, ...] = ()
    """One ratio per seed (NaN where the measure is undefined, e.g. a walk with too few foot plants)."""

    @property
    def summary(self) -> dict[str, float | int]:
        """Mean, min, max and count of the finite generated ratios."""
        return _summary(self.generated)

    @property
    def mean(self) -> float:
        return float(self.summary["mean"])

    @property
    def sd(self) -> float:
        values = np.asarray(self.generated, dtype=np.float64)
        values = values[np.isfinite(values)]
        return float(values.std(ddof=1)) if values.size > 1 else float("nan")

    @property
    def agreement(self) -> int:
        return sign_agreement(self.corpus, self.generated)

    @property
    def effect(self) -> float:
        """(generated − 1) / (corpus − 1): 1 where the generator reproduces the corpus's effect, 0 where shape
        changes nothing, negative where it reverses it."""
        return (self.mean - 1.0) / (self.corpus - 1.0) if self.corpus != 1.0 else float("nan")

    @property
    def meets_target(self) -> bool:
        """Issue 38's bar: the corpus's direction in at least 4 of 5 seeds (80 %), and an effect 0.7–1.3 times
        the corpus's."""
        seeds = len(self.generated)
        return bool(seeds) and self.agreement >= 0.8 * seeds and 0.7 <= self.effect <= 1.3

    def as_dict(self) -> dict[str, object]:
        return {
            "rule": self.comparison.rule,
            "comparison": self.comparison.bodies,
            "performance": self.comparison.performance.name,
            "metric": self.comparison.metric,
            "expected": self.expected,
            "corpus": self.corpus,
            "generated": list(self.generated),
            **self.summary,
            "sd": self.sd,
            "agreement": self.agreement,
            "seeds": len(self.generated),
            "effect": self.effect,
            "meets_target": self.meets_target,
        }


def corpus_ratio(comparison: Comparison) -> float:
    return ratio(
        comparison,
        corpus_performed(comparison.performance, comparison.a),
        corpus_performed(comparison.performance, comparison.b),
    )


def corpus_rules(comparisons: Sequence[Comparison] = COMPARISONS) -> list[RuleRow]:
    """Every rule measured on the corpus alone: expected and measured ratios (docs/corpus.md's table)."""
    return [RuleRow(c, c.expected, corpus_ratio(c)) for c in comparisons]


# --- beside the rules ------------------------------------------------------------------------------


def rotation_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean geodesic angle (degrees) between two clips' rotations (T, J, 3 axis-angle), over joints and frames."""
    angles = (Rotation.from_rotvec(a.reshape(-1, 3)).inv() * Rotation.from_rotvec(b.reshape(-1, 3))).magnitude()
    return float(np.degrees(angles.mean()))


def stride_time_cv(joints: np.ndarray) -> float:
    """SD / mean of a gait's stride durations (its steady middle); NaN with fewer than two strides."""
    strides = stride_times(_steady(joints), fps=FPS)
    return float(strides.std(ddof=1) / strides.mean()) if len(strides) > 1 else float("nan")


def corpus_walk_streams(shapes: Sequence[Shape], count: int) -> tuple[list[int], dict[tuple[Shape, int], Performed]]:
    """The corpus's walk family on its first `count` random streams that walk straight forward, performed
    by each body (the stream's draws come before the body is read, so one seed is one stream for all)."""
    streams: list[int] = []
    walks: dict[tuple[Shape, int], Performed] = {}
    seed = 0
    while len(streams) < count:
        first = forward_walk(make_subject(shapes[0]), seed, frames=WALK.frames)
        if first is not None:
            walks[shapes[0], seed] = _solved(first)
            for shape in shapes[1:]:
                walks[shape, seed] = _solved(forward_walk(make_subject(shape), seed, frames=WALK.frames))
            streams.append(seed)
        seed += 1
    return streams, walks


def _distances(motions: dict[tuple[Shape, int], Performed], seeds: Sequence[int]) -> dict[str, dict[str, float | int]]:
    """β0 −2 against β0 +2 on one seed, and one body on consecutive seeds, both genders."""
    shape_pairs = [(_short(g), _tall(g)) for g in GENDERS]
    across_shapes = [
        rotation_distance(motions[a, s].rotations, motions[b, s].rotations) for a, b in shape_pairs for s in seeds
    ]
    across_seeds = [
        rotation_distance(motions[shape, s].rotations, motions[shape, t].rotations)
        for pair in shape_pairs
        for shape in pair
        for s, t in zip(seeds, seeds[1:], strict=False)
    ]
    return {"β0 −2 / +2, same seed": _summary(across_shapes), "one body, two seeds": _summary(across_seeds)}


@dataclass
class ShapeRuleReport:
    rows: list[RuleRow]
    seeds: list[int]
    rotation_distance: dict[str, dict[str, dict[str, float | int]]] = field(default_factory=dict)
    """Source ("corpus", "generated") -> pairing -> summary, in degrees."""
    stride_cv: dict[str, dict[str, float | int]] = field(default_factory=dict)
    travel: dict[str, dict[str, object]] = field(default_factory=dict)
    """Performance -> corpus and generated travel (m) of the same bodies, and their correlation over bodies."""


def shape_rule_report(
    model: Odoriko,
    config: SamplingFields,
    *,
    seeds: Sequence[int],
    comparisons: Sequence[Comparison] = COMPARISONS,
    with_travel: bool = True,
) -> ShapeRuleReport:
    """Every comparison on the corpus and generated from each seed, with the rotation distances, the
    stride-time variability and (`with_travel`) the distance each body walks, jogs and runs."""
    seeds = list(seeds)
    performances = list(dict.fromkeys(c.performance for c in comparisons))
    bodies = {p: [shape for c in comparisons if c.performance is p for shape in (c.a, c.b)] for p in performances}
    walkers = list(dict.fromkeys([*bodies.get(WALK, []), *(_short(g) for g in GENDERS), *(_tall(g) for g in GENDERS)]))
    bodies[WALK] = walkers
    if with_travel:
        bodies.update({gait: walkers for gait in GAITS})
    generated = {p: generate_performed(model, p, shapes, seeds, config) for p, shapes in bodies.items()}
    rows = []
    for c in comparisons:
        made = generated[c.performance]
        rows.append(RuleRow(c, c.expected, corpus_ratio(c), tuple(ratio(c, made[c.a, s], made[c.b, s]) for s in seeds)))
    report = ShapeRuleReport(rows=rows, seeds=seeds)

    extremes = [_short(g) for g in GENDERS] + [_tall(g) for g in GENDERS]
    streams, corpus_walks = corpus_walk_streams(extremes, max(len(seeds), 2))
    report.rotation_distance = {
        "corpus": _distances(corpus_walks, streams),
        "generated": _distances(generated[WALK], seeds),
    }
    report.stride_cv = {
        "corpus": _summary(
            stride_time_cv(m.joints)
            for m in [*(corpus_performed(WALK, shape) for shape in walkers), *corpus_walks.values()]
        ),
        "generated": _summary(stride_time_cv(m.joints) for m in generated[WALK].values()),
    }
    if with_travel:
        for gait in GAITS:
            real = np.array([travel(corpus_performed(gait, shape).joints) for shape in walkers])
            made = np.array([[travel(generated[gait][shape, s].joints) for s in seeds] for shape in walkers])
            report.travel[gait.name] = {
                "corpus": _summary(real),
                "generated": _summary(made.ravel()),
                "correlation": float(np.corrcoef(real, made.mean(axis=1))[0, 1]),
            }
    return report
