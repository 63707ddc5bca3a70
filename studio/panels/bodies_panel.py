"""The bodies panel: which bodies are compared, and the selected one's gender and ten β."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import viser
from viser import uplot

from odoriko_core.body import GENDERS, NUM_BETAS, Shape
from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.io import safe_filename
from studio.lineup import Lineup
from studio.panels.measures import PLOTTED, BodyMeasures, measures_csv, measures_table, plotted
from studio.panels.plot_image import plot_png
from studio.server.arrival import ArrivalOrder
from studio.server.bounds import check_chosen, check_within, chosen, on_choice, within
from studio.server.markup import literal

BETA_RANGE = 3.0
GENDER_SWEEP = "gender: female vs male"
PLOT_STROKE = "#5694dc"
PLOT_MARGIN = 0.08  # of the points' extent, on each side of the sweep plot's scales
NO_TAKES = "no motion yet"
TAKE_ACTIONS = ("Bring back", "Beside")


@dataclass(frozen=True)
class Preset:
    """A named body: a gender (None keeps the current one) and β by direction name."""

    name: str
    gender: str | None
    betas: dict[str, float]

    def available(self, beta_names: Sequence[str]) -> bool:
        return all(name in beta_names for name in self.betas)

    def apply(self, shape: Shape, beta_names: Sequence[str]) -> Shape:
        betas = np.zeros(NUM_BETAS)
        for name, value in self.betas.items():
            betas[list(beta_names).index(name)] = value
        return Shape(gender=self.gender or shape.gender, betas=betas)


# Named after the bundled body's directions; on real SMPL files (β0…β9 have no names) only those needing
# no direction remain.
PRESETS = (
    Preset("canonical", "male", {}),
    Preset("tall", None, {"size": 2.0, "legs": 1.0}),
    Preset("short", None, {"size": -2.0, "legs": -1.0}),
    Preset("heavy", None, {"girth": 2.5, "belly": 2.0, "chest": 1.0}),
    Preset("slim", None, {"girth": -2.0, "belly": -1.5}),
    Preset("broad", None, {"shoulders": 2.5, "chest": 1.0, "arms": 0.5}),
)


def beta_label(index: int, name: str) -> str:
    return f"β{index} {name}" if name != f"β{index}" else name


@dataclass(frozen=True)
class BodyRow:
    """What the panel lists for one body."""

    uid: int
    title: str


def _plot_series(x_label: str, y_label: str) -> tuple[uplot.Series, uplot.Series]:
    """The sweep plot's two series: the swept β, and the measure as a line through one point per body."""
    return (
        uplot.Series(label=x_label),
        uplot.Series(label=y_label, stroke=PLOT_STROKE, width=2, points={"show": True, "size": 8}),
    )


def _plot_axes(x_label: str, y_label: str) -> tuple[uplot.Axis, uplot.Axis]:
    """Axis titles: the swept β under the x axis, the measure beside the y axis."""
    return ({"label": x_label}, {"label": y_label})


def _padded_range(values: np.ndarray) -> tuple[float, float]:
    """A scale's range: the values' extent with a margin, so the end points are not cut by the frame."""
    low, high = float(values.min()), float(values.max())
    margin = PLOT_MARGIN * (high - low) if high > low else max(PLOT_MARGIN * abs(low), 1e-3)
    return low - margin, high + margin


def _plot_scales(xs: np.ndarray, ys: np.ndarray) -> dict[str, uplot.Scale]:
    """Both scales fixed to the points, set from here on every new set of points.

    viser's client keeps an auto x scale's zoom as bounds relative to the data, read back from the chart
    after a redraw: when a series change rebuilds the chart right after new data (uPlot commits scales in a
    microtask), it read the old chart's scale and left the chart zoomed on part of the points for good (a
    loaded machine showed x in [0, 2] for points at -2, 0, 2). A fixed range takes the chart out of that
    path, and a new range object rebuilds the chart on exactly these bounds.
    """
    return {"x": {"time": False, "range": _padded_range(xs)}, "y": {"range": _padded_range(ys)}}


