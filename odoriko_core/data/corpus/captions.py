"""HumanML3D-style captions from templates: a subject frame, one verb phrase per action, connectors.

Every template (subject frame, verb phrase, connector) has an id and belongs to one pool: `train` or
`heldout`. Clips of the held-out split are captioned only from held-out templates and training clips
never see them, so held-out captions test paraphrase generalisation, not memory. Slots take the
action's words — direction, speed, manner, count, side — with several surface forms each.

Most of this file's length is those tables, 18 families × 20-odd phrasings: they are data, kept beside
the few functions that draw from them so a new phrasing is one line next to its siblings.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

SPLITS = ("train", "heldout")

FRAMES = {
    "train": ("a person {0}", "someone {0}", "the person {0}", "a figure {0}"),
    "heldout": ("a human {0}", "an individual {0}"),
}
CONNECTORS = {"train": (" then ", " and then ", ", then "), "heldout": (", after that ", " and afterwards ")}

SPEED = {
    "slow": ("slowly", "at a slow pace", "leisurely"),
    "normal": ("", "at a normal pace", "steadily"),
    "brisk": ("briskly", "quickly", "at a brisk pace"),
}
DIRECTION = {
    "forward": ("forward", "straight ahead", "forwards"),
    "backward": ("backward", "backwards"),
    "curve_left": ("in a curve to the left", "curving left"),
    "curve_right": ("in a curve to the right", "curving right"),
    "circle_left": ("in a circle to the left", "in a counterclockwise circle"),
    "circle_right": ("in a circle to the right", "in a clockwise circle"),
    "left": ("to the left", "left"),
    "right": ("to the right", "right"),
    "in_place": ("in place", "on the spot"),
}
COUNT = {"1": ("once",), "2": ("twice", "two times"), "3": ("three times",), "4": ("four times",), "5": ("five times",)}
ANGLE = {
    "90": ("ninety degrees", "a quarter of the way"),
    "180": ("around", "half way around"),
    "360": ("all the way around",),
}
TURN = {"90": ("a quarter turn",), "180": ("a half turn", "a u-turn"), "360": ("a full turn", "a complete circle")}
HEIGHT = {"high": ("high", "as high as they can"), "small": ("a little", "lightly"), "": ("",)}


def _cross(verbs: Sequence[str], patterns: Sequence[str]) -> tuple[str, ...]:
    """Every verb in every pattern (its `{verb}`), verb-major; the other braces stay caption slots."""
    return tuple(pattern.replace("{verb}", verb) for verb in verbs for pattern in patterns)


def _pool(*groups: Sequence[str]) -> tuple[str, ...]:
    """The groups' templates in order, repeats dropped, so the first group keeps its template ids."""
    return tuple(dict.fromkeys(template for group in groups for template in group))


# Patterns shared by walk, jog and run: the clip's speed and direction, in either order.
_GAIT = (
    "{verb} {direction} {speed}",
    "{verb} {speed} {direction}",
    "{verb} {direction} {speed} swinging the arms",
    "{verb} {speed} {direction} for a while",
)

# Idle phrasings per activity (the clip's `activity` word picks among them); no held-out verb occurs in training.
IDLE_PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "stand": {
        "train": (
            "stands still",
            "stands in place",
            "is standing still",
            "stands quietly",
            "stays standing in place",
            "stands and breathes calmly",
        ),
        "heldout": ("remains motionless", "holds still on the spot"),
    },
    "shift": {
        "train": (
            "shifts their weight from foot to foot",
            "shifts weight from one leg to the other",
            "is shifting their weight",
            "stands and shifts weight between the feet",
            "rocks their weight side to side",
        ),
        "heldout": ("transfers the weight between the legs", "leans onto one leg and then the other"),
    },
    "look": {
        "train": (
            "looks around",
            "stands and looks around",
            "is looking around",
            "looks left and right",
            "glances around",
            "turns the head to look around",
        ),
        "heldout": ("surveys the surroundings", "peers about"),
    },
    "fidget": {
        "train": (
            "fidgets",
            "stands and fidgets",
            "is fidgeting",
            "fidgets with their hands",
            "shrugs and fidgets while standing",
        ),
        "heldout": ("twiddles restlessly", "squirms a little in place"),
    },
    "wait": {
        "train": ("waits", "stands and waits", "is waiting", "waits patiently", "waits around", "stands waiting"),
        "heldout": ("idles", "lingers on the spot"),
    },
}

