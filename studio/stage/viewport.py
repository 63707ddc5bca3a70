"""What a tab shows of its lineup: one rig per place in the row, the camera, and the playback clock with
the music that plays along. It reads the lineup and never changes it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import viser

from odoriko_core.body import BodyModel, Shape
from odoriko_core.motion import MOTION_FPS, MotionClip, ground
from odoriko_core.rotations import SMPL_REST_TO_WORLD, matrix_to_axis_angle
from studio.lineup import BodyState, Lineup
from studio.panels.condition_panel import MusicTrack
from studio.server.jobs import Debouncer
from studio.stage.audio import AUDIO_RATE, UNAVAILABLE_NOTE, MusicPlayer
from studio.stage.camera import EYE_HEIGHT_M, VIEWS, CameraPose, follow_pose, view_pose
from studio.stage.camera import apply as apply_camera
from studio.stage.playback import Clock, PlaybackPanel
from studio.stage.scene import BodyRig, add_stage, lane_offsets, lane_spacing, set_shadows, staggered_lift
from studio.tab import Tab


def standing_clip(body: BodyModel, shape: Shape) -> MotionClip:
    """One frame of the rest pose upright on the floor: what a body shows before it has motion."""
    orient = matrix_to_axis_angle(torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)).numpy()[None]
    clip = MotionClip(global_orient=orient, body_pose=np.zeros((1, 21, 3)), transl=np.zeros((1, 3)), shape=shape)
    return ground(clip, body, over="first_frame")


DEFAULT_IMAGE_HEIGHT_PX = 800
"""The view's height before the page has reported its own."""


