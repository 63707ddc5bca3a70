"""Edits of the row itself: add, duplicate and remove bodies, bring back a take, and Undo and Redo.

Each edit is remembered by the lineup first, under its name, so Undo brings back the row as it was,
motions included, and Redo the row after it. An added body that needs motion asks the session for it
under the condition edits generate under.
"""

from __future__ import annotations

from collections.abc import Callable

from odoriko_core.body import Shape
from studio.lineup import MAX_BODIES, BodyState, Lineup
from studio.panels.condition_panel import ConditionSpec
from studio.server.markup import literal
from studio.stage.viewport import Viewport
from studio.tab import Tab

ROW_FULL = f"Compare at most {MAX_BODIES} bodies; remove one first."


class RowEdits:
    """The Bodies buttons (Add, Duplicate, Remove, Undo, Redo) and the takes' Bring back and Beside."""

    def __init__(
        self,
        tab: Tab,
        *,
        lineup: Lineup,
        viewport: Viewport,
        requested: Callable[[], ConditionSpec | None],
        submit_motion: Callable[[ConditionSpec, list[BodyState]], None],
        on_changed: Callable[[], None],
        on_history: Callable[[], None],
    ) -> None:
        """`on_changed` refreshes what shows the row (labels, lists, measures) after an edit; `on_history`
        shows a row Undo or Redo brought back whole (the scene, its music, the lists)."""
        self._tab = tab
        self._lineup = lineup
        self._viewport = viewport
        self._requested = requested
        self._submit_motion = submit_motion
        self._on_changed = on_changed
        self._on_history = on_history

    def edit(self, action: str) -> None:
        if action in ("Undo", "Redo"):
            self.walk_history(redo=action == "Redo")
            return
        with self._tab.lock:
            lineup = self._lineup
            if action in ("Add", "Duplicate") and len(lineup) >= MAX_BODIES:
                self._tab.notify("Row is full", ROW_FULL, color="yellow")
                return
            if action == "Remove":
                if len(lineup) == 1:
                    self._tab.notify("One body stays", "The last body cannot be removed.", color="yellow")
                    return
                lineup.remember(f"Remove body {lineup.index(lineup.selected) + 1}")
                lineup.remove(lineup.selected)
                lineup.selected = lineup.bodies[-1].uid
                self._viewport.layout()
            else:
                self._add(duplicate=action == "Duplicate")
            self._viewport.sync_timeline()
            self._on_changed()
        self._viewport.frame_camera()

    def _add(self, *, duplicate: bool) -> None:
        """A body of the other gender, or a duplicate, which keeps the motion when all bodies share noise."""
        lineup, spec = self._lineup, self._requested()
        source = lineup.selected_body
        where = lineup.index(source.uid) + 1
        lineup.remember(f"Duplicate body {where}" if duplicate else f"Add body {len(lineup) + 1}")
        other = "male" if source.shape.gender == "female" else "female"
        body = lineup.add(source.shape if duplicate else Shape(other))
        lineup.selected = body.uid
        if duplicate and (source.estimated or spec is not None and spec.lock_noise):
            body.clip, body.male_probability = source.clip, source.male_probability  # the same motion
            body.made_from, body.soundtrack, body.takes = source.made_from, source.soundtrack, source.takes[:1]
            body.source_keypoints = source.source_keypoints
        self._viewport.layout()
        if body.clip is None and spec is not None:
            self._submit_motion(spec, [body])

    def use_take(self, action: str, index: int) -> None:
        """A take of the selected body, back on it or beside it as a new body (Undo removes that one)."""
        with self._tab.lock:
            source = self._lineup.selected_body
            if not 0 <= index < len(source.takes):
                return
            take = source.takes[index]
            number = len(source.takes) - index
            if action == "Beside":
                if len(self._lineup) >= MAX_BODIES:
                    self._tab.notify("Row is full", ROW_FULL, color="yellow")
                    return
                self._lineup.remember(f"Take {number} beside the row")
                body = self._lineup.add(take.clip.shape)
                body.bring_back(take)
                body.takes = (take,)
                self._lineup.selected = body.uid
                self._viewport.layout()
                status = f"Take {number} stands beside the row as body {len(self._lineup)}: Undo removes it."
            else:
                where = self._lineup.index(source.uid) + 1
                self._lineup.remember(f"Take {number} back on body {where}")
                source.version += 1  # a result still on its way for the body no longer lands on it
                source.bring_back(take)
                self._viewport.build(source)
                status = f"Take {number} is back on body {self._lineup.index(source.uid) + 1}."
            self._viewport.sync_timeline()
            self._on_changed()
        self._tab.set_status(status)
        self._viewport.frame_camera()

    def walk_history(self, *, redo: bool) -> None:
        """Undo the last step of the row's history (or Redo the last undone one), and say which it was."""
        with self._tab.lock:
            name = self._lineup.redo() if redo else self._lineup.undo()
            if name is None:
                self._tab.notify(
                    f"Nothing to {'redo' if redo else 'undo'}",
                    "Redo brings back what Undo took back, until the row changes again."
                    if redo
                    else "Undo takes back a Generate, a shape edit, a sweep, an added or a removed body, a take "
                    "or an opened project, one at a time.",
                    color="yellow",
                )
                return
            self._tab.jobs.cancel(lambda key: self._tab.owns(key) and key[0] != "export")
            self._on_history()
            waiting = [body for body in self._lineup.bodies if body.clip is None or body.draft]
            spec = self._lineup.requested
            if waiting and spec is not None:  # a motion that was still on its way when the step was left
                self._submit_motion(spec, waiting)
        self._viewport.frame_camera()
        self._tab.set_status(f"{'Redone' if redo else 'Undone'}: {literal(name)}.")
