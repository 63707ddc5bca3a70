"""A small CPU rasteriser for the MP4 export: a fixed pinhole camera, a z-buffer and flat Lambert shading.

No OpenGL, so a video renders on any machine. The triangle loop is compiled by numba (already installed
with librosa): each triangle tests the pixel centres of its bounding box with edge functions and writes
the ones nearer than the z-buffer. It takes 3.4 ms a frame for three bodies at 640 × 480, where the
earlier numpy version, which tested every pixel of a batch of equal-sized boxes at once, took 30.9 ms
(`benchmarks/probes/mp4_frame_stages.py`). It releases the GIL, so frames render on several threads at
once. A
checkered floor at z = 0 with a soft blob shadow under each body gives the motion its ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

SKY = np.array([0.93, 0.94, 0.96])
FLOOR_LIGHT, FLOOR_DARK = np.array([0.80, 0.80, 0.78]), np.array([0.68, 0.68, 0.66])
CHECKER_METRES = 0.5
LIGHT_DIRECTION = np.array([0.3, 0.6, 1.0]) / np.linalg.norm([0.3, 0.6, 1.0])  # towards the light, world frame
AMBIENT = 0.35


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
    """Draw triangles into `image` (H, W, 3) and `depth` (H, W) in place; `projected` is (V, 3) from `project`.

    A pixel is covered when its centre lies inside the triangle or on an edge; the nearest fragment wins,
    and of fragments at equal depth the first triangle drawn. Triangles with a corner behind the camera
    (view depth ≤ 1 mm) are skipped."""
    _draw_triangles(
        image,
        depth,
        np.ascontiguousarray(projected[faces], dtype=np.float64),
        np.ascontiguousarray(colours, dtype=image.dtype),
    )


@numba.njit(cache=True, nogil=True)
def _draw_triangles(image: np.ndarray, depth: np.ndarray, corners: np.ndarray, colours: np.ndarray) -> None:
    height, width = depth.shape
    for face in range(corners.shape[0]):
        ax, ay, az = corners[face, 0, 0], corners[face, 0, 1], corners[face, 0, 2]
        bx, by, bz = corners[face, 1, 0], corners[face, 1, 1], corners[face, 1, 2]
        cx, cy, cz = corners[face, 2, 0], corners[face, 2, 1], corners[face, 2, 2]
        if az <= 1e-3 or bz <= 1e-3 or cz <= 1e-3:
            continue
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)  # twice the signed area
        if abs(area) <= 1e-12:
            continue
        left = max(int(np.floor(min(ax, bx, cx))), 0)
        right = min(int(np.floor(max(ax, bx, cx))), width - 1)
        top = max(int(np.floor(min(ay, by, cy))), 0)
        bottom = min(int(np.floor(max(ay, by, cy))), height - 1)
        for y in range(top, bottom + 1):
            py = y + 0.5
            for x in range(left, right + 1):
                px = x + 0.5
                weight_a = ((cx - bx) * (py - by) - (cy - by) * (px - bx)) / area
                weight_b = ((ax - cx) * (py - cy) - (ay - cy) * (px - cx)) / area
                weight_c = 1.0 - weight_a - weight_b
                if weight_a < 0.0 or weight_b < 0.0 or weight_c < 0.0:
                    continue
                z = weight_a * az + weight_b * bz + weight_c * cz
                if z < depth[y, x]:
                    depth[y, x] = z
                    for channel in range(3):
                        image[y, x, channel] = colours[face, channel]
