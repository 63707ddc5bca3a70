"""The lineup as plain state: colours, selection, Undo, and the names it gives bodies."""

from __future__ import annotations

from odoriko_core.body import Shape
from studio.lineup import UNDO_DEPTH, Lineup

NAMES = ("size", "stature")


def test_added_bodies_wear_colours_no_other_body_wears() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    for gender in ("male", "neutral", "female", "male", "female"):
        lineup.add(Shape(gender))
    colors = [body.color for body in lineup.bodies]
    assert len(set(colors)) == len(colors) == 6


def test_restore_brings_back_the_row_and_moves_every_version_on() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    lineup.add(Shape("male"))
    before = [(body.uid, body.shape, body.version) for body in lineup.bodies]
    lineup.remember()
    lineup.replace_all([Shape("neutral", [float(i)] + [0.0] * 9) for i in range(3)])
    assert len(lineup) == 3 and lineup.selected == lineup.bodies[0].uid
    assert lineup.restore()
    assert [(body.uid, body.shape) for body in lineup.bodies] == [(uid, shape) for uid, shape, _ in before]
    assert all(body.version == version + 1 for body, (_, _, version) in zip(lineup.bodies, before, strict=True))
    assert not lineup.restore()


def test_undo_keeps_only_the_last_rows() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    for _ in range(UNDO_DEPTH + 5):
        lineup.remember()
        lineup.add(Shape("male"))
    restored = 0
    while lineup.restore():
        restored += 1
    assert restored == UNDO_DEPTH


def test_names_say_which_body_is_selected_and_which_was_estimated() -> None:
    lineup = Lineup(Shape("female", [1.5] + [0.0] * 9), beta_names=NAMES)
    estimated = lineup.add(Shape("male"))
    estimated.male_probability = 0.91
    first, second = lineup.bodies
    assert lineup.label(0, first).startswith("▶ 1 · female")
    assert not lineup.label(1, second).startswith("▶")
    assert "estimated" in lineup.title(1, second) and "0.91" in lineup.title(1, second)
    assert "size" in lineup.title(0, first)


def test_origin_is_shared_or_comparison() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    other = lineup.add(Shape("male"))
    lineup.bodies[0].made_from = other.made_from = "a person walks"
    assert lineup.origin(lineup.bodies) == "a person walks"
    other.made_from = "estimated from clip"
    assert lineup.origin(lineup.bodies) == "comparison"
    assert lineup.origin([other]) == "estimated from clip"
