"""Shape tokens (conditioning, estimation, placeholder) and the heads that decode the estimation token.

SMPL's hierarchy — gender picks the template, β deforms within it — is mirrored by staged injection
(paper Sec. 3.3): the shape slot enters the multimodal half as the gender token and receives the
β token at the start of the refinement half. The slot's hidden state is carried through both halves,
so in ESTIMATE mode one token sees the whole network before it is decoded.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import torch
from torch import Tensor, nn

from odoriko_core.model.inputs import ShapeBatch, ShapeMode

__all__ = ["ProportionShapeHead", "ShapeHead", "ShapeTokens"]


class ShapeTokens(nn.Module):
    """Per-sample embeddings for the shape slot: what enters the first half and what is added at the second.

    - CONDITION, causal: gender embedding, then β token (raw β -> Linear–SiLU–Linear, the paper's
      "MLP and linear layer").
    - CONDITION, noncausal: one token Linear([gender embedding; β embedding]) for both halves
      (the appendix ablation).
    - ESTIMATE / PLACEHOLDER: a learnable token, then nothing; gender and β are not read (``torch.where``
      selects, so even NaN in those rows cannot reach the output).
    """

    def __init__(self, dim: int, *, num_betas: int, conditioning: Literal["causal", "noncausal"]) -> None:
        super().__init__()
        self.conditioning = conditioning
        self.gender = nn.Embedding(2, dim)
        self.betas = nn.Sequential(nn.Linear(num_betas, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.estimate = nn.Parameter(torch.randn(dim) * 0.02)
        self.placeholder = nn.Parameter(torch.randn(dim) * 0.02)
        if conditioning == "noncausal":
            self.fuse = nn.Linear(2 * dim, dim)

    def forward(self, shape: ShapeBatch) -> tuple[Tensor, Tensor]:
        """Returns (first-half token, refinement-half addition), each (B, D)."""
        given = (shape.mode == ShapeMode.CONDITION)[:, None]
        gender = self.gender(torch.where(given[:, 0], shape.gender, 0))
        betas = self.betas(torch.where(given, shape.betas, 0.0).to(self.estimate.dtype))
        if self.conditioning == "causal":
            first, second = gender, betas
        else:
            first = second = self.fuse(torch.cat([gender, betas], dim=-1))
        unknown = torch.where((shape.mode == ShapeMode.ESTIMATE)[:, None], self.estimate, self.placeholder)
        return torch.where(given, first, unknown), torch.where(given, second, 0.0)


class ShapeHead(nn.Module):
    """Lightweight gender classifier (2 logits) and β regressor on the estimation token."""

    def __init__(self, dim: int, *, num_betas: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.gender = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, 2))
        self.betas = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, num_betas))

    def forward(self, token: Tensor, mode: Tensor) -> tuple[Tensor, Tensor]:
        """(B, D) slot state -> (gender logits (B, 2), β̂ (B, num_betas)); zero outside ESTIMATE rows."""
        estimate = (mode == ShapeMode.ESTIMATE)[:, None]
        token = self.norm(token)
        return torch.where(estimate, self.gender(token), 0.0), torch.where(estimate, self.betas(token), 0.0)


class ProportionShapeHead(nn.Module):
    """Gender logits and β̂ read off the 2D proportions directly, added to the token's (`ShapeHead`).

    The estimation token starts from the proportions but loses much of what they hold on its way through
    the blocks: a logistic regression on the training windows' proportions, reading each held-out clip
    window by window, tells gender for 0.896 of 48 clips where the token's heads get 0.812
    (benchmarks/probes/shape_from_proportions.py). This path keeps it. Its scaling is
    per feature over the training windows whatever the token path's (a LayerNorm across one window's
    features loses what a body's ratios share), and its last layer starts at zero, so a warm start from a
    checkpoint without it begins at exactly that checkpoint's estimate.
    """

    hidden_dim: ClassVar[int] = 64

    def __init__(self, num_proportions: int, *, num_betas: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.BatchNorm1d(num_proportions, affine=False),
            nn.Linear(num_proportions, self.hidden_dim),
            nn.SiLU(),
            nn.Linear(self.hidden_dim, 2 + num_betas),
        )
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)

    def forward(self, proportions: Tensor) -> tuple[Tensor, Tensor]:
        """(B, num_proportions) -> (gender logits (B, 2), β̂ (B, num_betas)), both additions."""
        out = self.net(proportions)
        return out[:, :2], out[:, 2:]
