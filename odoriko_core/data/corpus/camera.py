"""Synthetic 2D keypoints for estimation training: the clip seen by a random, plausible camera (the
WHAM recipe of training on projected motion capture).

The camera (OpenCV convention: x right, y down, z forward) stands 0.8–2 m high and 2.5–6 m from the
subject (farther when a long lens would crop the body), looks at the subject's start, and dollies
along with it (a tracking shot plus hand-held shake) without rotating, so one world→camera rotation
serves the whole clip. OpenPose-18 points are SMPL joints plus face landmark vertices, projected with
a 500–1500 px focal length on a 1024² image, then spoiled like a detector's output: Gaussian noise of
σ 2–5 px, low-confidence points with more noise, dropped points and short occlusions (confidence 0,
coordinates 0, as OpenPose writes them), and anything outside the image or behind the camera dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.data.corpus.rig import Pose, Rig
from odoriko_core.skeleton import OPENPOSE18_FROM_LANDMARK, OPENPOSE18_FROM_SMPL_JOINT, OPENPOSE18_NAMES

IMAGE_SIZE = 1024


@dataclass(frozen=True)
class Camera:
    rotation: np.ndarray  # (3, 3) world → camera
    centres: np.ndarray  # (T, 3) camera centre in the world
    focal: float  # px
    principal: tuple[float, float]  # px
    image_size: tuple[int, int] = (IMAGE_SIZE, IMAGE_SIZE)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T, N, 3) world points → (T, N, 2) pixels and (T, N) depth along the optical axis."""
        camera = np.einsum("ij,tnj->tni", self.rotation, points - self.centres[:, None])
        depth = camera[..., 2]
        safe = np.where(depth > 1e-3, depth, 1e-3)
        pixels = self.focal * camera[..., :2] / safe[..., None] + np.asarray(self.principal)
        return pixels, depth


def _look_at(centre: np.ndarray, target: np.ndarray) -> np.ndarray:
    forward = target - centre
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack((right, down, forward))


def random_camera(rng: np.random.Generator, pelvis: np.ndarray, *, height: float, fps: float) -> Camera:
    """A camera framing a body of `height` metres whose pelvis follows (T, 3) `pelvis`."""
    frames = len(pelvis)
    focal = rng.uniform(500.0, 1500.0)
    fit = focal * height * 1.25 / (0.9 * IMAGE_SIZE)  # the whole body fits with a margin
    distance = max(rng.uniform(2.5, 6.0), fit)
    azimuth = rng.uniform(-np.pi, np.pi)
    start = np.array([pelvis[0, 0], pelvis[0, 1], 0.0])
    centre = start + np.array([distance * np.sin(azimuth), distance * np.cos(azimuth), rng.uniform(0.8, 2.0)])
    target = start + np.array([0.0, 0.0, rng.uniform(0.45, 0.6) * height])
    rotation = _look_at(centre, target)
    follow = rng.uniform(0.7, 1.0)
    track = pelvis[:, :2] - pelvis[0, :2]
    kernel = np.ones(9) / 9.0
    smooth = np.stack([np.convolve(np.pad(track[:, k], 4, mode="edge"), kernel, mode="valid") for k in (0, 1)], 1)
    t = np.arange(frames) / fps
    shake = np.stack(
        [
            sum(
                rng.uniform(0.003, 0.012) * np.sin(2 * np.pi * rng.uniform(0.3, 2.0) * t + rng.uniform(0, 6.3))
                for _ in range(2)
            )
            for _ in range(3)
        ],
        axis=1,
    )
    centres = centre + np.concatenate((follow * smooth, np.zeros((frames, 1))), axis=1) + shake
    principal = (IMAGE_SIZE / 2 + rng.normal(0.0, 8.0), IMAGE_SIZE / 2 + rng.normal(0.0, 8.0))
    return Camera(rotation=rotation, centres=centres, focal=float(focal), principal=principal)


def openpose_points(rig: Rig, pose: Pose) -> np.ndarray:
    """(T, 18, 3) world positions of the OpenPose-18 keypoints; NaN where the body lacks a landmark."""
    points = np.full((pose.positions.shape[0], len(OPENPOSE18_NAMES), 3), np.nan)
    for index, name in enumerate(OPENPOSE18_NAMES):
        if name in OPENPOSE18_FROM_SMPL_JOINT:
            points[:, index] = pose.positions[:, OPENPOSE18_FROM_SMPL_JOINT[name]]
    if rig.face_names:
        face = rig.skin(pose, rig.face)
        for k, landmark in enumerate(rig.face_names):
            name = next(n for n, mark in OPENPOSE18_FROM_LANDMARK.items() if mark == landmark)
            points[:, OPENPOSE18_NAMES.index(name)] = face[:, k]
    return points


def detections(rng: np.random.Generator, camera: Camera, points: np.ndarray) -> np.ndarray:
    """(T, 18, 3) pixel x, y and confidence, with detector-like noise and dropouts."""
    frames, count = points.shape[:2]
    pixels, depth = camera.project(np.nan_to_num(points))
    sigma = rng.uniform(2.0, 5.0)
    confidence = np.clip(rng.normal(rng.uniform(0.75, 0.95), 0.05, size=(frames, count)), 0.35, 1.0)
    weak = rng.random((frames, count)) < rng.uniform(0.02, 0.1)
    confidence[weak] = rng.uniform(0.05, 0.3, size=int(weak.sum()))
    noise = rng.normal(0.0, sigma, size=(frames, count, 2)) * np.where(weak, 3.0, 1.0)[..., None]
    pixels = pixels + noise
    missing = rng.random((frames, count)) < rng.uniform(0.0, 0.04)
    for _ in range(int(rng.integers(0, 3))):  # short occlusions of one point
        point, start = int(rng.integers(count)), int(rng.integers(frames))
        missing[start : start + int(rng.integers(5, 16)), point] = True
    width, height = camera.image_size
    outside = (pixels[..., 0] < 0) | (pixels[..., 0] >= width) | (pixels[..., 1] < 0) | (pixels[..., 1] >= height)
    missing |= outside | (depth <= 0.1) | np.isnan(points[..., 0])
    result = np.concatenate((pixels, confidence[..., None]), axis=-1)
    result[missing] = 0.0
    return result.astype(np.float32)
