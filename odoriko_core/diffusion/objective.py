"""The training objective (paper Sec. 3.4): masked x0 L2 plus shape supervision in ESTIMATE mode, and
optionally MDM's velocity term (Tevet et al. 2023, Eq. 3) on the features' frame-to-frame change.

The velocity term is not in the paper. The demo generator, trained on x0 L2 alone, made dances nearly
three times as jerky as the corpus that sped up around the beat frames instead of settling on them: a
short bump that temporal smoothing removes, driven in part by the one-frame beat and onset flags of the
music features and amplified by guidance (docs/training-notebook.md). x0 L2 charges a blip of size e once, e²;
the velocity term charges it again on both sides, which a smooth error barely pays.

The speed term is not in the paper either: (‖Δx̂0‖ − ‖Δx0‖)² per frame pair, the norm over the features.
It charges *when* the motion is fast or slow whatever the move, which x0 L2 weighs only as much as the
move's exact pose: a model that cannot fit a corpus of dances can still learn to slow into the beat.

The paired-shape term is not in the paper either (`paired_difference_loss`): for one performance on two
bodies, denoised from the same noise at the same timestep, the difference of the two predictions
against the difference of the two targets. x0 L2 sees a body's effect on the motion only beside the far
larger variance between performances; this term sees nothing else.

The foot term is not in the paper either (`foot_step_loss`), though MDM's geometric losses are its kin:
the feet's world steps, read off both vectors through the body's skeleton, against each other. x0 L2
charges a hip or knee angle by its 6D distance whatever it does to the foot; a gait's timing is *when*
each foot plants and lifts, which that per-joint error barely sees (the demo generator's stride times
vary 0.26–0.29 against the corpus's 0.03). A planted foot's target step is zero, so this also charges
sliding."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from odoriko_core.model.inputs import ShapeBatch, ShapeMode
from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.motion.feature_kinematics import joint_steps
from odoriko_core.skeleton import FOOT_JOINTS

__all__ = ["diffusion_loss", "foot_step_loss", "paired_difference_loss", "shape_loss"]


def diffusion_loss(
    prediction: DenoiserOutput,
    *,
    x0: Tensor,
    frame_mask: Tensor,
    shape: ShapeBatch,
    feature_mask: Tensor | None = None,
    lambda_betas: float = 0.1,
    lambda_gender: float = 0.1,
    lambda_velocity: float = 0.0,
    lambda_speed: float = 0.0,
) -> dict[str, Tensor]:
    """Loss terms for one batch.

    Per sample: L = mean over valid (frame, feature) entries of (x0 − x̂0)², plus λ_v times the mean over
    valid consecutive frame pairs of (Δx0 − Δx̂0)², Δ the change to the next frame, plus λ_s times the mean
    over those pairs of (‖Δx̂0‖ − ‖Δx0‖)², the norm over the valid features, plus, for ESTIMATE
    samples only, λ_β‖β − β̂‖² + λ_g·CE(g, ĝ) (λ = 0 in CONDITION / PLACEHOLDER mode, as in the paper).
    ``total`` is the batch mean of that per-sample sum, so every sample weighs the same whatever its
    length. ``velocity`` and ``speed`` are the unweighted batch means of their terms, and ``betas`` and
    ``gender`` the unweighted means over the ESTIMATE samples (0 if none), for logging. ``feature_mask``
    (B, D) or (D,) bool excludes features a dataset does not supply.
    """
    if prediction.x0.shape != x0.shape or frame_mask.shape != x0.shape[:2]:
        raise ValueError("prediction, target and frame_mask shapes disagree")
    mask = frame_mask[..., None].expand_as(x0)
    if feature_mask is not None:
        mask = mask & (feature_mask if feature_mask.dim() == 2 else feature_mask[None])[:, None, :]
    error = prediction.x0.float() - x0.float()
    squared = torch.where(mask, error**2, 0.0)
    per_sample = squared.sum(dim=(1, 2)) / mask.sum(dim=(1, 2)).clamp_min(1)
    pair_mask = mask[:, 1:] & mask[:, :-1]
    velocity_squared = torch.where(pair_mask, (error[:, 1:] - error[:, :-1]) ** 2, 0.0)
    velocity = velocity_squared.sum(dim=(1, 2)) / pair_mask.sum(dim=(1, 2)).clamp_min(1)
    speed = _speed_error(prediction.x0.float(), x0.float(), pair_mask)

    shape_terms = shape_loss(prediction, shape=shape, lambda_betas=lambda_betas, lambda_gender=lambda_gender)
    return {
        "diffusion": per_sample.mean(),
        "velocity": velocity.mean(),
        "speed": speed.mean(),
        "betas": shape_terms["betas"],
        "gender": shape_terms["gender"],
        "total": (per_sample + lambda_velocity * velocity + lambda_speed * speed).mean() + shape_terms["total"],
    }


def paired_difference_loss(prediction: Tensor, target: Tensor, frame_mask: Tensor) -> Tensor:
    """Mean over pairs of the mean over valid (frame, feature) entries of ((x̂0_a − x̂0_b) − (x0_a − x0_b))²,
    rows a = i and b = i + B/2 of a paired batch; a frame counts where both rows are valid."""
    if prediction.shape != target.shape or prediction.shape[0] % 2:
        raise ValueError("a paired batch holds an even number of rows and matching prediction and target")
    half = prediction.shape[0] // 2
    error = (prediction[:half].float() - prediction[half:].float()) - (target[:half].float() - target[half:].float())
    valid = (frame_mask[:half] & frame_mask[half:])[..., None].expand_as(error)
    per_pair = torch.where(valid, error**2, 0.0).sum(dim=(1, 2)) / valid.sum(dim=(1, 2)).clamp_min(1)
    return per_pair.mean()


def foot_step_loss(prediction: Tensor, target: Tensor, rest_joints: Tensor, frame_mask: Tensor) -> Tensor:
    """Per sample: mean over valid frame pairs and the four foot joints (ankles, toe bases) of the squared
    distance (m²) between their predicted and their target step to the next frame.

    prediction, target: (B, T, ≥136) raw features; rest_joints: (B, 22, 3), each row's body."""
    if prediction.shape != target.shape or frame_mask.shape != target.shape[:2]:
        raise ValueError("prediction, target and frame_mask shapes disagree")
    feet = list(FOOT_JOINTS)
    predicted, wanted = (joint_steps(x.float(), rest_joints)[:, :, feet] for x in (prediction, target))
    error = predicted - wanted
    pairs = frame_mask[:, 1:] & frame_mask[:, :-1]
    squared = torch.where(pairs, error.square().sum(dim=-1).mean(dim=-1), 0.0)
    return squared.sum(dim=1) / pairs.sum(dim=1).clamp_min(1)