# Verb phrases per family and pool. Slots: {speed} {direction} {count} {side} {angle} {turn} {height} {tempo}
# {manner}; a family's phrases use only the slots its clips' words fill. No held-out main verb occurs in the
# family's training phrases.
PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "walk": {
        "train": _pool(
            ("walks {direction} {speed}", "is walking {direction} {speed}", "takes a few steps {direction} {speed}"),
            _cross(("walks", "is walking", "keeps walking", "walks along", "walks on"), _GAIT),
        ),
        "heldout": (
            "strides {direction} {speed}",
            "goes on foot {direction} {speed}",
            "treads {direction} {speed}",
            "proceeds on foot {speed} {direction}",
            "is striding {speed} {direction}",
        ),
    },
    "jog": {
        "train": _pool(
            ("jogs {direction} {speed}", "is jogging {direction} {speed}", "runs lightly {direction}"),
            _cross(("jogs", "is jogging", "keeps jogging", "jogs along", "runs lightly"), _GAIT),
        ),
        "heldout": (
            "does a light jog {direction}",
            "trots {direction} {speed}",
            "is trotting {speed} {direction}",
            "moves at a trot {direction} {speed}",
        ),
    },
    "run": {
        "train": _pool(
            ("runs {direction} {speed}", "is running {direction} {speed}", "sprints {direction}"),
            _cross(("runs", "is running", "keeps running", "runs along", "breaks into a run"), _GAIT),
        ),
        "heldout": ("dashes {direction}", "is dashing {direction}", "races {direction}", "bolts {direction}"),
    },
    "turn": {
        "train": _pool(
            (
                "turns {angle} to the {side}",
                "turns {angle} to the {side} on the spot",
                "makes {turn} to the {side}",
            ),
            _cross(
                ("turns", "is turning", "rotates", "turns the body"),
                (
                    "{verb} {angle} to the {side}",
                    "{verb} {angle} to the {side} on the spot",
                    "{verb} {angle} to the {side} with small steps",
                    "{verb} {angle} toward the {side} stepping in place",
                ),
            ),
            _cross(
                ("makes", "does", "completes"),
                ("{verb} {turn} to the {side}", "{verb} {turn} to the {side} on the spot"),
            ),
        ),
        "heldout": (
            "pivots {angle} to the {side} in place",
            "is pivoting {angle} to the {side}",
            "swivels {angle} to the {side} in place",
            "executes {turn} to the {side}",
        ),
    },
    "side_step": {
        "train": _pool(
            ("side steps {direction}", "shuffles sideways {direction}", "steps sideways to the {side}"),
            _cross(
                ("side steps", "steps sideways", "shuffles sideways", "is side stepping", "sidesteps"),
                (
                    "{verb} {direction}",
                    "{verb} {direction} {count}",
                    "{verb} to the {side} {count}",
                    "{verb} {direction} closing the feet each step",
                ),
            ),
        ),
        "heldout": (
            "moves sideways to the {side} with small steps",
            "edges sideways to the {side}",
            "travels laterally {direction} {count}",
            "is moving sideways to the {side}",
        ),
    },
    "jump_in_place": {
        "train": _pool(
            ("jumps {height} in place {count}", "jumps up and down {count}", "hops up on both feet {count}"),
            _cross(
                ("jumps", "is jumping", "jumps up", "jumps vertically"),
                (
                    "{verb} {height} in place {count}",
                    "{verb} {height} on the spot {count}",
                    "{verb} {height} {count} landing on both feet",
                    "{verb} {height} in place {count} swinging the arms",
                    "{verb} {height} {count} without moving forward",
                ),
            ),
        ),
        "heldout": (
            "leaps straight up {count}",
            "springs up {height} {count}",
            "is leaping {height} on the spot {count}",
            "bounces upward off both feet {count}",
        ),
    },
    "jump_forward": {
        "train": _pool(
            ("jumps forward {count}", "leaps forward {count}", "does a long jump forward {count}"),
            _cross(
                ("jumps forward", "leaps forward", "is jumping forward", "jumps ahead", "hops forward on both feet"),
                (
                    "{verb} {count}",
                    "{verb} {height} {count}",
                    "{verb} {count} landing on both feet",
                    "{verb} {count} swinging the arms",
                ),
            ),
        ),
        "heldout": (
            "bounds ahead with both feet {count}",
            "springs forward {count}",
            "is bounding forward {count}",
            "launches forward off both feet {count}",
        ),
    },
    "hop": {
        "train": _pool(
            (
                "hops on the {side} foot {direction}",
                "hops on one leg {direction}",
                "balances and hops on the {side} leg",
            ),
            _cross(
                ("hops", "is hopping", "jumps"),
                (
                    "{verb} on the {side} foot {direction}",
                    "{verb} on the {side} leg {direction} {count}",
                    "{verb} {direction} on the {side} foot {count}",
                    "{verb} on one foot {direction} {count}",
                    "{verb} {direction} on the {side} leg with the other foot raised",
                    "{verb} {count} on the {side} foot keeping the other leg up",
                ),
            ),
            ("balances on the {side} leg and hops {direction} {count}",),
        ),
        "heldout": (
            "bounces on the {side} foot",
            "bounces {direction} on the {side} leg {count}",
            "springs on one foot {direction} {count}",
            "is bouncing on the {side} foot {direction}",
        ),
    },
    "squat": {
        "train": _pool(
            ("squats down {count}", "does squats", "bends the knees into a squat {count}"),
            _cross(
                ("squats", "squats down", "does a squat", "drops into a squat"),
                (
                    "{verb} {count}",
                    "{verb} and stands back up {count}",
                    "{verb} {count} bending the knees",
                    "{verb} {count} keeping the feet flat",
                    "{verb} {count} leaning the trunk forward",
                ),
            ),
        ),
        "heldout": (
            "crouches down and stands up {count}",
            "hunkers down and comes back up {count}",
            "lowers the hips and comes back up {count}",
            "sinks down and straightens again {count}",
        ),
    },
    "lunge": {
        "train": _pool(
            (
                "does a lunge with the {side} leg",
                "lunges forward with the {side} leg",
                "steps forward into a lunge",
            ),
            _cross(
                ("lunges", "does a lunge", "lunges forward", "is lunging", "steps into a lunge"),
                (
                    "{verb} with the {side} leg",
                    "{verb} with the {side} leg {count}",
                    "{verb} {count} leading with the {side} leg",
                    "{verb} {count} with the {side} foot in front",
                ),
            ),
        ),
        "heldout": (
            "performs a forward lunge",
            "strides forward with the {side} leg and bends both knees",
            "sinks into a split stance with the {side} foot ahead {count}",
            "is performing a lunge on the {side} side",
        ),
    },
    "kick": {
        "train": _pool(
            (
                "kicks with the {side} leg {count}",
                "kicks forward with the {side} foot",
                "does a front kick {count}",
            ),
            _cross(
                ("kicks", "kicks forward", "is kicking", "does a front kick"),
                (
                    "{verb} with the {side} leg {count}",
                    "{verb} with the {side} foot {count}",
                    "{verb} {count} using the {side} leg",
                    "{verb} with the {side} leg {count} with the guard up",
                    "{verb} {count} with the {side} leg keeping the hands up",
                ),
            ),
        ),
        "heldout": (
            "throws a kick with the {side} leg",
            "snaps the {side} foot out in front {count}",
            "strikes with the {side} foot {count}",
            "lashes out with the {side} leg {count}",
        ),
    },
    "punch": {
        "train": _pool(
            ("punches forward with the {side} hand", "throws punches", "boxes with {side} punches"),
            _cross(
                ("punches", "punches forward", "is punching", "punches the air"),
                (
                    "{verb} with the {side} hand {count}",
                    "{verb} {count} with the {side} hand",
                    "{verb} {count} with the guard up",
                    "{verb} {count} at shoulder height",
                    "{verb} using the {side} fist {count}",
                ),
            ),
        ),
        "heldout": (
            "jabs in front of them",
            "jabs with the {side} hand {count}",
            "spars with {side} strikes",
            "hits out {count} with the {side} fist",
        ),
    },
    "wave": {
        "train": _pool(
            ("waves with the {side} hand", "waves hello", "raises the {side} hand and waves"),
            _cross(
                ("waves", "is waving", "waves hello", "waves goodbye"),
                (
                    "{verb} with the {side} hand",
                    "{verb} with the {side} arm raised",
                    "{verb} with the {side} hand above the shoulder",
                    "{verb} by swinging the {side} forearm",
                ),
            ),
            (
                "raises the {side} arm and waves hello",
                "lifts the {side} hand and waves",
                "holds up the {side} hand and waves it",
            ),
        ),
        "heldout": (
            "greets someone with a wave",
            "gestures hello with the {side} hand",
            "hails someone with the {side} arm raised",
            "signals a greeting with the {side} hand",
        ),
    },
    "clap": {
        "train": _pool(
            ("claps {count}", "claps their hands", "claps the hands together {count}"),
            _cross(
                ("claps", "claps their hands", "claps the hands", "is clapping", "brings the palms together"),
                (
                    "{verb} {count}",
                    "{verb} {count} in a steady rhythm",
                    "{verb} {count} while standing in place",
                    "{verb} {count} with the palms facing each other",
                ),
            ),
        ),
        "heldout": (
            "gives a round of applause",
            "applauds {count}",
            "is applauding",
            "smacks the palms together {count}",
        ),
    },
    "stretch": {
        "train": _pool(
            ("stretches", "does some stretches", "stretches the body"),
            _cross(
                ("stretches", "is stretching", "does some stretches", "does a stretching routine", "stretches out"),
                ("{verb}", "{verb} while standing", "{verb} holding each position", "{verb} with the feet planted"),
            ),
        ),
        "heldout": (
            "loosens up with a stretch",
            "limbers up",
            "is limbering up on the spot",
            "warms up by extending the body",
        ),
    },
    "sit_stand": {
        "train": _pool(
            (
                "sits down and stands back up",
                "sits down on a chair then gets up",
                "takes a seat and stands up again",
            ),
            _cross(
                ("sits down", "takes a seat", "sits on a chair", "sits down on a seat", "sits down for a moment"),
                (
                    "{verb} and stands back up",
                    "{verb} and stands up again",
                    "{verb} and gets back up",
                    "{verb} then gets up",
                ),
            ),
        ),
        "heldout": (
            "lowers onto a seat and rises again",
            "perches on a seat and rises",
            "settles into a chair and rises again",
            "is seated for a moment before rising",
        ),
    },
    "dance": {
        "train": _pool(
            ("dances to {tempo} music", "dances {manner}", "is dancing to the beat"),
            _cross(
                ("dances", "is dancing", "does a dance", "performs a dance"),
                (
                    "{verb} to {tempo} music",
                    "{verb} {manner}",
                    "{verb} {manner} to {tempo} music",
                    "{verb} to the beat {manner}",
                    "{verb} {manner} to the rhythm",
                ),
            ),
        ),
        "heldout": (
            "grooves to {tempo} music",
            "is grooving {manner}",
            "boogies to {tempo} music",
            "busts some moves {manner}",
        ),
    },
    "idle": {pool: _pool(*(phrases[pool] for phrases in IDLE_PHRASES.values())) for pool in SPLITS},
}
# "both" (wave) reads as "the left and right hand", like an alternating punch.
SIDE_WORDS = {"left": "left", "right": "right", "both": "left and right", "alternate": "left and right"}
TEMPO = {"slow": ("slow", "calm"), "medium": ("upbeat", "groovy"), "fast": ("fast", "energetic")}
MANNER = {"slow": ("gently", "smoothly"), "medium": ("happily", "rhythmically"), "fast": ("energetically", "wildly")}

