"""A training run's settings, checked where a bad value would otherwise fail deep in a step."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["LOW_NOISE_TIMESTEPS", "TrainConfig"]

LOW_NOISE_TIMESTEPS = 6
"""t = 0…5 of 50: inputs so nearly clean (noise variance at most 0.04 in the normalised features) that
the x0 error there is set by what the network loses of its input, not by the noise."""


@dataclass(frozen=True)
class TrainConfig:
    """Defaults follow the paper (appendix B) where it speaks; the rest are stated choices."""

    steps: int = 10_000
    batch_size: int = 32
    """Generation samples (t2m + m2d) per step, over all ranks."""
    estimation_batch_size: int = 16
    """Keypoints-to-motion samples per step, over all ranks (0 trains the generator only)."""
    learning_rate: float = 1e-4
    lr_decay_steps: int = 0
    """The last this many of `steps` lower the learning rate linearly to zero (a warmup-stable-decay
    schedule without the warmup; 0 keeps it constant). A run that accumulates across sessions stays at
    the peak rate, so any later session can still continue it, and cools down once, at its end."""
    adam_betas: tuple[float, float] = (0.9, 0.9999)
    weight_decay: float = 0.01
    ema_decay: float = 0.9999
    """The paper's 0.9999. EMA warms up as min(decay, (1 + s) / (10 + s)), so short runs still average
    recent weights rather than the initialisation."""
    grad_clip: float = 1.0
    condition_drop_probability: float = 0.1
    placeholder_probability: float = 0.1
    music_only_probability: float = 0.5
    """A captioned dance trains without its caption this often (see `generation_batch`)."""
    text_token_drop_probability: float = 0.0
    """Each caption token but the first is masked out this often (0: the paper). With every token kept the
    demo generator takes the action from the token stream alone: with only the first token left, 23 of 24
    held-out walks stood still (docs/training-notebook.md), and a held-out verb there is a word it never saw."""
    shape_loss_weight: float = 1.0
    """λ_β = λ_g for the shape heads, trained on the pure-noise readout pass only. The paper's 0.1 left the
    gender loss at chance (0.69) for 400 steps of the demo run; the readout is the heads' only signal."""
    velocity_loss_weight: float = 0.0
    """λ_v of MDM's velocity term on both networks' x0 (`diffusion_loss`); 0 is the paper's objective."""
    speed_loss_weight: float = 0.0
    """λ_s of the speed term on both networks' x0 (`diffusion_loss`); 0 is the paper's objective."""
    music_high_noise_probability: float = 0.0
    """A generation sample with music draws its timestep from the upper half of the schedule this often
    (0 is the paper's uniform draw). At high t, x_t no longer shows the beat and only the music can, while
    at lower t the noisy input still carries the target's timing. Run 7 of the demo tested it (p = 0.5)
    and the beat did not improve (docs/training-notebook.md)."""
    low_noise_probability: float = 0.0
    """A sample draws its timestep from the lowest noise levels (t < `LOW_NOISE_TIMESTEPS`) this often (0
    is the paper's uniform draw). Their x0 loss is a hundredth of the top levels', so a uniform draw
    barely trains them: the demo generator's x0 error there stays at about 0.01 whatever the noise, worse
    than returning its input at t ≤ 1 (`benchmarks/probes/x0_error_floor.py`), and the sampler's last step
    hands that error to every sample. Run 8 of the demo (docs/training-notebook.md) used 0.5. Applied after
    `music_high_noise_probability`."""
    paired_shape_weight: float = 0.0
    """λ of the paired-shape term (`paired_difference_loss`); above 0, every generation batch is half
    clips and half their partners (`training.partners`), each pair denoised from one noise and timestep.
    0 is the paper's objective and draws batches exactly as before."""
    foot_step_loss_weight: float = 0.0
    """λ of the foot term on the generator's x0 (`foot_step_loss`, in m² per frame pair); 0 is the paper's
    objective."""
    dance_fraction: float | None = None
    """Share of music-to-dance samples in each generation batch; None draws uniformly from the t2m and
    m2d samples together, so the data's own mix (the corpus is 20 % dance) decides."""
    estimation_min_frames: int = 16
    estimation_max_frames: int = 64
    """The paper trains estimation on 16-frame windows; longer ones let β be read off more of the motion."""
    train_only: tuple[str, ...] = ()
    """Parameter-name prefixes to train (empty: all), e.g. ("estimator.shape_head",): the shape heads learn
    on their readout while every other weight, and so the motion, stays as it was. The frozen layers run as
    at inference (no dropout, BatchNorm statistics kept)."""
    seed: int = 0
    log_every: int = 10
    save_every: int = 500

    def __post_init__(self) -> None:
        """Ranges checked where a bad value would otherwise fail deep in a step (a zero `save_every`
        divides by zero, a zero batch builds an empty tensor) or quietly train nothing."""
        for name in ("paired_shape_weight", "foot_step_loss_weight"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {getattr(self, name)}")
        if self.paired_shape_weight > 0 and self.batch_size % 2:
            raise ValueError(
                f"a paired batch holds clips and their partners: batch_size must be even, got {self.batch_size}"
            )
        for name in ("steps", "log_every", "save_every", "estimation_min_frames"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if min(self.batch_size, self.estimation_batch_size) < 0 or self.batch_size + self.estimation_batch_size < 1:
            raise ValueError(
                "batch_size and estimation_batch_size must be >= 0, and one of them >= 1 (0 trains the other "
                f"network alone), got {self.batch_size} and {self.estimation_batch_size}"
            )
        if self.estimation_max_frames < self.estimation_min_frames:
            raise ValueError("estimation_max_frames must be >= estimation_min_frames")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"learning_rate must be a positive number, got {self.learning_rate}")
        probabilities = (
            "condition_drop_probability",
            "placeholder_probability",
            "music_only_probability",
            "text_token_drop_probability",
            "music_high_noise_probability",
            "low_noise_probability",
        )
        for name in probabilities:
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0 <= self.lr_decay_steps <= self.steps:
            raise ValueError(f"lr_decay_steps must be in [0, steps={self.steps}], got {self.lr_decay_steps}")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in [0, 1), got {self.ema_decay}")
        if not isinstance(self.train_only, tuple) or not all(
            isinstance(prefix, str) and prefix for prefix in self.train_only
        ):
            raise ValueError(f"train_only must hold non-empty parameter-name prefixes, got {self.train_only!r}")

    def to_dict(self) -> dict[str, object]:
        return asdict(self)
