"""Rotation conversions on batched tensors (any leading shape, float32 or float64, differentiable).

Conventions (see DESIGN.md):
- 6D is the first two *rows* of the rotation matrix (PyTorch3D, MDM, EDGE).
- Quaternions are (w, x, y, z) with w >= 0 on output, so each rotation has one representative.
- Heading is the yaw about world +z. A heading of 0 means the body's forward axis points along +y.

Every conversion is safe at angle 0 (no NaN in value or gradient) and accurate near angle π, where the
naive trace formula loses all precision.
"""

from __future__ import annotations

import torch

# SMPL bodies look along +z of their own frame (their rest pose is y-up, facing +z).
SMPL_FORWARD_AXIS = (0.0, 0.0, 1.0)

# Rotation taking SMPL's rest frame (y up, facing +z) to the world standing upright with heading 0
# (z up, facing +y): the global_orient of a body standing at the canonical start.
SMPL_REST_TO_WORLD = ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0))

_SMALL_ANGLE = 1e-4


def _check_last_dims(tensor: torch.Tensor, expected: tuple[int, ...], name: str) -> None:
    if tuple(tensor.shape[-len(expected) :]) != expected:
        raise ValueError(f"{name} must end in shape {expected}, got {tuple(tensor.shape)}")


def matrix_to_rot6d(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): keep the first two rows."""
    _check_last_dims(matrix, (3, 3), "matrix")
    return matrix[..., :2, :].reshape(*matrix.shape[:-2], 6)


def rot6d_to_matrix(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt, so any network output maps to a proper rotation."""
    _check_last_dims(rot6d, (6,), "rot6d")
    first = torch.nn.functional.normalize(rot6d[..., :3], dim=-1)
    second_raw = rot6d[..., 3:]
    second = torch.nn.functional.normalize(second_raw - (first * second_raw).sum(-1, keepdim=True) * first, dim=-1)
    third = torch.linalg.cross(first, second, dim=-1)
    return torch.stack((first, second, third), dim=-2)


def axis_angle_to_quaternion(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 4) wxyz."""
    _check_last_dims(axis_angle, (3,), "axis_angle")
    angle = torch.linalg.vector_norm(axis_angle, dim=-1, keepdim=True)
    small = angle < _SMALL_ANGLE
    safe_angle = torch.where(small, torch.ones_like(angle), angle)
    # sin(θ/2)/θ, with its Taylor series where θ is tiny so the gradient stays finite.
    sin_half_over_angle = torch.where(small, 0.5 - angle**2 / 48.0, torch.sin(safe_angle / 2) / safe_angle)
    return torch.cat((torch.cos(angle / 2), axis_angle * sin_half_over_angle), dim=-1)


def quaternion_to_axis_angle(quaternion: torch.Tensor) -> torch.Tensor:
    """(..., 4) wxyz -> (..., 3), angle in [0, π]."""
    _check_last_dims(quaternion, (4,), "quaternion")
    quaternion = standardize_quaternion(torch.nn.functional.normalize(quaternion, dim=-1))
    w, xyz = quaternion[..., :1], quaternion[..., 1:]
    sin_half = torch.linalg.vector_norm(xyz, dim=-1, keepdim=True)
    small = sin_half < _SMALL_ANGLE
    safe_sin_half = torch.where(small, torch.ones_like(sin_half), sin_half)
    angle = 2.0 * torch.atan2(sin_half, w)
    # θ / sin(θ/2) → 2/w (1 - s²/(3w²)) as s = sin(θ/2) → 0.
    scale = torch.where(small, 2.0 / w * (1.0 - sin_half**2 / (3.0 * w**2)), angle / safe_sin_half)
    return xyz * scale


def standardize_quaternion(quaternion: torch.Tensor) -> torch.Tensor:
    """Pick the representative with w >= 0 (q and -q are the same rotation)."""
    return torch.where(quaternion[..., :1] < 0, -quaternion, quaternion)


def quaternion_to_matrix(quaternion: torch.Tensor) -> torch.Tensor:
    """(..., 4) wxyz -> (..., 3, 3); the input need not be unit length."""
    _check_last_dims(quaternion, (4,), "quaternion")
    w, x, y, z = torch.unbind(torch.nn.functional.normalize(quaternion, dim=-1), dim=-1)
    rows = (
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    )
    return torch.stack(rows, dim=-1).reshape(*quaternion.shape[:-1], 3, 3)


def matrix_to_quaternion(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 4) wxyz, by Shepperd's method: divide by the largest of the four candidates."""
    _check_last_dims(matrix, (3, 3), "matrix")
    m = matrix
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # 4·q_i² for i in (w, x, y, z); clamped so sqrt's gradient stays finite.
    four_q_squared = torch.stack(
        (1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22), dim=-1
    )
    four_q = torch.sqrt(torch.clamp(four_q_squared, min=1e-12))
    # Row i: the quaternion scaled by 4·q_i, computed from the off-diagonal terms.
    candidates = torch.stack(
        (
            torch.stack(
                (
                    four_q_squared[..., 0],
                    m[..., 2, 1] - m[..., 1, 2],
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] - m[..., 0, 1],
                ),
                dim=-1,
            ),
            torch.stack(
                (
                    m[..., 2, 1] - m[..., 1, 2],
                    four_q_squared[..., 1],
                    m[..., 1, 0] + m[..., 0, 1],
                    m[..., 0, 2] + m[..., 2, 0],
                ),
                dim=-1,
            ),
            torch.stack(
                (
                    m[..., 0, 2] - m[..., 2, 0],
                    m[..., 1, 0] + m[..., 0, 1],
                    four_q_squared[..., 2],
                    m[..., 2, 1] + m[..., 1, 2],
                ),
                dim=-1,
            ),
            torch.stack(
                (
                    m[..., 1, 0] - m[..., 0, 1],
                    m[..., 2, 0] + m[..., 0, 2],
                    m[..., 2, 1] + m[..., 1, 2],
                    four_q_squared[..., 3],
                ),
                dim=-1,
            ),
        ),
        dim=-2,
    ) / (2.0 * four_q[..., :, None])
    best = four_q_squared.argmax(dim=-1)
    chosen = torch.gather(candidates, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    return standardize_quaternion(torch.nn.functional.normalize(chosen, dim=-1))


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3)."""
    return quaternion_to_matrix(axis_angle_to_quaternion(axis_angle))


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3); through the quaternion, which stays accurate near π."""
    return quaternion_to_axis_angle(matrix_to_quaternion(matrix))


