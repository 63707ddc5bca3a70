"""The held-out draw both evaluation protocols use, and the one call that generates for a held-out clip.

`demo_protocol` (the quick consistency checks) and `results` (the reported tables) each have a config
of their own; this module needs only the fields it names (`HeldoutScan`, `SamplingFields`), so neither
protocol imports the other.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from odoriko_core.body import Shape
from odoriko_core.conditions.base import EncodedCondition
from odoriko_core.data.corpus.generate import HELDOUT_FRACTION, clip_rng, generate_clip
from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.motion import MotionClip

if TYPE_CHECKING:
    from odoriko_core.pipeline import Odoriko

__all__ = ["HeldoutClip", "HeldoutScan", "SamplingFields", "generate_for", "heldout_samples", "sampling_options"]


class HeldoutScan(Protocol):
    """Where the held-out clips are found: a corpus seed and a range of clip indices."""

    corpus_seed: int
    first_index: int
    scan_limit: int


class SamplingFields(Protocol):
    """The sampling settings a protocol generates with."""

    steps: int
    guidance: float
    guidance_min_timestep: int
    shape_guidance: bool
    smoothing: float
    raw: bool


class HeldoutClip(Protocol):
    """What conditions a generation for a held-out clip: a corpus sample or a real dataset's."""

    index: int
    clip: MotionClip
    task: str
    captions: tuple[str, ...] | list[str]
    music_path: Path | str | None
    music_offset_s: float


def heldout_samples(config: HeldoutScan) -> Iterator[CorpusSample]:
    """Held-out corpus clips (split "heldout", index ≥ `first_index`) in index order; either protocol's
    config says where to scan (`corpus_seed`, `first_index`, `scan_limit`)."""
    for index in range(config.first_index, config.first_index + config.scan_limit):
        # The split is the first draw of a clip's stream, so held-out indices are found without generating.
        if clip_rng(config.corpus_seed, index).random() < HELDOUT_FRACTION:
            yield generate_clip(index, seed=config.corpus_seed)


def sampling_options(config: SamplingFields) -> dict[str, Any]:
    """`Odoriko.generate`'s sampling arguments as either protocol's config sets them."""
    return {
        "steps": config.steps,
        "guidance": config.guidance,
        "guidance_min_timestep": config.guidance_min_timestep,
        "shape_guidance": config.shape_guidance,
        "smoothing": config.smoothing,
        "raw": config.raw,
    }


def generate_for(
    model: Odoriko,
    sample: HeldoutClip,
    shapes: list[Shape],
    config: SamplingFields,
    *,
    seed: int | None = None,
    music: EncodedCondition | None = None,
    **options: Any,
) -> list[MotionClip]:
    """Generate for a held-out clip's own condition (its first caption, or its music), as long as the clip,
    with `config`'s steps, guidance and smoothing; `seed` defaults to the clip's index and `options`
    (steps, sampler, num_frames) go to `Odoriko.generate`. Any config with those fields will do."""
    if sample.task == "m2d":
        condition = {"music": music or model.encode_music(sample.music_path, offset_s=sample.music_offset_s)}
    else:
        condition = {"text": sample.captions[0]}
    return model.generate(
        **condition,
        shapes=shapes,
        seed=sample.index if seed is None else seed,
        **{"num_frames": sample.clip.num_frames, **sampling_options(config), **options},
    )
