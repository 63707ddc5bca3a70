"""MP4: the clip (or a comparison, side by side) rendered and encoded by ffmpeg, in the studio's colours,
with a label over each body and, for a dance, its song as the soundtrack. The camera is fixed on
everything the bodies reach, unless that leaves a body under `MIN_BODY_SHARE` of the frame's height (a
long walk): then it follows the row's centre (`frame_cameras`).

Frames come from `raster.py` (numpy, no OpenGL) at the clip's frame rate; the full SMPL skinning is used,
pose blend shapes included. ffmpeg is the static binary inside the `imageio-ffmpeg` wheel (the optional
`video` extra); that binary is a GPLv3 build, run as a separate program, never linked.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from odoriko_core.body.model import BodyModel
from odoriko_core.export.placement import Colour, body_colours
from odoriko_core.export.provenance import provenance_json
from odoriko_core.export.raster import Camera, Floor, rasterize, shade_faces
from odoriko_core.motion.clip import MotionClip
from odoriko_core.motion.kinematics import clip_vertices

DEFAULT_SIZE = (640, 480)
MIN_BODY_SHARE = 150 / 480
"""Of the frame's height, the least a body stands tall when a fixed camera frames the whole clip: below
it (150 px of 480) two shapes can no longer be told apart, and the camera follows the row instead."""
FOLLOW_SMOOTHING_S = 1.0
"""The followed row centre is a moving average over this long: steps and sway do not shake the view."""
_SKINNING_CHUNK = 32  # frames skinned at once, to bound memory
_RENDER_THREADS = 4  # frames rasterised at once, at most (and no more than the cores this process may use)


class _Skinned:
    """A clip's world vertices, skinned `_SKINNING_CHUNK` frames at a time as frames are asked for in order:
    memory is one chunk's whatever the clip's length (a 2,400-frame clip's mesh is 400 MB a body)."""

    def __init__(self, clip: MotionClip, body: BodyModel, offset: np.ndarray) -> None:
        self.clip, self.body, self.offset = clip, body, offset
        self._start, self._chunk = -1, np.empty((0, 0, 3))

    def at(self, index: int) -> np.ndarray:
        """(V, 3) the mesh at frame `index` (the last frame past the end)."""
        index = min(index, self.clip.num_frames - 1)
        start = index - index % _SKINNING_CHUNK
        if start != self._start:  # a new array, so frames handed out before stay as they were
            stop = min(start + _SKINNING_CHUNK, self.clip.num_frames)
            self._chunk = clip_vertices(self.clip.slice(start, stop), self.body).numpy() + self.offset
            self._start = start
        return self._chunk[index - start]


LABEL_FONT = Path(__file__).resolve().parents[2] / "assets" / "fonts" / "DejaVuSans.ttf"
"""The labels' font: DejaVu Sans has every glyph a label uses (β, −, é, ▶), which Pillow's bundled
default lacks (each drawn as a box). Bitstream Vera licence, beside it in assets/fonts."""


def label_font(size: int) -> ImageFont.FreeTypeFont:
    """The labels' font at `size` pixels; Pillow's default when the bundled file is missing (an install
    without the repository's assets), whose missing glyphs then show as boxes."""
    if LABEL_FONT.is_file():
        return ImageFont.truetype(str(LABEL_FONT), size=size)
    return ImageFont.load_default(size=size)


def _sample_frames(clip: MotionClip) -> np.ndarray:
    """About twenty frames spread over the clip: what the camera frames."""
    return np.arange(0, clip.num_frames, max(1, clip.num_frames // 20))


def _sampled_vertices(clip: MotionClip, body: BodyModel, offset: np.ndarray) -> np.ndarray:
    """(about 20, V, 3) the mesh at `_sample_frames`, skinned in one call."""
    frames = _sample_frames(clip)
    picked = replace(
        clip, global_orient=clip.global_orient[frames], body_pose=clip.body_pose[frames], transl=clip.transl[frames]
    )
    return clip_vertices(picked, body).numpy() + offset


def label_boxes(
    sizes: Sequence[tuple[float, float]], anchors: np.ndarray, *, gap: float = 4.0
) -> list[tuple[float, float, float, float]]:
    """(left, top, right, bottom) of each label of `sizes` (width, height), centred above its anchor pixel
    (x, y); a label that would cover one already placed moves up above it, so that the labels of bodies
    standing close (six in a row, a long estimated title) stay legible instead of overlapping."""
    boxes: list[tuple[float, float, float, float]] = []
    for (width, height), (x, y) in zip(sizes, anchors, strict=True):
        box = (x - width / 2, y - height - gap, x + width / 2, y - gap)
        while any(
            box[0] < b[2] + gap and b[0] < box[2] + gap and box[1] < b[3] + gap and b[1] < box[3] + gap for b in boxes
        ):
            lowest_top = min(b[1] for b in boxes if box[0] < b[2] + gap and b[0] < box[2] + gap)
            box = (box[0], lowest_top - gap - height, box[2], lowest_top - gap)
        boxes.append(box)
    return boxes


def _draw_labels(image: np.ndarray, labels: Sequence[str], anchors: np.ndarray, *, font_size: int) -> np.ndarray:
    """Each label centred above its anchor pixel (x, y), dark text on a light box, as the studio draws them;
    labels that would overlap are stacked (`label_boxes`)."""
    canvas = Image.fromarray(image)
    draw = ImageDraw.Draw(canvas)
    font = label_font(font_size)
    shown = [
        (label, anchor) for label, anchor in zip(labels, anchors, strict=True) if label and np.isfinite(anchor).all()
    ]
    sizes = []
    for label, _ in shown:
        left, top, right, bottom = draw.multiline_textbbox((0, 0), label, font=font, align="center")
        sizes.append((right - left + 8, bottom - top + 6))  # the box's padding: 4 px a side, 3 px above and below
    for (label, _), box in zip(shown, label_boxes(sizes, np.array([a for _, a in shown]).reshape(-1, 2)), strict=True):
        draw.rounded_rectangle(box, radius=4, fill=(255, 255, 255))
        draw.multiline_text(
            ((box[0] + box[2]) / 2, box[1] + 3), label, font=font, fill=(30, 30, 30), align="center", anchor="ma"
        )
    return np.asarray(canvas)


def frame_count(clips: Sequence[MotionClip]) -> int:
    """Frames of a video of `clips`: at the first clip's rate, as long as the longest."""
    return max(round(clip.duration * clips[0].fps) for clip in clips)


def render_frames(
    clips: Sequence[MotionClip],
    bodies: Sequence[BodyModel],
    *,
    offsets: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
    colours: Sequence[Colour] = (),
    labels: Sequence[str] = (),
) -> Iterator[np.ndarray]:
    """(H, W, 3) uint8 frames at the first clip's rate, as long as the longest clip (shorter ones hold still).

    `colours` are the bodies' sRGB colours (default: the palette in turn); `labels`, when given, one line
    or two over each body."""
    if labels and len(labels) != len(clips):
        raise ValueError(f"got {len(labels)} labels for {len(clips)} clips")
    height = size[1]
    shades = [np.array(colour) / 255.0 for colour in body_colours(len(clips), colours)]
    staged = list(zip(clips, bodies, offsets, strict=True))
    cameras = frame_cameras(clips, bodies, offsets=offsets, size=size)
    fixed_floor = Floor.seen_by(cameras[0]) if all(camera is cameras[0] for camera in cameras) else None
    fps = clips[0].fps
    frames = frame_count(clips)
    skinned = [_Skinned(clip, body, offset) for clip, body, offset in staged]

    def render(posed: list[np.ndarray], camera: Camera) -> np.ndarray:
        floor = fixed_floor if fixed_floor is not None else Floor.seen_by(camera)
        image = floor.with_shadows(np.array([p[:, :2].mean(0) for p in posed]))
        depth = floor.depth.copy()
        for points, body, shade in zip(posed, bodies, shades, strict=True):
            faces, face_colours = shade_faces(points, body.faces, shade, camera)
            rasterize(image, depth, camera.project(points), faces, face_colours)
        pixels = (np.clip(image, 0.0, 1.0) * 255).astype(np.uint8)
        if labels:
            tops = np.array([[*p[:, :2].mean(0), p[:, 2].max() + 0.08] for p in posed])
            pixels = _draw_labels(pixels, labels, camera.project(tops)[:, :2], font_size=max(12, height // 36))
        return pixels

    # Frames are independent and numpy releases the GIL in the rasteriser's array work, so a few render at
    # once; a short window of them is in flight, yielded in order.
    workers = min(len(os.sched_getaffinity(0)), _RENDER_THREADS)
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="mp4-frame") as pool:
        pending: deque[Future[np.ndarray]] = deque()
        for frame in range(frames):  # meshes are looked up here, in order, and rendered in the pool
            posed = [mesh.at(round(frame / fps * mesh.clip.fps)) for mesh in skinned]
            pending.append(pool.submit(render, posed, cameras[frame]))
            if len(pending) > 2 * workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


def frame_cameras(
    clips: Sequence[MotionClip], bodies: Sequence[BodyModel], *, offsets: np.ndarray, size: tuple[int, int]
) -> list[Camera]:
    """The camera of each video frame: one fixed camera on everything the bodies reach, or, when that
    leaves a body under `MIN_BODY_SHARE` of the height, one that frames the row around its centre and
    moves with that centre over the floor (smoothed over `FOLLOW_SMOOTHING_S`)."""
    width, height = size
    staged = list(zip(clips, bodies, offsets, strict=True))
    sampled = [_sampled_vertices(clip, body, offset) for clip, body, offset in staged]
    frames = frame_count(clips)
    fixed = Camera.framing(np.concatenate(sampled).reshape(-1, 3), width=width, height=height)
    if _smallest_body_px(fixed, sampled) >= MIN_BODY_SHARE * height:
        return [fixed] * frames
    fps = clips[0].fps
    centres = np.zeros((frames, 2))
    for clip, offset in zip(clips, offsets, strict=True):
        indices = np.minimum(np.round(np.arange(frames) / fps * clip.fps).astype(int), clip.num_frames - 1)
        centres += (clip.transl[indices, :2] + np.asarray(offset)[:2]) / len(clips)
    window = max(1, round(FOLLOW_SMOOTHING_S * fps)) | 1  # odd: centred
    padded = np.pad(centres, ((window // 2, window // 2), (0, 0)), mode="edge")
    smoothed = np.stack([np.convolve(padded[:, axis], np.ones(window) / window, mode="valid") for axis in range(2)], 1)
    relative = []
    for clip, vertices in zip(clips, sampled, strict=True):
        video_frames = np.minimum(np.round(_sample_frames(clip) / clip.fps * fps).astype(int), frames - 1)
        relative.append(vertices - np.pad(smoothed[video_frames], ((0, 0), (0, 1)))[:, None, :])
    base = Camera.framing(np.concatenate(relative).reshape(-1, 3), width=width, height=height)
    return [replace(base, eye=base.eye + np.array([*centre, 0.0])) for centre in smoothed]


def _smallest_body_px(camera: Camera, sampled: Sequence[np.ndarray]) -> float:
    """The least height in pixels any body stands at over its sampled frames, seen by `camera`."""
    return min(float(np.ptp(camera.project(frame)[:, 1])) for vertices in sampled for frame in vertices)


def _audio_params(soundtrack: Path | None, offset_s: float) -> list[str]:
    if soundtrack is None:
        return []
    if not np.isfinite(offset_s) or offset_s < 0:
        raise ValueError(f"the soundtrack offset must be a non-negative number of seconds, got {offset_s}")
    return ["-af", f"atrim=start={offset_s:.3f},asetpts=PTS-STARTPTS", "-shortest", "-b:a", "128k"]


def write_mp4(
    path: Path,
    clips: Sequence[MotionClip],
    bodies: Sequence[BodyModel],
    *,
    offsets: np.ndarray,
    size: tuple[int, int] = DEFAULT_SIZE,
    colours: Sequence[Colour] = (),
    labels: Sequence[str] = (),
    soundtrack: Path | None = None,
    soundtrack_offset_s: float = 0.0,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Encode the rendered frames as H.264 (yuv420p, browser-playable) into `path`, whatever its suffix;
    `soundtrack` (an audio file ffmpeg reads) is muxed in as AAC from `soundtrack_offset_s`, cut to the
    video's length. `progress` hears the fraction done after each frame, and may raise to stop."""
    if soundtrack is not None and not Path(soundtrack).is_file():
        raise FileNotFoundError(f"soundtrack {soundtrack} not found")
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
        output_params=["-f", "mp4", "-preset", "veryfast", "-movflags", "+faststart"]
        + ["-metadata", f"comment={provenance_json(clips)}"]
        + _audio_params(soundtrack, soundtrack_offset_s),
        audio_path=None if soundtrack is None else str(soundtrack),
        audio_codec=None if soundtrack is None else "aac",
    )
    try:  # started inside: a signal while ffmpeg starts still closes it
        writer.send(None)
        frames = frame_count(clips)
        images = render_frames(clips, bodies, offsets=offsets, size=size, colours=colours, labels=labels)
        for index, image in enumerate(images):
            writer.send(image.tobytes())
            if progress is not None:
                progress((index + 1) / frames)
    finally:
        writer.close()
