"""The top of the panel that stays in view: the status line, the progress bar and the transport.

viser's control panel scrolls as one column, so the status line and Play left the view at the foot of
the Bodies or Sampling controls. viser has no pinned region, so a style sheet (in an HTML element of
the pinned folder itself) makes that folder `position: sticky` at the top of the panel's scroll area.
Sticky positioning needs every element between it and the scrolling one not to scroll on its own;
viser 1.1 wraps the panel's column in `overflow: hidden` elements, which the rule turns into
horizontal clipping only (`overflow-x: clip`) with `min-width: 0`, so that wide content (a table, the
sweep plot) is still clipped and cannot widen the column (without it the plot grew a little every
frame). The rules find the folder by the marker it contains (`:has`), not by viser's generated class
names. `tests/test_studio_e2e.py` checks in Chromium that Play stays in view with the panel scrolled
down to the sweep plot.
"""

from __future__ import annotations

import viser

MARKER_ID = "odoriko-pinned"
_STYLE = f"""<span id="{MARKER_ID}"></span><style>
div:has(#{MARKER_ID}):not(.mantine-ScrollArea-viewport):not(.mantine-ScrollArea-root) {{
  overflow-x: clip !important; overflow-y: visible !important; min-width: 0;
}}
.mantine-Paper-root:has(#{MARKER_ID}) {{
  position: sticky; top: 6px; z-index: 10;
  background: var(--mantine-color-body); box-shadow: 0 -8px 0 var(--mantine-color-body);
}}
</style>"""


def add_pinned_folder(gui: viser.GuiApi, label: str, *, visible: bool = True) -> viser.GuiFolderHandle:
    """A folder that stays at the top of the panel while the rest scrolls; add to it with `with folder:`."""
    folder = gui.add_folder(label, expand_by_default=True, visible=visible)
    with folder:
        gui.add_html(_STYLE)
    return folder