FAMILIES: tuple[str, ...] = tuple(PHRASES)


@dataclass(frozen=True)
class Caption:
    text: str
    template_id: str  # frame|phrase,phrase|connector,… — which templates produced it


def _pick(rng: np.random.Generator, options: Sequence[str]) -> str:
    return options[int(rng.integers(len(options)))]


def _slots(words: Mapping[str, str], rng: np.random.Generator) -> dict[str, str]:
    side = words.get("side", "")
    direction = words.get("direction", "forward")
    return {
        "speed": _pick(rng, SPEED.get(words.get("speed", "normal"), ("",))),
        "direction": _pick(rng, DIRECTION.get(direction, (direction,))),
        "count": _pick(rng, COUNT.get(words.get("count", ""), ("",))),
        "side": SIDE_WORDS.get(side, side) or _pick(rng, ("left", "right")),
        "angle": _pick(rng, ANGLE.get(words.get("angle", ""), ("",))),
        "turn": _pick(rng, TURN.get(words.get("angle", ""), ("a turn",))),
        "height": _pick(rng, HEIGHT.get(words.get("height", ""), ("",))),
        "tempo": _pick(rng, TEMPO.get(words.get("tempo", "medium"), ("",))),
        "manner": _pick(rng, MANNER.get(words.get("tempo", "medium"), ("",))),
    }


