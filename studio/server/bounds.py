"""What the browser sends is checked on the server against the control's own range or options.

A slider stops at its ends and a dropdown offers its list only in the page: over the WebSocket, any number
(1e9, NaN) or any string can arrive as a control's value. Reading a value through `within` or `chosen`
turns one that the control could not have produced into a `ConditionInputError` the tab shows, before it
reaches the model; `on_choice` does the same for a dropdown or button group that acts when it changes,
and puts a refused dropdown back to its last valid value, so the tab stays as it was.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import viser

from odoriko_core.conditions.base import ConditionInputError
from studio.server.arrival import ArrivalOrder

__all__ = ["MAX_SEED_IN_STUDIO", "check_chosen", "check_within", "chosen", "on_choice", "shown", "within"]

MAX_SEED_IN_STUDIO = 2**31 - 1
"""The Seed box's largest value; a body's own noise seed is at most this too, so their sum stays a seed."""


def shown(value: object) -> str:
    """A value as a refusal quotes it: short, whatever its size (str() of a 5,000-digit int raises)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"a {value.bit_length()}-bit integer"
    if isinstance(value, str) and len(value) > 80:
        return repr(value[:80]) + "…"
    return repr(value)[:80]


def check_within(control: Any, value: object, label: str) -> float:
    """`value` as a float, if it is a finite number inside the control's [min, max]."""
    low = -math.inf if control.min is None else control.min
    high = math.inf if control.max is None else control.max
    if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
        raise ConditionInputError(f"{label} must be a number from {low:g} to {high:g}, got {shown(value)}")
    return float(value)


def within(control: Any, label: str) -> float:
    """A slider's or number box's value, if it is a finite number inside the control's [min, max]."""
    return check_within(control, control.value, label)


def chosen(control: Any, label: str) -> str:
    """A dropdown's or button group's value, if it is one of its options."""
    return check_chosen(control, control.value, label)


def check_chosen(control: Any, value: object, label: str) -> str:
    """`value`, if it is one of the control's options."""
    if value not in control.options:
        raise ConditionInputError(f"{label} must be one of {', '.join(control.options)}, got {shown(value)}")
    return value  # type: ignore[return-value]


def on_choice(
    control: Any,
    label: str,
    handler: Callable[[str], None],
    *,
    refused: Callable[[str], None],
    from_client_only: bool = False,
    order: ArrivalOrder | None = None,
) -> None:
    """Call `handler` with the value each time `control` (a dropdown, or a button group when clicked) takes
    one of its options; `from_client_only` ignores the values the server sets itself. Any other value is
    refused: `refused` gets the message, the handler never sees it, and a dropdown shows its last valid
    value again without calling the handler for it. With `order`, the page's values are handled in the
    order they arrived, each as it arrived (and the server's own are ignored)."""
    last = control.value
    reverting = False

    def changed(event: viser.GuiEvent | None, arrived: object = None) -> None:
        nonlocal last, reverting
        if reverting:
            return
        try:
            value = check_chosen(control, control.value if event is not None else arrived, label)
        except ConditionInputError as error:
            if not isinstance(control, viser.GuiButtonGroupHandle) and last in control.options:
                reverting = True
                try:
                    control.value = last
                finally:
                    reverting = False
            refused(str(error))
            return
        last = value
        if not from_client_only or event is None or event.client is not None:
            handler(value)

    def set_by_server(event: viser.GuiEvent) -> None:
        nonlocal last
        if event.client is None and not reverting and control.value in control.options:
            last = control.value

    if order is not None:
        order.on_update(control, lambda value: changed(None, value))
        control.on_update(set_by_server)  # the value a refusal puts back
    elif isinstance(control, viser.GuiButtonGroupHandle):
        control.on_click(changed)
    else:
        control.on_update(changed)
