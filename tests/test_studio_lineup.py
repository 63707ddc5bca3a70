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


def test_undo_brings_back_the_row_and_moves_every_version_past_any_seen() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    lineup.add(Shape("male"))
    before = [(body.uid, body.shape) for body in lineup.bodies]
    lineup.remember("Sweep of size over 3 bodies")
    lineup.replace_all([Shape("neutral", [float(i)] + [0.0] * 9) for i in range(3)])
    for body in lineup.bodies:
        body.version += 5  # requests made for the sweep's bodies
    assert len(lineup) == 3 and lineup.selected == lineup.bodies[0].uid
    assert lineup.undo() == "Sweep of size over 3 bodies"
    assert [(body.uid, body.shape) for body in lineup.bodies] == before
    assert min(body.version for body in lineup.bodies) > 5  # no request made before lands on them
    assert lineup.undo() is None


def test_redo_brings_back_what_undo_took_until_the_row_changes_again() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    lineup.condition = lineup.requested = "walk"  # type: ignore[assignment]  # any value: the lineup keeps it
    lineup.remember("Generate: dance")
    lineup.condition = lineup.requested = "dance"  # type: ignore[assignment]
    lineup.bodies[0].shape = Shape("female", [1.0] + [0.0] * 9)
    after = [(body.uid, body.shape) for body in lineup.bodies]
    assert lineup.next_undo == "Generate: dance" and lineup.next_redo is None
    assert lineup.undo() == "Generate: dance"
    assert (lineup.condition, lineup.requested, lineup.bodies[0].shape) == ("walk", "walk", Shape("female"))
    assert lineup.next_redo == "Generate: dance" and lineup.next_undo is None
    assert lineup.redo() == "Generate: dance"
    assert [(body.uid, body.shape) for body in lineup.bodies] == after and lineup.condition == "dance"
    assert lineup.redo() is None
    lineup.undo()
    lineup.remember("Add body 2")  # another way: what Redo held is gone
    assert lineup.next_redo is None and lineup.redo() is None


def test_a_step_of_a_gesture_is_named_by_where_it_has_got_to() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    uid = lineup.add(Shape("male")).uid
    lineup.remember("shape edit")
    before, after = Shape("male"), Shape("male", [1.5] + [0.0] * 9)
    lineup.rename_last(lineup.shape_change(uid, before, after))
    assert lineup.next_undo == "β0 (size) of body 2: 0.0 → 1.5"
    assert lineup.shape_change(uid, before, Shape("female")) == "gender of body 2: male → female"
    assert lineup.shape_change(uid, before, Shape("male", [1.0, 1.0] + [0.0] * 8)) == "2 βs of body 2"


def test_undo_keeps_only_the_last_rows() -> None:
    lineup = Lineup(Shape("female"), beta_names=NAMES)
    for _ in range(UNDO_DEPTH + 5):
        lineup.remember("Add body")
        lineup.add(Shape("male"))
    restored = 0
    while lineup.undo():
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