class Viewport:
    """The scene and the timeline of one tab. Adds the playback controls to the panel when made."""

    def __init__(
        self,
        tab: Tab,
        *,
        lineup: Lineup,
        body_model: Callable[[Shape], BodyModel],
        on_select: Callable[[int], None],
        pinned: viser.GuiFolderHandle,
        shadows: bool,
    ) -> None:
        self._tab = tab
        self._lineup = lineup
        self._body_model = body_model
        self._on_select = on_select
        self._rigs: list[BodyRig] = []
        """One per place in the row, in body order; places beyond the bodies are hidden."""
        self._song: tuple[Path, np.ndarray] | None = None
        """The shown motions' song and its browser samples, whole."""
        self._loaded_audio: tuple[Path, tuple[int, int]] | None = None
        """The song and the in and out frames of the samples the browser holds."""
        self._camera: CameraPose | None = None
        self._follow_from: np.ndarray | None = None
        self._holds = 0
        """Holds taken by `hold` and not yet released: while any is, playing frames are not sent."""
        guarded = tab.guarded
        self.panel = PlaybackPanel(
            tab.client.gui,
            pinned=pinned,
            on_play=guarded(self.play),
            on_seek=guarded(self._seek),
            on_range=guarded(self._set_range),
            on_speed=guarded(self._speed),
            on_loop=guarded(self._loop),
            on_view=guarded(self._view),
            on_shadows=guarded(lambda on: set_shadows(tab.client.scene, on)),
            on_frame_camera=guarded(self.frame_camera),
            on_refused=tab.refuse,
            views=VIEWS,
            shadows=shadows,
        )
        self.music = MusicPlayer(tab.client)
        self.panel.set_audio_note(None if self.music.available else UNAVAILABLE_NOTE)
        self.clock = Clock(self._show_frame, on_end=self._ended)
        self._resync = Debouncer(lambda: self.panel.resync(self.clock.frame), delay_s=0.3)
        add_stage(tab.client.scene, shadows=shadows)

    # ------------------------------------------------------------------------------------------- bodies
    def view_options(self) -> dict[str, bool]:
        return {
            "in_place": self.panel.in_place.value,
            "skeleton": self.panel.skeleton.value,
            "trajectory": self.panel.trajectory.value,
        }

    def build(self, body: BodyState) -> None:
        """(Re)build a body's place: its mesh takes the body's shape, and its motion or the rest pose."""
        index = self._lineup.index(body.uid)
        model = self._body_model(body.shape)
        clip = body.clip if body.clip is not None else standing_clip(model, body.shape)
        self._rig(index).build(
            model,
            body.shape,
            uid=body.uid,
            color=body.color,
            label=self._lineup.label(index, body),
            offset=self._lane_offsets()[index],
            clip=clip,
            frame=self.clock.frame,
            **self.view_options(),
        )
        self._rigs[index].set_input(body.source_keypoints, note=body.input_note, frame=self.clock.frame)

    def set_motion(self, body: BodyState) -> None:
        """A new motion on a body whose mesh is already built (with its input, when it was estimated)."""
        rig = self._rigs[self._lineup.index(body.uid)]
        rig.set_clip(body.clip, body=self._body_model(body.shape), frame=self.clock.frame, **self.view_options())
        rig.set_input(body.source_keypoints, note=body.input_note, frame=self.clock.frame)

    def rebuild_all(self) -> None:
        for body in self._lineup.bodies:
            self.build(body)
        for rig in self._rigs[len(self._lineup) :]:
            rig.hide()
        self.sync_timeline()

    def layout(self) -> None:
        """Place the row again after bodies came or went: a place whose body changed is rebuilt, spare
        places are hidden."""
        offsets = self._lane_offsets()
        for index, body in enumerate(self._lineup.bodies):
            if self._rig(index).uid == body.uid:
                self._rigs[index].set_offset(offsets[index])
            else:
                self.build(body)
        for rig in self._rigs[len(self._lineup) :]:
            rig.hide()

    def refresh_labels(self) -> None:
        for index, body in enumerate(self._lineup.bodies):
            self._rigs[index].set_label(self._lineup.label(index, body))

    def _lane_offsets(self) -> np.ndarray:
        """The row's lanes, wide enough for the bodies' paths (standard ones when they play in place)."""
        clips = [None if self.panel.in_place.value else body.clip for body in self._lineup.bodies]
        return lane_offsets(len(clips), spacing=lane_spacing(clips))

    def fit_lanes(self) -> None:
        """Move the bodies to lanes that fit their motions now (a new motion may wander further sideways)."""
        for rig, offset in zip(self._rigs, self._lane_offsets(), strict=False):
            rig.set_offset(offset)

    @property
    def camera(self) -> CameraPose | None:
        """The pose the chosen view last put the camera in."""
        return self._camera

    def label_position(self, index: int) -> np.ndarray:
        """Where the label over the body at `index` of the row stands."""
        return self._rigs[index].label_position

    def shown_label(self, index: int) -> str:
        """The label the scene shows over the body at `index` of the row."""
        return self._rigs[index].label

    def frame_camera(self) -> None:
        """The camera of the chosen view over every place the bodies reach (their lanes alone when they play
        in place); Follow starts from the row where it stands at the first frame."""
        with self._tab.lock:
            bodies = self._lineup.bodies
            offsets = self._lane_offsets()
            view = self.panel.camera.value if self.panel.camera.value in VIEWS else VIEWS[0]
            framed = [
                (index, body)
                for index, body in enumerate(bodies)
                if view != "Frame selected" or body.uid == self._lineup.selected
            ]
            paths = [
                body.clip.transl + offsets[index]
                if body.clip is not None and not self.panel.in_place.value
                else np.array([[offsets[index][0], 0.0, EYE_HEIGHT_M]])  # its lane
                for index, body in framed
            ]
            if view == "Follow":
                paths = [path[:1] for path in paths]
            self._camera = view_pose(view, paths, count=len(bodies), narrow=bool(self.panel.narrow.value))
            self._follow_from = self._row_centre(0)
            self._stagger_labels(np.concatenate(paths))
        apply_camera(self._tab.client, self._camera)

    def _stagger_labels(self, points: np.ndarray) -> None:
        """Lift every other body's label by a label's height at the distance the camera sees the row from,
        so neighbours' labels never share a line."""
        assert self._camera is not None
        distance = float(np.linalg.norm(points.mean(axis=0) - np.asarray(self._camera.position)))
        try:
            height_px = self._tab.client.camera.image_height or DEFAULT_IMAGE_HEIGHT_PX
        except AssertionError:  # viser asserts that the page has reported its camera: it has not yet
            height_px = DEFAULT_IMAGE_HEIGHT_PX
        metres_per_pixel = 2 * distance * np.tan(self._camera.fov / 2) / height_px
        for slot, rig in enumerate(self._rigs):
            rig.set_label_lift(staggered_lift(slot, metres_per_pixel=metres_per_pixel))

    def _rig(self, slot: int) -> BodyRig:
        while len(self._rigs) <= slot:
            place = len(self._rigs)
            self._rigs.append(
                BodyRig(self._tab.client.scene, slot=place, on_click=lambda place=place: self._clicked(place))
            )
        return self._rigs[slot]

    def _clicked(self, slot: int) -> None:
        with self._tab.lock:
            uid = self._lineup.bodies[slot].uid if slot < len(self._lineup) else None
        if uid is not None:
            self._on_select(uid)

    # ----------------------------------------------------------------------------------------- playback
    def sync_timeline(self) -> None:
        self.fit_lanes()
        num_frames = self._lineup.num_frames
        self.panel.set_length(num_frames)
        self.clock.set_length(num_frames)
        self._load_audio()

    def restart(self) -> None:
        """A new condition plays from the start."""
        self.clock.seek(0)
        self.play(True)

    def play(self, play: bool) -> None:
        if play and self._lineup.num_frames > 1:
            self.clock.play()
            self._play_music()
        else:
            self.clock.pause()
            self.music.pause()
        self.panel.set_playing(self.clock.playing)

    def hold(self) -> Callable[[], None]:
        """Stop sending playing frames until the returned release is called (once; more calls do nothing).
        The clock and the music run on, so the bodies resume at the frame the music is at.

        A browser without a GPU spends most of two cores drawing a playing body (docs/performance.md), so
        while the motion that replaces it is sampled, a still body leaves the cores to the sampler."""
        with self._tab.lock:
            self._holds += 1
        held = True

        def release() -> None:
            nonlocal held
            with self._tab.lock:
                if held:
                    held = False
                    self._holds -= 1

        return release

    def use_music(self, music: MusicTrack | None, samples: np.ndarray | None) -> None:
        """Audio and beat strip follow the motions on screen, not the panel's current choice."""
        self.panel.set_beats(
            None if music is None else (music.beat_frames, music.tempo_bpm), num_frames=self._lineup.num_frames
        )
        self._song = None if music is None or samples is None else (music.path, samples)
        self._load_audio()

    def _load_audio(self) -> None:
        """The browser holds the song's samples from the in point to the out point, looping as the picture
        does, so the two wrap together with no message between them."""
        if self._song is None:
            if self._loaded_audio is not None:
                self.music.clear()
            self._loaded_audio = None
            return
        path, samples = self._song
        start, stop = self.clock.range
        if self._loaded_audio != (path, (start, stop)):
            first, last = (round(frame / MOTION_FPS * AUDIO_RATE) for frame in (start, stop + 1))
            self.music.load(samples[first:last], loop=self.panel.loop.value)
            self._loaded_audio = (path, (start, stop))
            if self.clock.playing:
                self._play_music()

    def _play_music(self) -> None:
        """The song from where the playhead is, counted from the in point, where its samples begin."""
        self.music.play(max(self.clock.seconds - self.clock.range[0] / MOTION_FPS, 0.0), speed=self.clock.speed)

    def _set_range(self, start: int, stop: int) -> None:
        self.clock.set_range(start, stop)
        self._load_audio()
        if self.clock.playing:
            self._play_music()

    def _loop(self, loop: bool) -> None:
        self.clock.set_loop(loop)
        self.music.set_loop(loop)

    def close(self) -> None:
        self._resync.cancel()
        self.clock.close()

    def _show_frame(self) -> None:
        with self._tab.lock:
            if self._tab.closed or (self._holds and self.clock.playing):
                return
            frame = self.clock.frame  # read under the lock: see Clock
            in_place = self.panel.in_place.value
            with self._tab.client.atomic():
                for rig in self._rigs[: len(self._lineup)]:
                    rig.show(frame, in_place=in_place)
                self.panel.show_frame(frame, self._lineup.num_frames)
                centre = self._row_centre(frame) if self.panel.camera.value == "Follow" else None
                if centre is not None and self._camera is not None and self._follow_from is not None:
                    apply_camera(
                        self._tab.client, follow_pose(self._camera, start_centre=self._follow_from, centre=centre)
                    )

    def _row_centre(self, frame: int) -> np.ndarray | None:
        """The mean pelvis position of the row at `frame` (None before any body has motion)."""
        in_place = self.panel.in_place.value
        pelvises = [rig.pelvis(frame, in_place=in_place) for rig in self._rigs[: len(self._lineup)]]
        shown = [pelvis for pelvis in pelvises if pelvis is not None]
        return np.mean(shown, axis=0) if shown else None

    def _seek(self, frame: int) -> None:
        self.clock.seek(frame)
        if self.clock.playing:
            self._play_music()
        else:
            self._resync.trigger()

    def _speed(self, speed: float) -> None:
        self.clock.set_speed(speed)
        if self.clock.playing:
            self._play_music()

    def _ended(self) -> None:
        self.music.pause()
        self.panel.set_playing(False)

    def _view(self) -> None:
        with self._tab.lock:
            self.fit_lanes()  # in place, the paths no longer need room
            options = self.view_options()
            for rig in self._rigs[: len(self._lineup)]:
                rig.set_overlays(skeleton=options["skeleton"], trajectory=options["trajectory"])
        self._show_frame()
