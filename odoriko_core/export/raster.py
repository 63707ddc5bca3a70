"""A small CPU rasteriser for the MP4 export: a fixed pinhole camera, a z-buffer and flat Lambert shading.

numpy only, no OpenGL, so a video renders on any machine. Triangles are rasterised in batches of equal
bounding-box size: each batch tests every pixel of its boxes at once, then the nearest fragment per pixel
wins. A checkered floor at z = 0 with a soft blob shadow under each body gives the motion its ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SKY = np.array([0.93, 0.94, 0.96])
FLOOR_LIGHT, FLOOR_DARK = np.array([0.80, 0.80, 0.78]), np.array([0.68, 0.68, 0.66])
CHECKER_METRES = 0.5
LIGHT_DIRECTION = np.array([0.3, 0.6, 1.0]) / np.linalg.norm([0.3, 0.6, 1.0])  # towards the light, world frame
AMBIENT = 0.35
_FRAGMENT_BUDGET = 2_000_000  # candidate pixels tested at once


@dataclass(frozen=True)
class Camera:
    """A pinhole camera in the z-up world; `project` maps world points to pixel x, y and view depth."""

    eye: np.ndarray
    rotation: np.ndarray  # rows: right, down, forward (the view frame)
    focal: float
    width: int
    height: int

    @classmethod
    def framing(
        cls, points: np.ndarray, *, width: int, height: int, azimuth_deg: float = 20.0, elevation_deg: float = 12.0
    ) -> Camera:
        """Look at `points` (N, 3) from the front (+y side), far enough that their bounding sphere fits."""
        low, high = points.min(0), points.max(0)
        target, radius = (low + high) / 2, float(np.linalg.norm(high - low)) / 2
        azimuth, elevation = np.radians(azimuth_deg), np.radians(elevation_deg)
        towards_eye = np.array(
            [np.sin(azimuth) * np.cos(elevation), np.cos(azimuth) * np.cos(elevation), np.sin(elevation)]
        )
        vertical_fov = np.radians(40.0)
        half_fov = min(vertical_fov, 2 * np.arctan(np.tan(vertical_fov / 2) * width / height)) / 2
        eye = target + towards_eye * max(radius, 0.5) / np.sin(half_fov) * 0.9
        forward = -towards_eye
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return cls(eye, np.stack((right, down, forward)), height / 2 / np.tan(vertical_fov / 2), width, height)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world -> (..., 3): pixel x, pixel y (down), depth along the view axis."""
        view = (points - self.eye) @ self.rotation.T
        depth = view[..., 2]
        safe = np.where(depth > 1e-6, depth, 1e-6)
        return np.stack(
            (
                self.width / 2 + self.focal * view[..., 0] / safe,
                self.height / 2 + self.focal * view[..., 1] / safe,
                depth,
            ),
            axis=-1,
        )

    def rays(self) -> np.ndarray:
        """(H, W, 3) world directions through pixel centres."""
        x, y = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        view = np.stack(((x - self.width / 2) / self.focal, (y - self.height / 2) / self.focal, np.ones_like(x)), -1)
        return view @ self.rotation


@dataclass(frozen=True)
class Floor:
    """The camera's fixed view of the ground: colour, depth and ground point per pixel, computed once."""

    camera: Camera
    colour: np.ndarray  # (H, W, 3)
    depth: np.ndarray  # (H, W), inf where the sky shows
    ground: np.ndarray  # (H, W, 2) world x, y of the floor point seen (nan for sky)

    @classmethod
    def seen_by(cls, camera: Camera) -> Floor:
        rays = camera.rays()
        with np.errstate(divide="ignore", invalid="ignore"):
            distance = np.where(rays[..., 2] < -1e-6, -camera.eye[2] / rays[..., 2], np.inf)
        hit = camera.eye + rays * np.where(np.isfinite(distance), distance, np.nan)[..., None]
        checker = (np.floor(hit[..., 0] / CHECKER_METRES) + np.floor(hit[..., 1] / CHECKER_METRES)) % 2
        fade = np.exp(-np.nan_to_num(distance, posinf=1e3) / 25.0)[..., None]
        floor = np.where(checker[..., None] == 0, FLOOR_LIGHT, FLOOR_DARK) * fade + SKY * (1 - fade)
        colour = np.where(np.isfinite(distance)[..., None], floor, SKY)
        return cls(camera, colour, distance, hit[..., :2])  # rays have unit view-axis length: distance is depth

    def with_shadows(self, centres_xy: np.ndarray, *, radius: float = 0.35, strength: float = 0.35) -> np.ndarray:
        """The floor colour darkened by a soft disc under each (x, y) in `centres_xy` (N, 2)."""
        image = self.colour.copy()
        square = np.array([[-1, -1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 0]]) * 3 * radius
        for centre in centres_xy:
            # Only the pixels that can see the disc's 3σ square: a full-frame pass per body is the slow part.
            corners = self.camera.project(square + [*centre, 0.0])
            if (corners[:, 2] <= 0).any():
                continue
            left, top = np.clip(np.floor(corners[:, :2].min(0)).astype(int), 0, None)
            right, bottom = np.clip(np.ceil(corners[:, :2].max(0)).astype(int) + 1, None, image.shape[1::-1])
            window = np.s_[top:bottom, left:right]
            squared = np.nan_to_num(((self.ground[window] - centre) ** 2).sum(-1), nan=np.inf)
            image[window] *= 1 - strength * np.exp(-squared / (2 * radius**2))[..., None]
        return image