def axis_angle_to_rot6d(axis_angle: torch.Tensor) -> torch.Tensor:
    return matrix_to_rot6d(axis_angle_to_matrix(axis_angle))


def rot6d_to_axis_angle(rot6d: torch.Tensor) -> torch.Tensor:
    return matrix_to_axis_angle(rot6d_to_matrix(rot6d))


def rotation_about_z(angle: torch.Tensor) -> torch.Tensor:
    """(...,) yaw angles -> (..., 3, 3) rotations about +z."""
    cos, sin = torch.cos(angle), torch.sin(angle)
    zero, one = torch.zeros_like(angle), torch.ones_like(angle)
    return torch.stack((cos, -sin, zero, sin, cos, zero, zero, zero, one), dim=-1).reshape(*angle.shape, 3, 3)


def heading_angle(
    matrix: torch.Tensor, *, forward_axis: tuple[float, float, float] = SMPL_FORWARD_AXIS
) -> torch.Tensor:
    """Yaw of the rotated forward axis about world +z; 0 when it points along +y, positive counter-clockwise.

    Undefined only when the forward axis points straight up or down; atan2 then returns 0.
    """
    _check_last_dims(matrix, (3, 3), "matrix")
    forward = matrix @ torch.tensor(forward_axis, dtype=matrix.dtype, device=matrix.device)
    return torch.atan2(-forward[..., 0], forward[..., 1])


def remove_heading(
    matrix: torch.Tensor, *, forward_axis: tuple[float, float, float] = SMPL_FORWARD_AXIS
) -> tuple[torch.Tensor, torch.Tensor]:
    """Split R = Rz(α) · R_local; returns (R_local, α), where R_local's forward axis lies in the y-z plane."""
    angle = heading_angle(matrix, forward_axis=forward_axis)
    return rotation_about_z(-angle) @ matrix, angle


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Map angles to (-π, π]."""
    return torch.atan2(torch.sin(angle), torch.cos(angle))


def quaternion_multiply(first: torch.Tensor, second: torch.Tensor) -> torch.Tensor:
    """(..., 4) wxyz Hamilton product `first · second`, returned as computed (not standardised)."""
    _check_last_dims(first, (4,), "first")
    _check_last_dims(second, (4,), "second")
    w1, x1, y1, z1 = torch.unbind(first, dim=-1)
    w2, x2, y2, z2 = torch.unbind(second, dim=-1)
    return torch.stack(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ),
        dim=-1,
    )


def quaternion_conjugate(quaternion: torch.Tensor) -> torch.Tensor:
    """The inverse of a unit quaternion."""
    _check_last_dims(quaternion, (4,), "quaternion")
    return quaternion * torch.tensor((1.0, -1.0, -1.0, -1.0), dtype=quaternion.dtype, device=quaternion.device)


def quaternion_apply(quaternion: torch.Tensor, vector: torch.Tensor) -> torch.Tensor:
    """Rotate (..., 3) vectors by unit (..., 4) wxyz quaternions: q v q*, in the expanded form."""
    _check_last_dims(vector, (3,), "vector")
    xyz = quaternion[..., 1:]
    twice_cross = 2.0 * torch.linalg.cross(xyz, vector, dim=-1)
    return vector + quaternion[..., :1] * twice_cross + torch.linalg.cross(xyz, twice_cross, dim=-1)


def quaternion_between(source: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The unit quaternion of the shortest rotation taking direction `source` to direction `target`
    (undefined for opposite directions, where any half-turn would do)."""
    _check_last_dims(source, (3,), "source")
    _check_last_dims(target, (3,), "target")
    axis = torch.linalg.cross(source, target, dim=-1)
    scale = torch.sqrt((source**2).sum(-1, keepdim=True) * (target**2).sum(-1, keepdim=True))
    w = scale + (source * target).sum(-1, keepdim=True)
    return torch.nn.functional.normalize(torch.cat((w, axis), dim=-1), dim=-1)