def _speed_error(prediction: Tensor, target: Tensor, pair_mask: Tensor) -> Tensor:
    """Per sample: mean over valid frame pairs of (‖Δx̂0‖ − ‖Δx0‖)², norms over the valid features."""

    def speed(x: Tensor) -> Tensor:
        change = torch.where(pair_mask, x[:, 1:] - x[:, :-1], 0.0)
        return (change.square().sum(dim=-1) + 1e-8).sqrt()  # the epsilon keeps the gradient finite at rest

    valid_pairs = pair_mask.any(dim=-1)
    squared = torch.where(valid_pairs, (speed(prediction) - speed(target)) ** 2, 0.0)
    return squared.sum(dim=1) / valid_pairs.sum(dim=1).clamp_min(1)


def shape_loss(
    prediction: DenoiserOutput, *, shape: ShapeBatch, lambda_betas: float = 0.1, lambda_gender: float = 0.1
) -> dict[str, Tensor]:
    """λ_β‖β − β̂‖² + λ_g·CE(g, ĝ) per ESTIMATE sample (0 for the others), averaged over the batch as
    ``total``; ``betas`` and ``gender`` are the unweighted means over the ESTIMATE samples (0 if none)."""
    estimate = shape.mode == ShapeMode.ESTIMATE
    if prediction.gender_logits is None or prediction.betas is None:
        if bool(estimate.any()):
            raise ValueError("ESTIMATE samples need a denoiser with shape heads")
        zero = prediction.x0.new_zeros((), dtype=torch.float32)
        return {"betas": zero, "gender": zero, "total": zero}
    betas_error = torch.where(estimate, ((prediction.betas.float() - shape.betas.float()) ** 2).sum(dim=-1), 0.0)
    gender_error = torch.where(
        estimate, F.cross_entropy(prediction.gender_logits.float(), shape.gender, reduction="none"), 0.0
    )
    count = estimate.sum().clamp_min(1)
    return {
        "betas": betas_error.sum() / count,
        "gender": gender_error.sum() / count,
        "total": (lambda_betas * betas_error + lambda_gender * gender_error).mean(),
    }
