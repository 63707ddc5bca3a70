"""Where a file came from, written into every format: each body's condition (prompt, song and offset,
seed, sampler, steps, guidance), the weights' digest, the software's version and the body's licence
note, all of which the pipeline records in a clip's metadata (`Odoriko.provenance`).

One record, `{"odoriko": [metadata of body 1, ...]}`, as JSON on a single line of ASCII: it goes into a
BVH comment, an MP4's `comment` tag and a glTF asset's `extras`; the npz keeps the same metadata as its
own arrays. A user's prompt cannot end the line or the comment: JSON escapes every control character.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from odoriko_core.motion.clip import MotionClip

__all__ = ["BVH_COMMENT", "provenance_json", "provenance_record", "read_provenance"]

BVH_COMMENT = "# odoriko "
"""How the BVH's provenance line starts: after HIERARCHY, where Blender's importer and most readers pass
over a line they do not know."""


def provenance_record(clips: Sequence[MotionClip]) -> dict[str, list[dict[str, str]]]:
    """Each body's metadata without its empty fields (a dance's prompt, a text motion's song): glTF
    writers drop empty strings, and a missing field reads the same."""
    return {"odoriko": [{key: value for key, value in clip.metadata.items() if value != ""} for clip in clips]}


def provenance_json(clips: Sequence[MotionClip]) -> str:
    return json.dumps(provenance_record(clips), ensure_ascii=True, sort_keys=True, separators=(",", ":"))


def read_provenance(text: str) -> list[dict[str, str]]:
    """Each body's record back from `provenance_json`'s text; a `ValueError` if it is not one."""
    try:
        record = json.loads(text)
        bodies = record["odoriko"]
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ValueError("not an Odoriko provenance record") from error
    if not isinstance(bodies, list) or not all(isinstance(body, dict) for body in bodies):
        raise ValueError("not an Odoriko provenance record")
    return bodies