def shade_faces(
    vertices: np.ndarray, faces: np.ndarray, base_colour: np.ndarray, camera: Camera
) -> tuple[np.ndarray, np.ndarray]:
    """Front faces only, with their flat Lambert colours: returns (faces (F', 3), colours (F', 3))."""
    corners = vertices[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    front = ((camera.eye - corners[:, 0]) * normals).sum(1) > 0
    lambert = AMBIENT + (1 - AMBIENT) * np.clip(normals[front] @ LIGHT_DIRECTION, 0.0, 1.0)
    return faces[front], lambert[:, None] * base_colour


def rasterize(
    image: np.ndarray, depth: np.ndarray, projected: np.ndarray, faces: np.ndarray, colours: np.ndarray
) -> None:
    """Draw triangles into `image` (H, W, 3) and `depth` (H, W) in place; `projected` is (V, 3) from `project`."""
    height, width = depth.shape
    corners = projected[faces]  # (F, 3, 3)
    visible = (corners[..., 2] > 1e-3).all(1)
    low = np.floor(corners[..., :2].min(1)).astype(np.int64)
    high = np.floor(corners[..., :2].max(1)).astype(np.int64)
    visible &= (high[:, 0] >= 0) & (high[:, 1] >= 0) & (low[:, 0] < width) & (low[:, 1] < height)
    low, high = np.maximum(low, 0), np.minimum(high, [width - 1, height - 1])
    size = (high - low).max(1) + 1
    tiers = np.ceil(np.log2(np.maximum(size, 1))).astype(np.int64)
    for tier in np.unique(tiers[visible]):
        side = 2 ** int(tier)
        chosen = np.flatnonzero(visible & (tiers == tier))
        for start in range(0, len(chosen), max(1, _FRAGMENT_BUDGET // side**2)):
            batch = chosen[start : start + max(1, _FRAGMENT_BUDGET // side**2)]
            _draw_batch(image, depth, corners[batch], low[batch], colours[batch], side)


def _draw_batch(
    image: np.ndarray, depth: np.ndarray, corners: np.ndarray, low: np.ndarray, colours: np.ndarray, side: int
) -> None:
    height, width = depth.shape
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="xy"), -1).reshape(-1, 2)
    pixels = low[:, None, :] + grid[None]  # (B, side², 2)
    centres = pixels + 0.5
    a, b, c = corners[:, 0, None, :2], corners[:, 1, None, :2], corners[:, 2, None, :2]
    area = _edge(a, b, c)  # (B, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        weight_a = _edge(b, c, centres) / area
        weight_b = _edge(c, a, centres) / area
    weight_c = 1 - weight_a - weight_b
    inside = (weight_a >= 0) & (weight_b >= 0) & (weight_c >= 0) & (np.abs(area) > 1e-12)
    inside &= (pixels[..., 0] < width) & (pixels[..., 1] < height)
    fragment_depth = (
        weight_a * corners[:, 0, None, 2] + weight_b * corners[:, 1, None, 2] + weight_c * corners[:, 2, None, 2]
    )
    triangle, slot = np.nonzero(inside)
    if triangle.size == 0:
        return
    flat = pixels[triangle, slot, 1] * width + pixels[triangle, slot, 0]
    z = fragment_depth[triangle, slot]
    order = np.lexsort((z, flat))
    flat, z, triangle = flat[order], z[order], triangle[order]
    nearest = np.r_[True, flat[1:] != flat[:-1]]
    flat, z, triangle = flat[nearest], z[nearest], triangle[nearest]
    closer = z < depth.reshape(-1)[flat]
    depth.reshape(-1)[flat[closer]] = z[closer]
    image.reshape(-1, 3)[flat[closer]] = colours[triangle[closer]]


def _edge(start: np.ndarray, end: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Twice the signed area of (start, end, point): the edge function of the rasteriser."""
    return (end[..., 0] - start[..., 0]) * (point[..., 1] - start[..., 1]) - (end[..., 1] - start[..., 1]) * (
        point[..., 0] - start[..., 0]
    )
