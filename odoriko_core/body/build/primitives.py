"""SDF primitives (tapered cones, ellipsoids, rounded boxes, lofts): signed distance, bounding box,
and each point's local coordinates, which carry it along when the primitive changes."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.sparse

from odoriko_core.body.build.constants import MIRROR
from odoriko_core.body.build.joints import scale_about


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimal rotation taking unit vector a onto unit vector b (Rodrigues)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.eye(3)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]) / s
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def rot_y(angle: float) -> np.ndarray:
    """Rotation about y (turns the feet out)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about z (curls the mitten, tilts the ears)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Cone:
    """A tapered capsule ("round cone") from a (radius ra) to b (radius rb): limbs and the neck."""

    a: np.ndarray
    b: np.ndarray
    ra: float
    rb: float

    def sdf(self, p: np.ndarray) -> np.ndarray:
        # Inigo Quilez's exact round-cone distance, vectorised.
        ba = self.b - self.a
        l2 = float(ba @ ba)
        rr = self.ra - self.rb
        a2 = l2 - rr * rr
        pa = p - self.a
        y = pa @ ba
        z = y - l2
        x2 = np.sum((pa * l2 - y[:, None] * ba) ** 2, axis=1)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        far = np.sign(z) * a2 * z2 > k
        near = np.sign(y) * a2 * y2 < k
        side = (np.sqrt(np.maximum(x2 * a2 / l2, 0.0)) + y * rr) / l2 - self.ra
        cap_a = np.sqrt(x2 + y2) / l2 - self.ra
        cap_b = np.sqrt(x2 + z2) / l2 - self.rb
        return np.where(far, cap_b, np.where(near, cap_a, side))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        r = max(self.ra, self.rb)
        return np.minimum(self.a, self.b) - r, np.maximum(self.a, self.b) + r

    def local(self, p: np.ndarray) -> np.ndarray:
        """(u, offset / radius): axial fraction clamped to [0, 1] and the offset from that axis point."""
        ba = self.b - self.a
        u = np.clip(((p - self.a) @ ba) / float(ba @ ba), 0.0, 1.0)
        offset = p - (self.a + u[:, None] * ba)
        radius = self.ra + (self.rb - self.ra) * u
        return np.concatenate([u[:, None], offset / radius[:, None]], axis=1)

    def embed(self, local: np.ndarray, rest: Cone) -> np.ndarray:
        """Place local coordinates taken in `rest` on this cone: same axial fraction, rotated offset."""
        u = local[:, 0]
        d0 = (rest.b - rest.a) / np.linalg.norm(rest.b - rest.a)
        d1 = (self.b - self.a) / np.linalg.norm(self.b - self.a)
        radius = self.ra + (self.rb - self.ra) * u
        offset = (local[:, 1:] @ rotation_between(d0, d1).T) * radius[:, None]
        return self.a + u[:, None] * (self.b - self.a) + offset


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid with half-axes `axes` in the frame `rot` (columns = local axes): head, heel, deltoid."""

    centre: np.ndarray
    axes: np.ndarray
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))

    def sdf(self, p: np.ndarray) -> np.ndarray:
        q = (p - self.centre) @ self.rot
        k0 = np.linalg.norm(q / self.axes, axis=1)
        k1 = np.maximum(np.linalg.norm(q / self.axes**2, axis=1), 1e-12)
        return k0 * (k0 - 1.0) / k1

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        extent = np.abs(self.rot) @ self.axes
        return self.centre - extent, self.centre + extent

    def local(self, p: np.ndarray) -> np.ndarray:
        return ((p - self.centre) @ self.rot) / self.axes

    def embed(self, local: np.ndarray, rest: Ellipsoid) -> np.ndarray:
        return self.centre + (local * self.axes) @ self.rot.T


@dataclass(frozen=True)
class RoundBox:
    """A box with rounded edges (half extents `half`, rounding `radius`): mitten hands and toes."""

    centre: np.ndarray
    half: np.ndarray
    radius: float
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))

    def sdf(self, p: np.ndarray) -> np.ndarray:
        q = np.abs((p - self.centre) @ self.rot) - self.half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.max(q, axis=1), 0.0) - self.radius

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        extent = np.abs(self.rot) @ (self.half + self.radius)
        return self.centre - extent, self.centre + extent

    def local(self, p: np.ndarray) -> np.ndarray:
        return ((p - self.centre) @ self.rot) / (self.half + self.radius)

    def embed(self, local: np.ndarray, rest: RoundBox) -> np.ndarray:
        return self.centre + (local * (self.half + self.radius)) @ self.rot.T


@dataclass(frozen=True)
class Loft:
    """The torso: elliptical sections (half-width a, front depth, back depth, centre z) stacked in y.

    Sections are interpolated monotonically (PCHIP) so the outline has no overshoot; the ends are
    closed by planes rounded with `cap`.
    """

    ys: np.ndarray
    a: np.ndarray
    front: np.ndarray
    back: np.ndarray
    zc: np.ndarray
    cap: float = 0.03

    @functools.cached_property
    def _curves(self) -> scipy.interpolate.PchipInterpolator:
        values = np.stack([self.a, self.front, self.back, self.zc], axis=1)
        return scipy.interpolate.PchipInterpolator(self.ys, values)

    def profile(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        values = self._curves(np.clip(y, self.ys[0], self.ys[-1]))
        return values[:, 0], values[:, 1], values[:, 2], values[:, 3]

    def sdf(self, p: np.ndarray) -> np.ndarray:
        a, front, back, zc = self.profile(p[:, 1])
        dz = p[:, 2] - zc
        b = np.where(dz > 0.0, front, back)
        k0 = np.sqrt((p[:, 0] / a) ** 2 + (dz / b) ** 2)
        k1 = np.maximum(np.sqrt((p[:, 0] / a**2) ** 2 + (dz / b**2) ** 2), 1e-12)
        side = k0 * (k0 - 1.0) / k1
        ends = np.maximum(self.ys[0] - p[:, 1], p[:, 1] - self.ys[-1])
        return smooth_max(side, ends, self.cap)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        a, depth = float(np.max(self.a)), float(np.max(np.maximum(self.front, self.back)))
        zc = float(np.mean(self.zc))
        return np.array([-a, self.ys[0], zc - depth]), np.array([a, self.ys[-1], zc + depth])

    def local(self, p: np.ndarray) -> np.ndarray:
        """(section coordinate, x / a, (z - zc) / depth, overshoot beyond the end sections / end width)."""
        y = p[:, 1]
        t = np.interp(y, self.ys, np.arange(len(self.ys), dtype=np.float64))
        a, front, back, zc = self.profile(y)
        dz = p[:, 2] - zc
        beyond = np.where(y < self.ys[0], y - self.ys[0], np.where(y > self.ys[-1], y - self.ys[-1], 0.0))
        end_a = np.where(y < self.ys[0], self.a[0], self.a[-1])
        return np.stack([t, p[:, 0] / a, dz / np.where(dz > 0.0, front, back), beyond / end_a], axis=1)

    def embed(self, local: np.ndarray, rest: Loft) -> np.ndarray:
        t, beyond = local[:, 0], local[:, 3]
        y = np.interp(t, np.arange(len(self.ys), dtype=np.float64), self.ys)
        a, front, back, zc = self.profile(y)
        end_a = np.where(beyond < 0.0, self.a[0], self.a[-1])
        z = zc + local[:, 2] * np.where(local[:, 2] > 0.0, front, back)
        return np.stack([local[:, 1] * a, y + beyond * end_a, z], axis=1)


Shape = Cone | Ellipsoid | RoundBox | Loft


def ramp(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Smoothstep from 0 at `lo` to 1 at `hi` (constant outside): the blend of every transition."""
    s = np.clip((t - lo) / (hi - lo), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def smooth_max(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Log-sum-exp smooth maximum (a rounded intersection of radius ~k)."""
    return k * np.logaddexp(a / k, b / k)


def mirror_shape(shape: Shape) -> Shape:
    """The same primitive reflected through x = 0."""
    m = np.diag(MIRROR)
    if isinstance(shape, Cone):
        return Cone(shape.a * MIRROR, shape.b * MIRROR, shape.ra, shape.rb)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(shape.centre * MIRROR, shape.axes, m @ shape.rot)
    if isinstance(shape, RoundBox):
        return RoundBox(shape.centre * MIRROR, shape.half, shape.radius, m @ shape.rot)
    raise ValueError("the torso loft is symmetric; it is never mirrored")


def scale_shape(shape: Shape, centre: np.ndarray, s: float) -> Shape:
    """Uniform scaling of a primitive about a point (the size control)."""
    if isinstance(shape, Cone):
        a, b = scale_about(shape.a, centre, s), scale_about(shape.b, centre, s)
        return Cone(a, b, shape.ra * s, shape.rb * s)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(scale_about(shape.centre, centre, s), shape.axes * s, shape.rot)
    if isinstance(shape, RoundBox):
        return RoundBox(scale_about(shape.centre, centre, s), shape.half * s, shape.radius * s, shape.rot)
    return Loft(
        centre[1] + s * (shape.ys - centre[1]),
        shape.a * s,
        shape.front * s,
        shape.back * s,
        centre[2] + s * (shape.zc - centre[2]),
        shape.cap * s,
    )


@dataclass(frozen=True)
class Part:
    """A named primitive with what the rest of the pipeline needs to know about it.

    `rule` names the skinning rule of the vertices it owns, `side` is +1 left / -1 right / 0 centre,
    `edge` is the target edge length of the mesh on it, `foot` marks primitives cut by the sole and
    `tube` names the chain of cones (one limb) that is united tightly before the body's soft union.
    """

    name: str
    shape: Shape
    rule: str
    side: int
    edge: float
    foot: bool = False
    tube: str = ""
