"""The condition panel: what drives the motion (text, music, both, or a video / keypoints to estimate from)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np
import viser

from odoriko_core.conditions.base import ConditionInputError, EncodedCondition
from odoriko_core.conditions.video import video_estimation_available
from odoriko_core.motion import MAX_WINDOW_FRAMES, MOTION_FPS
from odoriko_core.pipeline import (
    GENERATION_GUIDANCE_MIN_TIMESTEP,
    GENERATION_GUIDANCE_SCALE,
    GENERATION_SHAPE_GUIDANCE,
    GENERATION_SMOOTHING,
    NUM_TRAIN_TIMESTEPS,
)
from studio.project_file import ProjectCondition
from studio.server.bounds import MAX_SEED_IN_STUDIO, check_within, chosen, on_choice, shown, within
from studio.server.markup import literal

Mode = Literal["text", "music", "text + music", "video / keypoints"]
MODES: tuple[Mode, ...] = get_args(Mode)
Sampler = Literal["unipc", "ddim"]
DEMO_AUDIO_DIR = Path(__file__).resolve().parents[2] / "assets" / "audio"
AUDIO_SUFFIXES = (".wav", ".flac", ".ogg", ".mp3")
KEYPOINT_SUFFIXES = (".npy", ".npz", ".zip")
VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".webm", ".mkv")
MAX_SECONDS = 30.0
DEFAULT_SECONDS = 6.0
NO_TRACK = "(no track)"
PICK_EXAMPLE = "(pick an example)"
EXAMPLE_PROMPTS = (
    "a person walks forward and waves with the right hand",
    "a person jumps in place twice",
    "a person dances happily, swinging both arms",
    "a person kicks with the left leg",
    "a person crouches down and stands back up",
    "a person does jumping jacks",
)


@dataclass(frozen=True)
class MusicTrack:
    """A song the session can dance to: where it is, and its encoded features (beats, tempo)."""

    name: str
    path: Path
    encoded: EncodedCondition

    @property
    def seconds(self) -> float:
        return self.encoded.length / MOTION_FPS

    @property
    def beat_frames(self) -> tuple[int, ...]:
        return tuple(int(frame) for frame in np.asarray(self.encoded.extras.get("beat_frames", ())))

    @property
    def tempo_bpm(self) -> float | None:
        tempo = self.encoded.extras.get("tempo_bpm")
        return None if tempo is None else float(tempo)


@dataclass(frozen=True)
class ConditionSpec:
    """Everything `generate` needs besides the shapes and the noise; frozen so a job owns its copy."""

    mode: Mode
    text: str | None
    music: MusicTrack | None
    num_frames: int
    steps: int
    guidance: float
    guidance_min_timestep: int
    shape_guidance: bool
    smoothing: float
    raw: bool
    sampler: Sampler
    seed: int
    lock_noise: bool

    def describe(self) -> str:
        """A short name for files and labels: the prompt, the song, or both."""
        parts = [part for part in (self.text, Path(self.music.name).stem if self.music else None) if part]
        return " + ".join(parts) or self.mode

    def validate(self) -> str | None:
        """A message for the user when the condition cannot be generated from, else None."""
        if self.mode == "video / keypoints":
            return "Video / keypoints mode estimates motion: press Estimate, or switch the mode to text or music."
        if self.mode in ("text", "text + music") and not self.text:
            return "Type a prompt (or pick an example) first."
        if self.mode in ("music", "text + music") and self.music is None:
            return "Choose a demo track or upload a song first."
        return sampler_problem(self.sampler, self.steps)


def sampler_problem(sampler: str, steps: int) -> str | None:
    if sampler == "ddim" and NUM_TRAIN_TIMESTEPS % steps:
        valid = ", ".join(str(n) for n in range(1, NUM_TRAIN_TIMESTEPS + 1) if NUM_TRAIN_TIMESTEPS % n == 0)
        return f"DDIM needs a step count that divides {NUM_TRAIN_TIMESTEPS} ({valid}); {steps} does not."
    return None


def demo_tracks(directory: Path = DEMO_AUDIO_DIR) -> dict[str, Path]:
    """The bundled songs by file name; empty when none are installed."""
    if not directory.is_dir():
        return {}
    return {path.name: path for path in sorted(directory.iterdir()) if path.suffix.lower() in AUDIO_SUFFIXES}


class ConditionPanel:
    """The controls of the condition; the session listens through the callbacks it passes in."""

    def __init__(
        self,
        gui: viser.GuiApi,
        *,
        on_generate: Callable[[], None],
        on_estimate: Callable[[], None],
        on_track: Callable[[str], None],
        on_audio_upload: Callable[[str, bytes], None],
        on_pose_upload: Callable[[str, bytes], None],
        on_mode: Callable[[Mode], None],
        on_refused: Callable[[str], None],
    ) -> None:
        """`on_refused` gets the message when a value arrives that no control could have sent."""
        self._tracks: dict[str, Path] = demo_tracks()
        self.music: MusicTrack | None = None
        self.pose_source: Path | None = None
        self.mode = gui.add_dropdown(
            "Mode",
            MODES,
            initial_value="text",
            hint="What drives the motion; video / keypoints estimates shape and motion",
        )
        self.example = gui.add_dropdown("Examples", (PICK_EXAMPLE, *EXAMPLE_PROMPTS), hint="Fill the prompt")
        self.prompt = gui.add_text("Prompt", EXAMPLE_PROMPTS[0], hint="Describe the motion in a few words")
        # Each mode's own controls sit in a folder that is shown or hidden whole: viser 1.1.1's upload button
        # ignores its own `visible`.
        with gui.add_folder("Music", visible=False) as self.music_folder:
            self.track = gui.add_dropdown("Track", (NO_TRACK, *self._tracks), hint="A bundled demo song or an upload")
            self.upload_audio = gui.add_upload_button(
                "Upload song", icon=viser.Icon.FILE_MUSIC, mime_type="audio/*", hint="wav, flac, ogg or mp3"
            )
            self.music_info = gui.add_markdown(self._music_note())
        with gui.add_folder("Video / keypoints", visible=False) as self.pose_folder:
            self.upload_pose = gui.add_upload_button(
                "Upload video / keypoints",
                icon=viser.Icon.MOVIE,
                mime_type=",".join(("video/*", *KEYPOINT_SUFFIXES)),
                hint="A video, OpenPose-18 keypoints (.npy/.npz, frames×18×3) or a .zip of OpenPose *_keypoints.json",
            )
            self.pose_info = gui.add_markdown(
                "No video or keypoints uploaded yet."
                if video_estimation_available()
                else "No keypoints uploaded yet. Videos need the optional `video` extra "
                "(`pip install 'odoriko-studio[video]'`); keypoints work without it."
            )
            self.estimate = gui.add_button("Estimate shape and motion", icon=viser.Icon.WAND, color="violet")
        self.seconds = gui.add_slider(
            "Duration (s)",
            min=1.0,
            max=MAX_SECONDS,
            step=0.1,
            initial_value=DEFAULT_SECONDS,
            hint=f"Up to {MAX_WINDOW_FRAMES / MOTION_FPS:.1f} s is one window; "
            "longer clips are generated window by window (slower)",
        )
        self.seed = gui.add_number("Seed", 0, min=0, max=MAX_SEED_IN_STUDIO, step=1)
        self.lock_noise = gui.add_checkbox(
            "Lock noise", True, hint="All bodies start from the same noise, so they differ only by shape"
        )
        self.new_seed = gui.add_button("New seed", icon=viser.Icon.DICE, color="gray")
        with gui.add_folder("Sampling", expand_by_default=False):
            self.guidance = gui.add_slider(
                "Guidance",
                min=0.0,
                max=10.0,
                step=0.1,
                initial_value=GENERATION_GUIDANCE_SCALE,
                hint="Classifier-free guidance scale",
            )
            self.guidance_min_timestep = gui.add_slider(
                "Guide from t",
                min=0,
                max=NUM_TRAIN_TIMESTEPS,
                step=1,
                initial_value=GENERATION_GUIDANCE_MIN_TIMESTEP,
                hint=f"Guidance only at the noisier timesteps t ≥ this (of {NUM_TRAIN_TIMESTEPS}); below it the "
                "conditional prediction alone, one pass instead of two. 0 guides every step, as the paper",
            )
            self.shape_guidance = gui.add_checkbox(
                "Guide the body",
                initial_value=GENERATION_SHAPE_GUIDANCE,
                hint="Guidance also sharpens how each body's shape changes the motion (the unconditional pass "
                "without the shape); same cost",
            )
            self.steps = gui.add_slider(
                "Steps",
                min=1,
                max=NUM_TRAIN_TIMESTEPS,
                step=1,
                initial_value=25,
                hint="Denoising steps; the paper's quality saturates around 25",
            )
            self.sampler = gui.add_dropdown("Sampler", ("unipc", "ddim"), initial_value="unipc")
            self.smoothing = gui.add_slider(
                "Smoothing (frames)",
                min=0.0,
                max=3.0,
                step=0.25,
                initial_value=GENERATION_SMOOTHING,
                hint="σ of the Gaussian that takes out frame-to-frame jitter; 0 shows the raw model output",
            )
            self.feet_cleanup = gui.add_checkbox(
                "Feet on the floor",
                initial_value=True,
                hint="Ground each frame on its supporting foot, hold planted feet still (leg IK) and blend the "
                "windows of long clips; off shows the network's motion on one floor offset",
            )
            self.sampler_note = gui.add_markdown("", visible=False)
        self.generate = gui.add_button(
            "Generate", icon=viser.Icon.SPARKLES, hint="Generate every body's motion under this condition, in one batch"
        )

        on_choice(self.example, "Examples", self._pick_example, refused=on_refused)
        on_choice(self.mode, "Mode", lambda mode: (self._show_mode(), on_mode(mode)), refused=on_refused)  # type: ignore[arg-type]
        on_choice(self.track, "Track", on_track, refused=on_refused, from_client_only=True)
        self.upload_audio.on_upload(
            lambda _: on_audio_upload(self.upload_audio.value.name, self.upload_audio.value.content)
        )
        self.upload_pose.on_upload(
            lambda _: on_pose_upload(self.upload_pose.value.name, self.upload_pose.value.content)
        )
        self.new_seed.on_click(
            lambda _: setattr(self.seed, "value", int(np.random.default_rng().integers(MAX_SEED_IN_STUDIO)))
        )
        self.steps.on_update(lambda _: self._check_sampler())
        on_choice(self.sampler, "Sampler", lambda _: self._check_sampler(), refused=on_refused)
        self.generate.on_click(lambda _: on_generate())
        self.estimate.on_click(lambda _: on_estimate())
        self._show_mode()

    @property
    def current_mode(self) -> Mode:
        return self.mode.value  # type: ignore[return-value]

    def spec(self) -> ConditionSpec:
        """The panel's condition; a value outside its control's range (possible only over the socket) is a
        `ConditionInputError`."""
        mode = chosen(self.mode, "Mode")
        num_frames = int(round(within(self.seconds, "Duration (s)") * MOTION_FPS))
        music = self.music if mode in ("music", "text + music") else None
        if music is not None:
            num_frames = min(num_frames, music.encoded.length)
        prompt = self.prompt.value if isinstance(self.prompt.value, str) else ""
        return ConditionSpec(
            mode=mode,  # type: ignore[arg-type]
            text=(prompt.strip() or None) if mode in ("text", "text + music") else None,
            music=music,
            num_frames=num_frames,
            steps=int(within(self.steps, "Steps")),
            guidance=within(self.guidance, "Guidance"),
            guidance_min_timestep=int(within(self.guidance_min_timestep, "Guide from t")),
            shape_guidance=bool(self.shape_guidance.value),
            smoothing=within(self.smoothing, "Smoothing"),
            raw=not bool(self.feet_cleanup.value),
            sampler=chosen(self.sampler, "Sampler"),  # type: ignore[arg-type]
            seed=int(within(self.seed, "Seed")),
            lock_noise=bool(self.lock_noise.value),
        )

    def estimation_settings(self) -> tuple[int, float, bool]:
        """Seed, smoothing and `raw` for an estimate, each checked like `spec`'s."""
        return int(within(self.seed, "Seed")), within(self.smoothing, "Smoothing"), not bool(self.feet_cleanup.value)

    def values(self, *, song: str | None) -> ProjectCondition:
        """The panel as a project keeps it; `song` is the member name of the loaded song, if any."""
        return ProjectCondition(
            mode=self.mode.value,
            prompt=self.prompt.value,
            seconds=float(self.seconds.value),
            steps=int(self.steps.value),
            guidance=float(self.guidance.value),
            guidance_min_timestep=int(self.guidance_min_timestep.value),
            shape_guidance=bool(self.shape_guidance.value),
            smoothing=float(self.smoothing.value),
            feet_cleanup=bool(self.feet_cleanup.value),
            sampler=self.sampler.value,
            seed=int(self.seed.value),
            lock_noise=bool(self.lock_noise.value),
            song=song,
        )

    def _numbers(self, condition: ProjectCondition) -> tuple[tuple[viser.GuiInputHandle, float, str], ...]:
        return (
            (self.seconds, condition.seconds, "Duration (s)"),
            (self.steps, condition.steps, "Steps"),
            (self.guidance, condition.guidance, "Guidance"),
            (self.guidance_min_timestep, condition.guidance_min_timestep, "Guide from t"),
            (self.smoothing, condition.smoothing, "Smoothing"),
            (self.seed, condition.seed, "Seed"),
        )

    def check_values(self, condition: ProjectCondition) -> None:
        """Check a project's condition against the controls (an opened file is untrusted): a value outside
        one is a `ConditionInputError`. Opening checks before it changes anything."""
        for control, value, label in self._numbers(condition):
            check_within(control, value, label)
        for control, value, label in (
            (self.mode, condition.mode, "Mode"),
            (self.sampler, condition.sampler, "Sampler"),
        ):
            if value not in control.options:
                raise ConditionInputError(f"{label} must be one of {', '.join(control.options)}, got {shown(value)}")

    def show_values(self, condition: ProjectCondition) -> None:
        """Set the panel from a project, after `check_values` (a value outside a control changes nothing)."""
        self.check_values(condition)
        self.mode.value = condition.mode
        self.prompt.value = condition.prompt
        for control, value, _ in self._numbers(condition):
            control.value = value
        self.sampler.value = condition.sampler
        self.lock_noise.value = condition.lock_noise
        self.shape_guidance.value = condition.shape_guidance
        self.feet_cleanup.value = condition.feet_cleanup
        self._show_mode()

    def add_track(self, name: str, path: Path) -> None:
        """List an uploaded song (newest first after the demos) and select it."""
        self._tracks[name] = path
        self.track.options = (NO_TRACK, *self._tracks)
        self.track.value = name

    def track_path(self, name: str) -> Path | None:
        return self._tracks.get(name)

    def set_music(self, music: MusicTrack | None) -> None:
        if music is not None and music.seconds < self.seconds.value:
            self.seconds.value = round(music.seconds, 1)
        self.music = music
        self.music_info.content = self._music_note()

    def set_pose_source(self, path: Path | None, note: str) -> None:
        self.pose_source = path
        self.pose_info.content = note

    def _music_note(self) -> str:
        if self.music is None:
            demos = "" if self._tracks else " (no demo tracks are installed in assets/audio)"
            return f"No song loaded{demos}."
        tempo = f" · {self.music.tempo_bpm:.0f} BPM" if self.music.tempo_bpm else ""
        name = literal(self.music.name)  # an uploaded file's name: data, never markup
        return f"♪ **{name}** · {self.music.seconds:.1f} s{tempo} · {len(self.music.beat_frames)} beats"

    def _pick_example(self, example: str) -> None:
        if example != PICK_EXAMPLE:
            self.prompt.value = example
            self.example.value = PICK_EXAMPLE

    def _check_sampler(self) -> None:
        try:
            message = sampler_problem(chosen(self.sampler, "Sampler"), int(within(self.steps, "Steps")))
        except ConditionInputError:
            return  # Generate refuses it, with the message
        self.sampler_note.content = f"**Note:** {literal(message)}" if message else ""
        self.sampler_note.visible = message is not None

    def _show_mode(self) -> None:
        mode = self.current_mode
        text, music = mode in ("text", "text + music"), mode in ("music", "text + music")
        video = mode == "video / keypoints"
        for control in (self.example, self.prompt):
            control.visible = text
        self.music_folder.visible = music
        self.pose_folder.visible = video
        for control in (self.seconds, self.seed, self.lock_noise, self.new_seed, self.generate):
            control.visible = not video
