"""What the browser sends is checked on the server against the control's own range.

A slider stops at its ends only in the page: over the WebSocket, any number (1e9, NaN) or any string can
arrive as a control's value. Reading a value through `within` or `chosen` turns one that the control
could not have produced into a `ConditionInputError` the tab shows, before it reaches the model.
"""

from __future__ import annotations

import math
from typing import Any

from odoriko_core.conditions.base import ConditionInputError

__all__ = ["chosen", "within"]


def within(control: Any, label: str) -> float:
    """A slider's or number box's value, if it is a finite number inside the control's [min, max]."""
    value = control.value
    low = -math.inf if control.min is None else control.min
    high = math.inf if control.max is None else control.max
    if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
        raise ConditionInputError(f"{label} must be a number from {low:g} to {high:g}, got {value!r}")
    return float(value)


def chosen(control: Any, label: str) -> str:
    """A dropdown's value, if it is one of its options."""
    if control.value not in control.options:
        raise ConditionInputError(f"{label} must be one of {', '.join(control.options)}, got {control.value!r}")
    return control.value
