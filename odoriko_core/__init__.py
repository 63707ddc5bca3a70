"""Odoriko: a shape-aware multimodal diffusion model for human motion."""

__version__ = "0.1.0"
