import math

import pytest
import torch

from odoriko_core import rotations as R


def random_axis_angle(count: int, *, generator: torch.Generator) -> torch.Tensor:
    axis = torch.nn.functional.normalize(torch.randn(count, 3, generator=generator, dtype=torch.float64), dim=-1)
    angle = torch.rand(count, 1, generator=generator, dtype=torch.float64) * math.pi
    # Include the hard cases: exactly 0, tiny, and within 1e-7 of π.
    special = torch.tensor([0.0, 1e-9, 1e-5, math.pi - 1e-7, math.pi - 1e-4, math.pi], dtype=torch.float64)
    angle[: len(special), 0] = special
    return axis * angle


def angle_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    relative = a.transpose(-1, -2) @ b
    cos = ((relative.diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2).clamp(-1, 1)
    return torch.acos(cos)


@pytest.fixture()
def generator() -> torch.Generator:
    return torch.Generator().manual_seed(0)


def test_axis_angle_matrix_round_trip(generator: torch.Generator) -> None:
    axis_angle = random_axis_angle(2000, generator=generator)
    matrix = R.axis_angle_to_matrix(axis_angle)
    back = R.axis_angle_to_matrix(R.matrix_to_axis_angle(matrix))
    assert torch.max(torch.abs(back - matrix)) < 1e-6
    # Away from π the axis-angle itself comes back (at π, v and -v are the same rotation).
    regular = axis_angle.norm(dim=-1) < math.pi - 1e-3
    assert torch.max(torch.abs(R.matrix_to_axis_angle(matrix)[regular] - axis_angle[regular])) < 1e-6


def test_quaternion_round_trips(generator: torch.Generator) -> None:
    axis_angle = random_axis_angle(2000, generator=generator)
    quaternion = R.axis_angle_to_quaternion(axis_angle)
    assert torch.allclose(quaternion.norm(dim=-1), torch.ones(2000, dtype=torch.float64), atol=1e-12)
    matrix = R.quaternion_to_matrix(quaternion)
    assert torch.max(angle_between(R.quaternion_to_matrix(R.matrix_to_quaternion(matrix)), matrix)) < 1e-6
    same = R.standardize_quaternion(quaternion)
    assert torch.max(torch.abs(R.matrix_to_quaternion(matrix) - same)[same[:, 0] > 1e-3]) < 1e-6
    assert torch.max(torch.abs(R.quaternion_to_axis_angle(quaternion) - axis_angle)[:-1]) < 1e-6


def test_rot6d_round_trip_and_convention(generator: torch.Generator) -> None:
    matrix = R.axis_angle_to_matrix(random_axis_angle(500, generator=generator))
    rot6d = R.matrix_to_rot6d(matrix)
    assert torch.equal(rot6d[:, :3], matrix[:, 0]) and torch.equal(rot6d[:, 3:], matrix[:, 1])
    assert torch.max(torch.abs(R.rot6d_to_matrix(rot6d) - matrix)) < 1e-12
    noisy = R.rot6d_to_matrix(rot6d + 0.1 * torch.randn(rot6d.shape, generator=generator, dtype=torch.float64))
    eye = torch.eye(3, dtype=torch.float64).expand_as(noisy)
    assert torch.allclose(noisy @ noisy.transpose(-1, -2), eye, atol=1e-12)
    assert torch.allclose(torch.linalg.det(noisy), torch.ones(500, dtype=torch.float64), atol=1e-12)


def test_known_values() -> None:
    quarter_turn_z = R.axis_angle_to_matrix(torch.tensor([0.0, 0.0, math.pi / 2], dtype=torch.float64))
    assert torch.allclose(
        quarter_turn_z @ torch.tensor([1.0, 0, 0], dtype=torch.float64),
        torch.tensor([0.0, 1, 0], dtype=torch.float64),
        atol=1e-15,
    )
    assert torch.allclose(
        R.rotation_about_z(torch.tensor(math.pi / 2, dtype=torch.float64)), quarter_turn_z, atol=1e-15
    )
    assert torch.allclose(
        R.axis_angle_to_quaternion(torch.tensor([math.pi, 0, 0], dtype=torch.float64)),
        torch.tensor([0.0, 1, 0, 0], dtype=torch.float64),
        atol=1e-15,
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_dtypes_and_batch_shapes(dtype: torch.dtype, generator: torch.Generator) -> None:
    axis_angle = random_axis_angle(24, generator=generator).to(dtype).reshape(2, 3, 4, 3)
    matrix = R.axis_angle_to_matrix(axis_angle)
    assert matrix.shape == (2, 3, 4, 3, 3) and matrix.dtype == dtype
    for converted in (R.matrix_to_axis_angle(matrix), R.matrix_to_quaternion(matrix), R.matrix_to_rot6d(matrix)):
        assert converted.dtype == dtype and converted.shape[:3] == (2, 3, 4)
    tolerance = 1e-5 if dtype == torch.float32 else 1e-10
    assert torch.max(torch.abs(R.axis_angle_to_matrix(R.matrix_to_axis_angle(matrix)) - matrix)) < tolerance


def test_gradients_are_finite_at_zero_and_pi() -> None:
    axis_angle = torch.tensor(
        [[0.0, 0.0, 0.0], [1e-9, 0, 0], [0.0, math.pi - 1e-6, 0.0], [0.3, -0.2, 0.9]],
        dtype=torch.float64,
        requires_grad=True,
    )
    loss = R.matrix_to_axis_angle(R.axis_angle_to_matrix(axis_angle)).sum() + R.axis_angle_to_rot6d(axis_angle).sum()
    loss.backward()
    assert torch.all(torch.isfinite(axis_angle.grad))
    assert torch.autograd.gradcheck(R.axis_angle_to_matrix, (axis_angle[3:].detach().requires_grad_(),))
    rot6d = torch.randn(3, 6, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(R.rot6d_to_matrix, (rot6d,))
    matrix = R.axis_angle_to_matrix(axis_angle[3:].detach()).requires_grad_()
    assert torch.autograd.gradcheck(R.matrix_to_quaternion, (matrix,))


def test_heading_extraction_and_removal(generator: torch.Generator) -> None:
    yaw = (torch.rand(100, generator=generator, dtype=torch.float64) * 2 - 1) * math.pi * 0.999
    upright = torch.tensor(R.SMPL_REST_TO_WORLD, dtype=torch.float64)
    assert torch.allclose(torch.linalg.det(upright), torch.tensor(1.0, dtype=torch.float64))
    tilt = R.axis_angle_to_matrix(
        0.3
        * torch.randn(100, 3, generator=generator, dtype=torch.float64)
        * torch.tensor([1.0, 1.0, 0.0], dtype=torch.float64)
    )
    matrix = R.rotation_about_z(yaw) @ tilt @ upright
    local, angle = R.remove_heading(matrix)
    assert torch.allclose(R.rotation_about_z(angle) @ local, matrix, atol=1e-12)
    assert torch.allclose(R.heading_angle(local), torch.zeros(100, dtype=torch.float64), atol=1e-12)
    flat_forward = R.rotation_about_z(yaw) @ upright @ torch.tensor([0.0, 0, 1], dtype=torch.float64)
    assert torch.allclose(R.heading_angle(R.rotation_about_z(yaw) @ upright), yaw, atol=1e-12)
    assert torch.allclose(flat_forward[:, :2], torch.stack((-torch.sin(yaw), torch.cos(yaw)), -1), atol=1e-12)


def test_bad_shapes_raise() -> None:
    with pytest.raises(ValueError, match="axis_angle"):
        R.axis_angle_to_matrix(torch.zeros(4, 2))
    with pytest.raises(ValueError, match="rot6d"):
        R.rot6d_to_matrix(torch.zeros(4, 5))
