"""The export panel: the selected body or all of them, in every format `odoriko_core.export` writes."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import viser

from odoriko_core.body import BodyModel, Shape
from odoriko_core.export import FORMATS, ExportedFile, export_to_bytes, shape_name
from odoriko_core.export.fbx import blender_executable
from odoriko_core.export.video import DEFAULT_SIZE
from odoriko_core.io import safe_filename
from odoriko_core.motion import MOTION_FPS, MotionClip, resample
from studio.lineup import Lineup
from studio.server.bounds import chosen, on_choice
from studio.server.jobs import JobContext
from studio.server.markup import literal
from studio.tab import Tab

FORMAT_LABELS = {
    "npz": "AMASS .npz (SMPL parameters)",
    "bvh": "BVH (skeleton animation, centimetres)",
    "bvh-m": "BVH in metres (for Blender)",
    "glb": "GLB (animated skinned mesh)",
    "fbx": "FBX (through Blender, for engines)",
    "mp4": "MP4 (rendered video)",
}


def format_label(format: str) -> str:
    label = FORMAT_LABELS.get(format, format)
    if format == "mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        label += " · needs imageio-ffmpeg"
    if format == "fbx" and blender_executable() is None:
        label += " · needs Blender"
    return label


BVH_UNITS = {"bvh": "cm", "bvh-m": "m"}
"""BVH's two units end the file's name: both are .bvh files, which otherwise download under one name."""


def export_name(clips: Sequence[MotionClip], *, condition: str, beta_names: Sequence[str], format: str) -> str:
    """A file name from the condition and, for one body, its shape: "a_person_jumps_female_size_2.0";
    a BVH's unit last ("…_cm", "…_m")."""
    bodies = shape_name(clips[0].shape, names=beta_names) if len(clips) == 1 else f"{len(clips)} bodies"
    unit = BVH_UNITS.get(format, "")
    return safe_filename(f"{condition} {bodies} {unit}")


SKELETON_LABELS = {
    "SMPL": "smpl",
    "Mixamo (mixamorig:, root)": "mixamo",
    "Unreal 5 (Manny, root)": "ue5",
    "Unity Humanoid (root)": "unity",
}
"""The retarget presets of `odoriko_core.export.skeletons`, as the panel lists them."""
VIDEO_SIZES = {"640 × 480": (640, 480), "1280 × 720 (HD)": (1280, 720), "1920 × 1080 (full HD)": (1920, 1080)}
FRAME_RATES = {"20 fps (as made)": None, "24 fps (film, Blender's default)": 24.0, "30 fps": 30.0, "60 fps": 60.0}
"""The file's frame rate: the clips resampled (`motion.resample`), the same duration, for an editor's scene."""


@dataclass(frozen=True)
class ExportChoice:
    """What the Export panel asks for: the format, the video's size, the file's frame rate (None: as made),
    the skeleton preset GLB, BVH and FBX name their bones after, and whether the bodies stay in place."""

    format: str
    size: tuple[int, int] = DEFAULT_SIZE
    fps: float | None = None
    skeleton: str = "smpl"
    in_place: bool = False


@dataclass(frozen=True)
class ExportRequest:
    """What the session hands over: the bodies' clips and models, and how the studio shows them."""

    clips: tuple[MotionClip, ...]
    bodies: tuple[BodyModel, ...]
    condition: str
    """What the clips were made from (their prompt and song, or their upload): the file's name."""
    colours: tuple[tuple[int, int, int], ...]
    labels: tuple[str, ...]
    soundtrack: Path | None
    """The song every clip danced to, for the MP4; None when they differ or there is none."""
    soundtrack_offset_s: float = 0.0
    """Where in the song the clips begin: the in point, when the timeline's range does not start at 0."""


def export_request(
    lineup: Lineup,
    *,
    body_model: Callable[[Shape], BodyModel],
    everyone: bool,
    frames: tuple[int, int] | None = None,
) -> ExportRequest | None:
    """The selected body or the whole row as the studio shows them (colours, labels, song), from the in to
    the out frame of `frames` (None: whole); None when none of them has a motion there. The caller holds
    the tab's lock."""
    start, stop = frames if frames is not None else (0, lineup.num_frames - 1)
    chosen = lineup.bodies if everyone else [lineup.selected_body]
    shown = [
        (lineup.index(body.uid), body, body.clip.slice(start, min(stop + 1, body.clip.num_frames)))
        for body in chosen
        if body.clip is not None and start < body.clip.num_frames
    ]
    if not shown:
        return None
    songs = {body.soundtrack for _, body, _ in shown}
    return ExportRequest(
        clips=tuple(clip for _, _, clip in shown),
        bodies=tuple(body_model(body.shape) for _, body, _ in shown),
        condition=lineup.origin([body for _, body, _ in shown]),
        colours=tuple(body.color for _, body, _ in shown),
        labels=tuple(lineup.label(index, body, in_scene=False) for index, body, _ in shown),
        soundtrack=songs.pop() if len(songs) == 1 else None,
        soundtrack_offset_s=start / MOTION_FPS,
    )


