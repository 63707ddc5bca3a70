"""Partners for paired-shape training: each corpus clip's performance rendered on another body.

Between two clips of one body the motion varies by far more (another action, timing, music) than
between two bodies doing one thing, so a per-sample loss barely sees what a shape changes. A partner
corpus (`odoriko build-corpus --body-stream N`) holds every clip's performance on a second body: the
same actions, random stream, captions and music. Its motions are encoded here once, beside the
prepared data, and `generation_batch(..., paired=True)` puts each clip and its partner in one batch.

A partner whose captions differ from its clip's is left out: its body changed a counted word (a
heavier body fits fewer squats in the same time), so it no longer performs the same caption.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor

from odoriko_core.body import BodyModel
from odoriko_core.data.sample import DatasetSample
from odoriko_core.model.inputs import Gender
from odoriko_core.motion import encode
from odoriko_core.training.prepared import Partner, PreparedData, read_tensors, write_tensors

logger = logging.getLogger(__name__)

CACHE_NAME = "partners.safetensors"


def _same_performance(clip: DatasetSample, partner: DatasetSample) -> bool:
    return (
        clip.captions == partner.captions
        and clip.clip.num_frames == partner.clip.num_frames
        and clip.music_path == partner.music_path
        and clip.music_offset_s == partner.music_offset_s
    )


def encode_partners(
    samples: Sequence[DatasetSample], partners: Sequence[DatasetSample], *, smpl_dir: Path | None = None
) -> list[Partner | None]:
    """The partner of each sample (None where it performs something else), in the samples' order."""
    if len(samples) != len(partners):
        raise ValueError(f"{len(samples)} samples but {len(partners)} partners: not the same corpus")
    bodies: dict[str, BodyModel] = {}
    result: list[Partner | None] = []
    for sample, partner in zip(samples, partners, strict=True):
        if not _same_performance(sample, partner):
            result.append(None)
            continue
        shape = partner.clip.shape
        if shape.gender not in bodies:
            bodies[shape.gender] = BodyModel.load(shape.gender, smpl_dir=smpl_dir)
        motion, _ = encode(partner.clip, bodies[shape.gender])
        result.append(
            Partner(
                motion=motion.float(),
                gender=int(Gender.MALE if shape.gender == "male" else Gender.FEMALE),
                betas=torch.tensor(shape.betas, dtype=torch.float32),
            )
        )
    kept = sum(p is not None for p in result)
    logger.info("partners: %d of %d samples perform the same captions on another body", kept, len(result))
    return result


def cache_key(corpus: Path, partner_corpus: Path, body_model_id: str) -> str:
    digest = hashlib.sha256()
    for directory in (corpus, partner_corpus):
        digest.update((Path(directory) / "manifest.json").read_bytes())
    return f"{digest.hexdigest()}|{body_model_id}"


def save_partners(partners: Sequence[Partner | None], path: Path, *, key: str) -> None:
    tensors: dict[str, Tensor] = {}
    for i, partner in enumerate(partners):
        if partner is not None:
            tensors[f"p{i}.motion"] = partner.motion
            tensors[f"p{i}.betas"] = partner.betas
            tensors[f"p{i}.gender"] = torch.tensor([partner.gender])
    write_tensors(path, tensors, metadata={"key": key, "count": str(len(partners))})


def load_partners(path: Path, *, key: str) -> list[Partner | None] | None:
    """What `save_partners` wrote, or None when absent or made from other corpora."""
    stored = read_tensors(path, key=key)
    if stored is None:
        return None
    tensors, metadata = stored
    return [
        Partner(motion=tensors[f"p{i}.motion"], gender=int(tensors[f"p{i}.gender"][0]), betas=tensors[f"p{i}.betas"])
        if f"p{i}.motion" in tensors
        else None
        for i in range(int(metadata["count"]))
    ]


def attach_partners(data: PreparedData, partners: Sequence[Partner | None]) -> None:
    """Give each prepared sample its partner (the data's samples and `partners` in the same order)."""
    if len(partners) != len(data.samples):
        raise ValueError(f"{len(partners)} partners for {len(data.samples)} prepared samples")
    for sample, partner in zip(data.samples, partners, strict=True):
        if partner is not None and partner.motion.shape != sample.motion.shape:
            raise ValueError("a partner's motion must have its clip's frames")
        sample.partner = partner
