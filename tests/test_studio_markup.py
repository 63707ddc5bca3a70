"""User strings the condition panel shows are escaped before viser renders its markdown as HTML."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from odoriko_core.conditions.base import EncodedCondition
from studio.panels.condition_panel import ConditionPanel, MusicTrack

HOSTILE = "<img src=x onerror=alert(1)>.ogg"


def test_an_uploaded_songs_name_is_shown_as_text() -> None:
    encoded = EncodedCondition(
        modality="music",
        tokens=torch.zeros(40, 37),
        mask=torch.ones(40, dtype=torch.bool),
        global_feature=torch.zeros(37),
        frame_rate=20.0,
        extras={"beat_frames": np.array([0, 10]), "tempo_bpm": 120.0},
    )
    panel = SimpleNamespace(music=MusicTrack(name=HOSTILE, path=Path("x.ogg"), encoded=encoded), _tracks={})
    note = ConditionPanel._music_note(panel)
    assert "<img" not in note and r"&lt;img src=x onerror=alert\(1\)&gt;\.ogg" in note


HOSTILE_STRINGS = [
    '<iframe srcdoc="<img src=x onerror=parent.alert(5)>">.npy',
    '<div style="position:fixed;inset:0;z-index:9999">covered</div>',
    "![beacon](http://evil.example/pixel.png) [click](javascript:alert(1))",
    "# heading\n\n<script>alert(1)</script>",
    "**bold** _it_ `code` | table | ~~gone~~",
]


def test_literal_leaves_no_tag_link_or_block_to_open() -> None:
    from studio.server.markup import literal

    for hostile in HOSTILE_STRINGS:
        shown = literal(hostile)
        assert "<" not in shown and ">" not in shown and "\n" not in shown
        assert "](" not in shown and not shown.lstrip().startswith("#")
        for special in "*_`[]()!#|~":
            assert special not in shown.replace(f"\\{special}", "")
