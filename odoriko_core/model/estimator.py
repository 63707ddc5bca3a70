"""The lightweight estimation module (appendix A): video/keypoints-to-motion in the 142-d representation.

It is a smaller refinement-only SAMT: no text, so no multimodal half; the keypoint adapter is added to
the motion tokens, the pooled keypoints form the global condition, and an estimation token is decoded
to gender logits and β̂. It reuses the generator's blocks, adapters and heads. The estimation token
starts from the window's 2D body proportions (`proportions.py`), a departure from the paper explained
there; with `proportion_shape_head` the proportions also reach the shape estimate directly
(`ProportionShapeHead`).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from odoriko_core.model.blocks import RefinementBlock
from odoriko_core.model.conditioning import AlignedModality
from odoriko_core.model.config import EstimatorConfig
from odoriko_core.model.inputs import ConditionBatch, ShapeBatch, ShapeMode, check_denoiser_inputs
from odoriko_core.model.layers import AdaLNSingle, MLPAdapter, MotionEmbedding, MotionHead, TimestepEmbedder
from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.model.patches import token_mask
from odoriko_core.model.proportions import NUM_PROPORTIONS, keypoint_proportions
from odoriko_core.model.shape_tokens import ProportionShapeHead, ShapeHead

__all__ = ["EstimationModule"]


class EstimationModule(nn.Module):
    """Token layout [global, estimation token, motion_1 … motion_T]; every sample is in ESTIMATE mode.

    Estimation is never guided (w = 1, paper appendix C), so it has no null condition: a batch with a
    dropped sample or one without keypoints is rejected rather than silently mis-conditioned.
    """

    def __init__(self, config: EstimatorConfig) -> None:
        super().__init__()
        self.config = config
        dim = config.latent_dim
        self.motion_in = MotionEmbedding(
            config.motion_dim, dim, max_frames=config.max_frames, frames_per_token=config.frames_per_token
        )
        self.timestep = TimestepEmbedder(dim)
        self.keypoints = AlignedModality(config.keypoint_dim, dim, frames_per_token=config.frames_per_token)
        self.estimate = nn.Parameter(torch.randn(dim) * 0.02)
        # The ratios differ far less between bodies than between segments (hip width is a small fraction of
        # the torso, a shin most of it), so they are standardised before the adapter: per feature over the
        # training windows ("batch"), or across one window's features ("layer", the older checkpoints'),
        # which also removes what a body's ratios share.
        scale: nn.Module = (
            nn.BatchNorm1d(NUM_PROPORTIONS, affine=False)
            if config.proportion_norm == "batch"
            else nn.LayerNorm(NUM_PROPORTIONS, elementwise_affine=False)
        )
        self.proportions = nn.Sequential(scale, MLPAdapter(NUM_PROPORTIONS, dim))
        self.modulation = AdaLNSingle(dim)
        self.blocks = nn.ModuleList(
            RefinementBlock(dim, config.ff_dim, num_heads=config.num_heads, dropout=config.dropout)
            for _ in range(config.num_blocks)
        )
        self.motion_out = MotionHead(dim, config.motion_dim, frames_per_token=config.frames_per_token)
        self.shape_head = ShapeHead(dim, num_betas=config.num_betas)
        self.proportion_shape = (
            ProportionShapeHead(NUM_PROPORTIONS, num_betas=config.num_betas) if config.proportion_shape_head else None
        )

    def forward(
        self,
        x_t: Tensor,
        timesteps: Tensor,
        *,
        conditions: ConditionBatch,
        shape: ShapeBatch,
        frame_mask: Tensor,
    ) -> DenoiserOutput:
        """x_t (B, T, 142), timesteps (B,), keypoints in ``conditions``, ``shape`` all ESTIMATE."""
        check_denoiser_inputs(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)
        if conditions.keypoints is None or not bool(
            conditions.has_keypoints.all() & ~conditions.drop.any() & (shape.mode == ShapeMode.ESTIMATE).all()
        ):
            raise ValueError("the estimator needs keypoints for every sample, no dropout, and ESTIMATE mode")
        frames, pooled = self.keypoints(conditions.keypoints, frame_mask=frame_mask, present=conditions.has_keypoints)
        cond = self.timestep(timesteps) + pooled
        mod = self.modulation(cond)
        motion = self.motion_in(x_t, frame_mask) + frames
        proportions = keypoint_proportions(conditions.keypoints, frame_mask)
        estimate = self.estimate + self.proportions(proportions)
        prefix = torch.stack([cond, estimate], dim=1).to(motion.dtype)
        h = torch.cat([prefix, motion], dim=1)
        motion_mask = token_mask(frame_mask, self.config.frames_per_token)
        key_mask = torch.cat([motion_mask.new_ones(motion_mask.shape[0], 2), motion_mask], dim=1)
        for block in self.blocks:
            h = block(h, key_mask=key_mask, mod=mod)
        gender_logits, betas = self.shape_head(h[:, 1], shape.mode)
        if self.proportion_shape is not None:
            gender_shift, betas_shift = self.proportion_shape(proportions)
            gender_logits, betas = gender_logits + gender_shift, betas + betas_shift
        return DenoiserOutput(x0=self.motion_out(h[:, 2:], frame_mask), gender_logits=gender_logits, betas=betas)
