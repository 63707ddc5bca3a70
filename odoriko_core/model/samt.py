"""The Shape-Aware Motion Transformer (SAMT): Odoriko's x0-predicting diffusion backbone (paper Sec. 3.3).

Token layout of the motion stream: [global, shape slot, motion_1 … motion_N] ("global" only with
``use_global_token``), each motion token holding ``frames_per_token`` frames (`patches.py`). First
half: MM-DiT blocks where this stream and the text tokens attend jointly. Second half: refinement
blocks over the motion stream alone, after the β token is added to the shape slot. Every block is
adaLN-modulated by the same vector that forms the global token: timestep embedding + global condition.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from odoriko_core.model.blocks import MultimodalBlock, RefinementBlock
from odoriko_core.model.conditioning import ConditionEmbedder
from odoriko_core.model.config import SAMTConfig
from odoriko_core.model.inputs import ConditionBatch, ShapeBatch, check_denoiser_inputs
from odoriko_core.model.layers import AdaLNSingle, MotionEmbedding, MotionHead, TimestepEmbedder
from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.model.patches import token_mask
from odoriko_core.model.shape_tokens import ShapeHead, ShapeTokens

__all__ = ["ShapeAwareMotionTransformer"]


class ShapeAwareMotionTransformer(nn.Module):
    def __init__(self, config: SAMTConfig) -> None:
        super().__init__()
        self.config = config
        dim, ff = config.latent_dim, config.ff_dim
        self.motion_in = MotionEmbedding(
            config.motion_dim, dim, max_frames=config.max_frames, frames_per_token=config.frames_per_token
        )
        self.timestep = TimestepEmbedder(dim)
        self.conditions = ConditionEmbedder(config)
        self.shape_tokens = ShapeTokens(dim, num_betas=config.num_betas, conditioning=config.shape_conditioning)
        self.modulation = AdaLNSingle(dim)
        last = config.num_multimodal_blocks - 1
        self.multimodal_blocks = nn.ModuleList(
            MultimodalBlock(dim, ff, num_heads=config.num_heads, dropout=config.dropout, text_output=i < last)
            for i in range(config.num_multimodal_blocks)
        )
        self.refinement_blocks = nn.ModuleList(
            RefinementBlock(dim, ff, num_heads=config.num_heads, dropout=config.dropout)
            for _ in range(config.num_refinement_blocks)
        )
        self.motion_out = MotionHead(dim, config.motion_dim, frames_per_token=config.frames_per_token)
        self.shape_head = ShapeHead(dim, num_betas=config.num_betas)

    def forward(
        self,
        x_t: Tensor,
        timesteps: Tensor,
        *,
        conditions: ConditionBatch,
        shape: ShapeBatch,
        frame_mask: Tensor,
    ) -> DenoiserOutput:
        """x_t (B, T, motion_dim), timesteps (B,) long, frame_mask (B, T) bool (False = padding)."""
        check_denoiser_inputs(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)
        embedded = self.conditions(conditions, frame_mask=frame_mask)
        cond = self.timestep(timesteps) + embedded.global_vector
        mod = self.modulation(cond)
        first_shape, second_shape = self.shape_tokens(shape)

        prefix = [cond, first_shape] if self.config.use_global_token else [first_shape]
        slot = len(prefix) - 1
        motion = self.motion_in(x_t, frame_mask) + embedded.frames
        h = torch.cat([torch.stack(prefix, dim=1).to(motion.dtype), motion], dim=1)
        motion_mask = token_mask(frame_mask, self.config.frames_per_token)
        key_mask = torch.cat([motion_mask.new_ones(motion_mask.shape[0], len(prefix)), motion_mask], dim=1)

        text: Tensor | None = embedded.text
        for block in self.multimodal_blocks:
            h, text = block(h, text, motion_mask=key_mask, text_mask=embedded.text_mask, mod=mod)
        h = torch.cat([h[:, :slot], h[:, slot : slot + 1] + second_shape[:, None], h[:, slot + 1 :]], dim=1)
        for block in self.refinement_blocks:
            h = block(h, key_mask=key_mask, mod=mod)

        gender_logits, betas = self.shape_head(h[:, slot], shape.mode)
        return DenoiserOutput(
            x0=self.motion_out(h[:, slot + 1 :], frame_mask), gender_logits=gender_logits, betas=betas
        )