class BodiesPanel:
    """Controls for the comparison. Values the code sets (on selection) are told apart from user edits by
    `event.client`, which viser leaves None for programmatic updates."""

    def __init__(
        self,
        gui: viser.GuiApi,
        *,
        beta_names: Sequence[str],
        max_bodies: int,
        on_select: Callable[[int], None],
        on_shape: Callable[[Shape], None],
        on_edit: Callable[[str], None],
        on_sweep: Callable[[str, float, float, int], None],
        on_take: Callable[[str, int], None],
        on_refused: Callable[[str], None],
    ) -> None:
        """`on_refused` gets the message when a value arrives that no control could have sent."""
        self._beta_names = tuple(beta_names)
        self._max_bodies = max_bodies
        self._rows: list[BodyRow] = []
        self._on_shape = on_shape
        self._shape = Shape()
        self._in_order = ArrivalOrder(name="bodies-panel")
        """The selection and the shape controls: a β typed right after a selection edits the new body."""
        self.summary = gui.add_markdown("")
        self.body = gui.add_dropdown("Selected", ("1",), hint="The body the controls below edit (or click it)")
        # Button groups carry no hints: their tooltips stayed up after a click, over the dropdown above.
        self.edit = gui.add_button_group("Row", ("Add", "Duplicate", "Remove"))
        self.history = gui.add_button_group("History", ("Undo", "Redo"))
        self.history_note = gui.add_markdown("")
        # Ctrl+Z and Ctrl+Shift+Z (Cmd on a Mac), as viser's command palette hotkeys: not taken while a
        # text box has the focus, where the browser's own undo of the typing applies.
        self.history_keys = {
            "Undo": gui.add_command("Undo", description="The last change of the row", hotkey="Z", modifier="cmd/ctrl"),
            "Redo": gui.add_command(
                "Redo", description="The last undone change", hotkey="Z", modifier="cmd/ctrl+shift"
            ),
        }
        self.gender = gui.add_dropdown("Gender", GENDERS, initial_value="female")
        self.betas = [
            gui.add_slider(
                beta_label(index, name),
                min=-BETA_RANGE,
                max=BETA_RANGE,
                step=0.1,
                initial_value=0.0,
                hint=f"Shape direction {index} of the body model: {name}",
            )
            for index, name in enumerate(self._beta_names)
        ]
        presets = [preset.name for preset in PRESETS if preset.available(self._beta_names)]
        self.preset = gui.add_button_group("Preset", presets)
        self.tools = gui.add_button_group("Shape", ("Randomise", "Reset"))
        with gui.add_folder("Measures", expand_by_default=True):
            self.measures = gui.add_markdown("Generate a motion to measure it.")
            self.measures_download = gui.add_button("Download the measures (CSV)", visible=False)
            self.measures_download.on_click(self._download_measures)
            self.plot_measure = gui.add_dropdown(
                "Plot", tuple(PLOTTED), visible=False, hint="The measure the sweep plot shows against the swept β"
            )
            self.plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2)),
                series=_plot_series("β", "measure"),
                axes=_plot_axes("β", "measure"),
                scales=_plot_scales(np.array([-BETA_RANGE, BETA_RANGE]), np.zeros(1)),  # set with each sweep's points
                title="After a sweep: a measure against the swept β",
                aspect=1.6,
                visible=False,
            )
            self.plot_note = gui.add_markdown("", visible=False)
            self.plot_download = gui.add_button("Download the plot (PNG)", visible=False)
            self.plot_download.on_click(self._download_plot)
        self._plotted: list[tuple[float, BodyMeasures]] = []
        self._drawn: tuple[np.ndarray, np.ndarray, str] | None = None
        """The points the chart shows now and their measure, for the PNG."""
        self._measured: list[tuple[str, Shape, BodyMeasures]] = []
        self._swept_label = ""
        with gui.add_folder("Takes", expand_by_default=False):
            self.take = gui.add_dropdown(
                "Take", (NO_TAKES,), hint="The selected body's last motions, newest first: compare seeds, go back"
            )
            self.take_action = gui.add_button_group("Use take", TAKE_ACTIONS)
        with gui.add_folder("Sweep", expand_by_default=False):
            self.sweep_axis = gui.add_dropdown(
                "Along",
                (*(beta_label(i, name) for i, name in enumerate(self._beta_names)), GENDER_SWEEP),
                hint="One β direction from → to, or the same β as female and as male",
            )
            self.sweep_from = gui.add_slider("From", min=-BETA_RANGE, max=BETA_RANGE, step=0.1, initial_value=-2.0)
            self.sweep_to = gui.add_slider("To", min=-BETA_RANGE, max=BETA_RANGE, step=0.1, initial_value=2.0)
            self.sweep_count = gui.add_slider(
                "Count", min=2, max=max_bodies, step=1, initial_value=3, hint="How many bodies the sweep makes"
            )
            self.sweep = gui.add_button(
                "Generate sweep",
                icon=viser.Icon.ARROWS_HORIZONTAL,
                hint="Replace the bodies by the sweep, generated in one batch",
            )

        on_choice(self.body, "Selected", self._selected, refused=on_refused, order=self._in_order)
        on_choice(self.take, "Take", lambda _: None, refused=on_refused)
        on_choice(self.edit, "Row", on_edit, refused=on_refused)
        on_choice(self.history, "History", on_edit, refused=on_refused)
        for action, command in self.history_keys.items():
            command.on_trigger(lambda _, action=action: on_edit(action))
        self._in_order.on_update(self.gender, lambda value: self._edited(gender=value))
        for index, slider in enumerate(self.betas):
            self._in_order.on_update(slider, lambda value, index=index: self._edited(beta=(index, value)))
        on_choice(
            self.preset,
            "Preset",
            lambda name: self._set_user_shape(self._preset(name).apply(self._shape, self._beta_names)),
            refused=on_refused,
        )
        on_choice(self.tools, "Shape", lambda name: self._set_user_shape(self._tool(name)), refused=on_refused)
        on_choice(self.sweep_axis, "Along", lambda _: self._show_sweep_range(), refused=on_refused)
        on_choice(self.plot_measure, "Plot", lambda _: self._draw_plot(), refused=on_refused)
        self.sweep.on_click(lambda _: self._sweep(on_sweep))
        on_choice(self.take_action, "Use take", lambda action: self._use_take(action, on_take), refused=on_refused)
        self._on_select = on_select
        self._on_refused = on_refused

    def show_bodies(self, rows: Sequence[BodyRow], *, selected: int, shape: Shape, note: str) -> None:
        """List the bodies and load the selected one's shape into the controls (no callbacks fire)."""
        self._rows = list(rows)
        titles = tuple(row.title for row in rows)
        self.body.options = titles
        self.body.value = next(row.title for row in rows if row.uid == selected)
        self.show_shape(shape)
        self.summary.content = note

    def show_lineup(self, lineup: Lineup) -> None:
        """List the lineup's bodies, load the selected one's shape into the controls, list its takes, and
        name what Undo and Redo would do."""
        count = len(lineup)
        steps = [
            f"{what}: {literal(name)}"
            for what, name in (("Undo", lineup.next_undo), ("Redo", lineup.next_redo))
            if name
        ]
        self.history_note.content = f"<small>{' · '.join(steps) or 'Nothing to undo yet.'}</small>"
        takes = lineup.selected_body.takes
        shown = self.take.value
        titles = tuple(take.title(len(takes) - i, names=lineup.beta_names) for i, take in enumerate(takes))
        self.take.options = titles or (NO_TAKES,)
        self.take.value = shown if shown in self.take.options else self.take.options[0]  # a take just used stays
        self.show_bodies(
            [BodyRow(uid=body.uid, title=lineup.title(index, body)) for index, body in enumerate(lineup.bodies)],
            selected=lineup.selected,
            shape=lineup.selected_body.shape,
            note=f"**{count} bod{'y' if count == 1 else 'ies'}** side by side (1 to {self._max_bodies}). "
            "Moving a slider regenerates the selected body under the same condition and noise. Click a body in "
            "the scene to select it. *Randomise* draws β in [−2, 2]; *Reset* sets β = 0.",
        )

    def show_measures(self, rows: Sequence[tuple[str, str, Shape, BodyMeasures]], *, swept_beta: int | None) -> None:
        """The Measures table and, while the row is a β sweep, the chosen measure against that β. Each row
        is (number, title, shape, measures): the table names a body by its number, as the scene labels
        it (a whole title wrapped over four lines of the panel), the CSV by its title."""
        self._measured = [(title, shape, measures) for _, title, shape, measures in rows]
        table = [(number, measures) for number, _, _, measures in rows]
        self.measures.content = measures_table(table) if rows else "Generate a motion to measure it."
        self.measures_download.visible = bool(rows)
        self._plotted = (
            sorted(((shape.betas[swept_beta], measures) for _, _, shape, measures in rows), key=lambda row: row[0])
            if swept_beta is not None
            else []
        )
        if swept_beta is not None:
            self._swept_label = beta_label(swept_beta, self._beta_names[swept_beta])
        self.plot_measure.visible = len(self._plotted) >= 2
        if not self.plot_measure.visible:
            self.plot.visible = self.plot_note.visible = self.plot_download.visible = False
        self._draw_plot()

    def _draw_plot(self) -> None:
        """The chosen measure against the swept β, one point per body that has it.

        Fewer than two points hide the chart behind a note instead: viser's uPlot turns its x scale into
        NaN on an empty series and keeps it so, after which that tab's chart never draws a line again.
        """
        if len(self._plotted) < 2 or self.plot_measure.value not in PLOTTED:
            return
        label = self.plot_measure.value
        points = [(beta, plotted(measures, label)) for beta, measures in self._plotted]
        points = [(beta, value) for beta, value in points if np.isfinite(value)]  # a measure that does not apply
        drawable = len(points) >= 2
        self.plot_note.content = (
            ""
            if drawable
            else f"*{label}* applies to {len(points)} of these {len(self._plotted)} motions: "
            "choose another measure to plot."
        )
        self.plot_note.visible = not drawable
        self.plot.visible = self.plot_download.visible = drawable
        if not drawable:
            return
        xs, ys = np.array([beta for beta, _ in points]), np.array([value for _, value in points])
        self._drawn = (xs, ys, label)
        scales = _plot_scales(xs, ys)
        if self.plot.scales != scales:  # a new range rebuilds the browser's chart: only when the points move
            self.plot.scales = scales
        self.plot.data = (xs, ys)
        series = _plot_series(self._swept_label, label)
        if self.plot.series != series:  # new series rebuild the browser's chart: only when the labels change
            self.plot.series = series
            self.plot.axes = _plot_axes(self._swept_label, label)

    def _download_measures(self, event: viser.GuiEvent) -> None:
        if event.client is not None and self._measured:
            data = measures_csv(self._measured, beta_names=self._beta_names)
            event.client.send_file_download("odoriko_measures.csv", data, save_immediately=True)

    def _download_plot(self, event: viser.GuiEvent) -> None:
        if event.client is not None and self._drawn is not None:
            xs, ys, label = self._drawn
            data = plot_png(
                xs, ys, x_label=self._swept_label, y_label=label, title=f"{label} against {self._swept_label}"
            )
            event.client.send_file_download(
                safe_filename(f"odoriko sweep {label}") + ".png", data, save_immediately=True
            )

    def show_shape(self, shape: Shape) -> None:
        self._shape = shape
        self.gender.value = shape.gender
        for slider, value in zip(self.betas, shape.betas, strict=True):
            slider.value = round(value, 1)

    def swept_beta(self, axis: str) -> int | None:
        """The β index a sweep along `axis` varies (None for the gender sweep)."""
        if axis == GENDER_SWEEP:
            return None
        return [beta_label(i, name) for i, name in enumerate(self._beta_names)].index(axis)

    def sweep_shapes(self, axis: str, start: float, stop: float, count: int, base: Shape) -> list[Shape]:
        """The bodies of a sweep, from the selected body's shape."""
        index = self.swept_beta(axis)
        if index is None:
            return [Shape("female", base.betas), Shape("male", base.betas)]
        return [base.with_beta(index, float(value)) for value in np.linspace(start, stop, count)]

    def _selected(self, title: str) -> None:
        uid = next((row.uid for row in self._rows if row.title == title), None)
        if uid is not None:
            self._on_select(uid)

    def _edited(self, *, gender: object = None, beta: tuple[int, object] | None = None) -> None:
        """One control's value as it arrived, applied to the selected body's shape as it is now: a
        selection handled since the page sent the value has loaded another body's shape."""
        try:
            new_gender = self._shape.gender if gender is None else check_chosen(self.gender, gender, "Gender")
            betas = list(self._shape.betas)
            if beta is not None:
                index, value = beta
                betas[index] = check_within(self.betas[index], value, f"β{index}")
        except ConditionInputError as error:
            self.show_shape(self._shape)  # back to the body's last valid shape
            self._on_refused(str(error))
            return
        self._shape = Shape(gender=new_gender, betas=betas)
        self._on_shape(self._shape)

    def close(self) -> None:
        self._in_order.close()

    def _sweep(self, on_sweep: Callable[[str, float, float, int], None]) -> None:
        try:
            axis = chosen(self.sweep_axis, "Along")
            start, stop = within(self.sweep_from, "From"), within(self.sweep_to, "To")
            count = int(within(self.sweep_count, "Count"))
        except ConditionInputError as error:
            self._on_refused(str(error))
            return
        on_sweep(axis, start, stop, count)

    def _use_take(self, action: str, on_take: Callable[[str, int], None]) -> None:
        if self.take.value in self.take.options and self.take.value != NO_TAKES:
            on_take(action, self.take.options.index(self.take.value))

    def _set_user_shape(self, shape: Shape) -> None:
        self.show_shape(shape)
        self._on_shape(shape)

    def _preset(self, name: str) -> Preset:
        return next(preset for preset in PRESETS if preset.name == name)

    def _tool(self, name: str) -> Shape:
        if name == "Reset":
            return Shape(gender=self._shape.gender)
        betas = np.round(np.random.default_rng().uniform(-2.0, 2.0, NUM_BETAS), 1)
        return Shape(gender=self._shape.gender, betas=betas)

    def _show_sweep_range(self) -> None:
        by_gender = self.sweep_axis.value == GENDER_SWEEP
        for control in (self.sweep_from, self.sweep_to, self.sweep_count):
            control.visible = not by_gender
