"""MP4: the clip (or a comparison, side by side) rendered from a fixed camera and encoded by ffmpeg.

Frames come from `raster.py` (numpy, no OpenGL) at the clip's frame rate; the full SMPL skinning is used,
pose blend shapes included. ffmpeg is the static binary inside the `imageio-ffmpeg` wheel (the optional
`video` extra); that binary is a GPLv3 build, run as a separate program, never linked.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from odoriko_core.body.model import BodyModel
from odoriko_core.export.placement import BODY_COLOURS
from odoriko_core.export.raster import Camera, Floor, rasterize, shade_faces
from odoriko_core.motion.clip import MotionClip
from odoriko_core.motion.kinematics import clip_vertices

DEFAULT_SIZE = (640, 480)
_SKINNING_CHUNK = 32  # frames skinned at once, to bound memory


def _world_vertices(clip: MotionClip, body: BodyModel, offset: np.ndarray) -> np.ndarray:
    chunks = [
        clip_vertices(clip.slice(start, min(start + _SKINNING_CHUNK, clip.num_frames)), body).numpy()
        for start in range(0, clip.num_frames, _SKINNING_CHUNK)
    ]
    return np.concatenate(chunks) + offset


def render_frames(
    clips: Sequence[MotionClip],
    bodies: Sequence[BodyModel],
    *,
    offsets: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
) -> Iterator[np.ndarray]:
    """(H, W, 3) uint8 frames at the first clip's rate, as long as the longest clip (shorter ones hold still)."""
    width, height = size
    vertices = [_world_vertices(clip, body, offset) for clip, body, offset in zip(clips, bodies, offsets, strict=True)]
    camera = Camera.framing(
        np.concatenate([v[:: max(1, len(v) // 20)].reshape(-1, 3) for v in vertices]), width=width, height=height
    )
    floor = Floor.seen_by(camera)
    fps = clips[0].fps
    frames = max(round(clip.duration * fps) for clip in clips)
    for frame in range(frames):
        posed = [v[min(round(frame / fps * clip.fps), len(v) - 1)] for v, clip in zip(vertices, clips, strict=True)]
        image = floor.with_shadows(np.array([p[:, :2].mean(0) for p in posed]))
        depth = floor.depth.copy()
        for index, (points, body) in enumerate(zip(posed, bodies, strict=True)):
            faces, colours = shade_faces(points, body.faces, np.array(BODY_COLOURS[index % len(BODY_COLOURS)]), camera)
            rasterize(image, depth, camera.project(points), faces, colours)
        yield (np.clip(image, 0.0, 1.0) * 255).astype(np.uint8)


def write_mp4(
    path: Path,
    clips: Sequence[MotionClip],
    bodies: Sequence[BodyModel],
    *,
    offsets: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
) -> None:
    """Encode the rendered frames as H.264 (yuv420p, browser-playable) into `path`, whatever its suffix."""
    try:
        import imageio_ffmpeg
    except ImportError as error:
        raise RuntimeError(
            "MP4 export needs the packaged ffmpeg of imageio-ffmpeg (a dependency of odoriko-studio): "
            "pip install imageio-ffmpeg"
        ) from error
    writer = imageio_ffmpeg.write_frames(
        str(path),
        size,
        fps=clips[0].fps,
        codec="libx264",
        macro_block_size=1,
        output_params=["-f", "mp4", "-preset", "veryfast", "-movflags", "+faststart"],
    )
    writer.send(None)
    try:
        for image in render_frames(clips, bodies, offsets=offsets, size=size):
            writer.send(image.tobytes())
    finally:
        writer.close()
