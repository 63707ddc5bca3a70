"""The export panel: the selected body or all of them, in every format `odoriko_core.export` writes."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence

import viser

from odoriko_core.body import BodyModel
from odoriko_core.export import FORMATS, ExportedFile, export_to_bytes
from odoriko_core.io import safe_filename
from odoriko_core.motion import MotionClip
from studio.jobs import JobContext
from studio.markup import literal
from studio.tab import Tab

FORMAT_LABELS = {
    "npz": "AMASS .npz (SMPL parameters)",
    "bvh": "BVH (skeleton animation, centimetres)",
    "bvh-m": "BVH in metres (for Blender)",
    "glb": "GLB (animated skinned mesh)",
    "mp4": "MP4 (rendered video)",
}


def format_label(format: str) -> str:
    label = FORMAT_LABELS.get(format, format)
    if format == "mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        label += " · needs imageio-ffmpeg"
    return label


def export_name(clips: Sequence[MotionClip], *, condition: str, beta_names: Sequence[str]) -> str:
    """A file name from the condition and, for one body, its shape: "a_person_jumps_female_size_2.0"."""
    if len(clips) == 1:
        summary = clips[0].shape.summary(names=beta_names).replace("·", "").replace("β = 0", "beta0")
        return safe_filename(f"{condition} {summary}")
    return safe_filename(f"{condition} {len(clips)} bodies")


def build_export(
    clips: Sequence[MotionClip], *, format: str, bodies: Sequence[BodyModel], condition: str, beta_names: Sequence[str]
) -> ExportedFile:
    return export_to_bytes(
        list(clips),
        format=format,
        body_models=list(bodies),
        name=export_name(clips, condition=condition, beta_names=beta_names),
    )


def submit_export(
    tab: Tab,
    clips: Sequence[MotionClip],
    *,
    format: str,
    bodies: Sequence[BodyModel],
    condition: str,
    beta_names: Sequence[str],
) -> None:
    """Write the file on the job worker, then hand it to the browser as a download."""

    def work(context: JobContext) -> ExportedFile:
        return build_export(clips, format=format, bodies=bodies, condition=condition, beta_names=beta_names)

    def done(exported: ExportedFile) -> None:
        tab.client.send_file_download(exported.name, exported.data, save_immediately=True)
        tab.set_status(f"Exported {literal(exported.name)} ({len(exported.data) / 1024:.0f} KiB).")

    tab.submit(("export", tab.key), work, done, f"Exporting {len(clips)} clip(s) as {format}")


class ExportPanel:
    """A format choice and two download buttons; the session runs the export as a job."""

    def __init__(self, gui: viser.GuiApi, *, on_export: Callable[[str, bool], None]) -> None:
        labels = {format_label(format): format for format in FORMATS}
        self.format = gui.add_dropdown("Format", tuple(labels), initial_value=format_label("npz"))
        self.selected = gui.add_button("Download selected body", icon=viser.Icon.DOWNLOAD)
        self.everyone = gui.add_button("Download all bodies", icon=viser.Icon.DOWNLOAD, color="gray")
        self.note = gui.add_markdown(
            "npz and BVH hold one body each: several come as a .zip. "
            "GLB and MP4 place every body side by side. **Blender**: import "
            "GLB as it is; for BVH choose *BVH in metres* and, in the importer, "
            "tick *Update Scene FPS* (the clips run at 20 fps)."
        )
        self.selected.on_click(lambda _: on_export(labels[self.format.value], False))
        self.everyone.on_click(lambda _: on_export(labels[self.format.value], True))
