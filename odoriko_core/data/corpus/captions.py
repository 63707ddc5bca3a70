"""HumanML3D-style captions from templates: a subject frame, one verb phrase per action, connectors.

Every template (subject frame, verb phrase, connector) has an id and belongs to one pool: `train` or
`heldout`. Clips of the held-out split are captioned only from held-out templates and training clips
never see them, so held-out captions test paraphrase generalisation, not memory. Slots take the
action's words — direction, speed, manner, count, side — with several surface forms each.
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

# Verb phrases per family and pool. Slots: {speed} {direction} {count} {side} {angle} {height}.
PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "walk": {
        "train": (
            "walks {direction} {speed}",
            "is walking {direction} {speed}",
            "takes a few steps {direction} {speed}",
        ),
        "heldout": ("strides {direction} {speed}", "goes on foot {direction} {speed}"),
    },
    "jog": {
        "train": ("jogs {direction} {speed}", "is jogging {direction} {speed}", "runs lightly {direction}"),
        "heldout": ("does a light jog {direction}",),
    },
    "run": {
        "train": ("runs {direction} {speed}", "is running {direction} {speed}", "sprints {direction}"),
        "heldout": ("dashes {direction}",),
    },
    "turn": {
        "train": (
            "turns {angle} to the {side}",
            "turns {angle} to the {side} on the spot",
            "makes {turn} to the {side}",
        ),
        "heldout": ("pivots {angle} to the {side} in place",),
    },
    "side_step": {
        "train": ("side steps {direction}", "shuffles sideways {direction}", "steps sideways to the {side}"),
        "heldout": ("moves sideways to the {side} with small steps",),
    },
    "jump_in_place": {
        "train": ("jumps {height} in place {count}", "jumps up and down {count}", "hops up on both feet {count}"),
        "heldout": ("leaps straight up {count}",),
    },
    "jump_forward": {
        "train": ("jumps forward {count}", "leaps forward {count}", "does a long jump forward {count}"),
        "heldout": ("bounds ahead with both feet {count}",),
    },
    "hop": {
        "train": (
            "hops on the {side} foot {direction}",
            "hops on one leg {direction}",
            "balances and hops on the {side} leg",
        ),
        "heldout": ("bounces on the {side} foot",),
    },
    "squat": {
        "train": ("squats down {count}", "does squats", "bends the knees into a squat {count}"),
        "heldout": ("crouches down and stands up {count}",),
    },
    "lunge": {
        "train": (
            "does a lunge with the {side} leg",
            "lunges forward with the {side} leg",
            "steps forward into a lunge",
        ),
        "heldout": ("performs a forward lunge",),
    },
    "kick": {
        "train": (
            "kicks with the {side} leg {count}",
            "kicks forward with the {side} foot",
            "does a front kick {count}",
        ),
        "heldout": ("throws a kick with the {side} leg",),
    },
    "punch": {
        "train": ("punches forward with the {side} hand", "throws punches", "boxes with {side} punches"),
        "heldout": ("jabs in front of them",),
    },
    "wave": {
        "train": ("waves with the {side} hand", "waves hello", "raises the {side} hand and waves"),
        "heldout": ("greets someone with a wave",),
    },
    "clap": {
        "train": ("claps {count}", "claps their hands", "claps the hands together {count}"),
        "heldout": ("gives a round of applause",),
    },
    "stretch": {
        "train": ("stretches", "does some stretches", "stretches the body"),
        "heldout": ("loosens up with a stretch",),
    },
    "sit_stand": {
        "train": (
            "sits down and stands back up",
            "sits down on a chair then gets up",
            "takes a seat and stands up again",
        ),
        "heldout": ("lowers onto a seat and rises again",),
    },
    "dance": {
        "train": ("dances to {tempo} music", "dances {manner}", "is dancing to the beat"),
        "heldout": ("grooves to {tempo} music",),
    },
}
SIDE_WORDS = {"left": "left", "right": "right", "both": "both", "alternate": "left and right"}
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
    index = int(rng.integers(len(options)))
    slots = _slots(words, rng)
    if family == "turn" and words.get("direction") in ("left", "right"):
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
