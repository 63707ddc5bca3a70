"""User strings inside viser markdown, which renders raw HTML (scripts included) and markdown syntax.

A prompt, a file name or a song title is data: `literal` makes it display as typed and do nothing else.
HTML specials become entities, so no tag can open; markdown punctuation is backslash-escaped, so no link,
image, emphasis or heading can start; line breaks and other control characters become spaces, so the
string cannot begin a block of its own. Strings that go to plain-text widgets (notifications, labels,
dropdown options) need none of this: React shows those as text.
"""

from __future__ import annotations

import html
import re

__all__ = ["literal"]

_MARKDOWN_SPECIALS = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>])")
_CONTROL = re.compile(r"[\x00-\x1f\x7f\u2028\u2029]+")


def literal(text: str) -> str:
    """`text` as markdown that renders exactly as these characters."""
    flattened = _CONTROL.sub(" ", text)
    return _MARKDOWN_SPECIALS.sub(r"\\\1", html.escape(flattened, quote=True))