def _phrase(family: str, words: Mapping[str, str], pool: str, rng: np.random.Generator) -> tuple[str, str]:
    options = PHRASES[family][pool]
    if family == "idle":  # only the phrasings of the clip's activity describe it
        fitting = [options.index(p) for p in IDLE_PHRASES[words["activity"]][pool]]
        index = fitting[int(rng.integers(len(fitting)))]
    else:
        index = int(rng.integers(len(options)))
    slots = _slots(words, rng)
    # Turns and side steps name their side in `direction`; `side` would otherwise be a random word.
    if family in ("turn", "side_step") and words.get("direction") in ("left", "right"):
        slots["side"] = words["direction"]
    text = options[index].format(**slots)
    return " ".join(text.split()), f"{family}.{pool}.{index}"


def captions(
    actions: Sequence[tuple[str, Mapping[str, str]]], *, split: str, rng: np.random.Generator, count: int = 4
) -> list[Caption]:
    """`count` distinct captions of a sequence of (family, words) actions, from the split's pool."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    result: dict[str, Caption] = {}
    for _ in range(count * 8):
        frame_index = int(rng.integers(len(FRAMES[split])))
        parts, ids = [], []
        for family, words in actions:
            text, template = _phrase(family, words, split, rng)
            parts.append(text)
            ids.append(template)
        connectors = [int(rng.integers(len(CONNECTORS[split]))) for _ in parts[1:]]
        body = parts[0] + "".join(CONNECTORS[split][c] + part for c, part in zip(connectors, parts[1:], strict=True))
        text = FRAMES[split][frame_index].format(body)
        template_id = f"frame.{split}.{frame_index}|{','.join(ids)}|" + ",".join(
            f"connector.{split}.{c}" for c in connectors
        )
        result.setdefault(text, Caption(text=text, template_id=template_id))
        if len(result) == count:
            break
    return list(result.values())