def build_export(
    request: ExportRequest,
    *,
    choice: ExportChoice,
    beta_names: Sequence[str],
    progress: Callable[[float], None] | None = None,
) -> ExportedFile:
    """The download; a chosen frame rate resamples the clips to it first."""
    fps = choice.fps
    clips = list(request.clips) if fps is None else [resample(clip, fps) for clip in request.clips]
    return export_to_bytes(
        clips,
        format=choice.format,
        body_models=list(request.bodies),
        name=export_name(request.clips, condition=request.condition, beta_names=beta_names, format=choice.format),
        size=choice.size,
        skeleton=choice.skeleton,
        in_place=choice.in_place,
        colours=request.colours,
        labels=request.labels,
        soundtrack=request.soundtrack,
        soundtrack_offset_s=request.soundtrack_offset_s,
        progress=progress,
    )


def submit_export(
    tab: Tab,
    request: ExportRequest,
    *,
    choice: ExportChoice,
    beta_names: Sequence[str],
) -> None:
    """Write the file on the job worker, then hand it to the browser as a download. Each frame is a step
    of the queue: Cancel stops the export there, and other tabs' jobs run between frames."""

    def work(context: JobContext) -> ExportedFile:
        return build_export(request, choice=choice, beta_names=beta_names, progress=context.step)

    def done(exported: ExportedFile) -> None:
        tab.client.send_file_download(exported.name, exported.data, save_immediately=True)
        tab.set_status(f"Exported {literal(exported.name)} ({len(exported.data) / 1024:.0f} KiB).")

    tab.submit(("export", tab.key), work, done, f"Exporting {len(request.clips)} clip(s) as {choice.format}")


class ExportPanel:
    """A format choice (with the video's size for MP4) and two download buttons; the session runs the
    export as a job."""

    def __init__(
        self,
        gui: viser.GuiApi,
        *,
        on_export: Callable[[bool], None],
        on_save_project: Callable[[], None],
        on_open_project: Callable[[str, bytes], None],
        on_refused: Callable[[str], None],
    ) -> None:
        """`on_refused` gets the message when a value arrives that no control could have sent."""
        labels = {format_label(format): format for format in FORMATS}
        self.format = gui.add_dropdown("Format", tuple(labels), initial_value=format_label("npz"))
        self.video_size = gui.add_dropdown(
            "Video size",
            tuple(VIDEO_SIZES),
            initial_value=next(iter(VIDEO_SIZES)),
            visible=False,
            hint="Larger videos take longer to render",
        )
        self.frame_rate = gui.add_dropdown(
            "Frame rate",
            tuple(FRAME_RATES),
            initial_value=next(iter(FRAME_RATES)),
            hint="The file's rate: the motion resampled to it, as long as before (an editor's scene rate)",
        )
        self.skeleton = gui.add_dropdown(
            "Skeleton",
            tuple(SKELETON_LABELS),
            initial_value=next(iter(SKELETON_LABELS)),
            hint="GLB, BVH and FBX bone names: SMPL's, or an engine's or retargeter's, with a root bone on the "
            "floor carrying the travel",
        )
        self.in_place = gui.add_checkbox(
            "In place", False, hint="GLB, BVH and FBX: keep each body where its motion began (no travel)"
        )
        self.selected = gui.add_button("Download selected body", icon=viser.Icon.DOWNLOAD)
        self.everyone = gui.add_button("Download all bodies", icon=viser.Icon.DOWNLOAD, color="gray")
        self.note = gui.add_markdown(
            "npz and BVH hold one body each: several come as a .zip. "
            "GLB and MP4 place every body side by side, in its colour here; the MP4 shows each body's "
            "label and carries the song of a dance. **Blender**: import "
            "GLB as it is (one armature per body); for BVH choose *BVH in metres* and, in the importer, "
            "tick *Update Scene FPS* (the clips run at 20 fps; *Frame rate* resamples them to 24, 30 or 60)."
        )
        with gui.add_folder("Project"):
            self.save_project = gui.add_button(
                "Save project",
                icon=viser.Icon.DEVICE_FLOPPY,
                hint="Bodies, clips, condition and song in one .odoriko file",
            )
            self.open_project = gui.add_upload_button(
                "Open project",
                icon=viser.Icon.FOLDER_OPEN,
                mime_type=".odoriko,application/zip",
                hint="A .odoriko file saved here; it replaces the row (Undo brings the row back)",
            )

        def show_size(label: str) -> None:
            self.video_size.visible = labels[label] == "mp4"

        on_choice(self.format, "Format", show_size, refused=on_refused)
        on_choice(self.video_size, "Video size", lambda _: None, refused=on_refused)
        on_choice(self.frame_rate, "Frame rate", lambda _: None, refused=on_refused)
        on_choice(self.skeleton, "Skeleton", lambda _: None, refused=on_refused)
        self.save_project.on_click(lambda _: on_save_project())
        self.open_project.on_upload(
            lambda _: on_open_project(self.open_project.value.name, self.open_project.value.content)
        )
        self._labels = labels
        self.selected.on_click(lambda _: on_export(False))
        self.everyone.on_click(lambda _: on_export(True))

    def choice(self) -> ExportChoice:
        """What the controls ask for; a value outside the lists is a `ConditionInputError`."""
        return ExportChoice(
            format=self._labels[chosen(self.format, "Format")],
            size=VIDEO_SIZES[chosen(self.video_size, "Video size")],
            fps=FRAME_RATES[chosen(self.frame_rate, "Frame rate")],
            skeleton=SKELETON_LABELS[chosen(self.skeleton, "Skeleton")],
            in_place=bool(self.in_place.value),
        )
