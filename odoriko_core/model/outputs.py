"""The denoiser output shared by the models, the guidance wrapper, the samplers and the objective."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

__all__ = ["DenoiserOutput"]


@dataclass(frozen=True)
class DenoiserOutput:
    """x̂0 prediction and, from denoisers with shape heads, the shape estimates.

    The Odoriko models always fill the heads (rows not in ESTIMATE mode are zero) so that every
    parameter takes part in every step, which DistributedDataParallel requires without
    ``find_unused_parameters``; generic denoisers (tests, toys) leave them None.
    """

    x0: Tensor
    """(B, T, D) predicted clean motion, zero at padded frames."""
    gender_logits: Tensor | None = None
    """(B, 2) logits over (female, male)."""
    betas: Tensor | None = None
    """(B, num_betas) predicted β."""
