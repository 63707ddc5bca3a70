"""The 3D stage of one browser tab: skinned SMPL bodies side by side, labels and overlays.

Bodies animate in the browser from bone transforms, never from streamed vertices. viser's skinned mesh
keeps each bone as a flat child of the mesh node, with an absolute (mesh-frame) pose; it skins with
B(t) · B(bind)⁻¹. The bind pose here is the shaped rest pose, each bone at its rest joint with no rotation,
so a frame's bone pose is simply the joint's world rotation and position from forward kinematics:
R_j (v − J_j) + p_j, which is SMPL's linear blend skinning without the pose blend shapes.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
import viser
from viser import _messages

from odoriko_core.body import BodyModel, Shape
from odoriko_core.export.placement import BODY_COLOURS
from odoriko_core.motion import MotionClip
from odoriko_core.rotations import axis_angle_to_matrix, matrix_to_quaternion
from odoriko_core.skeleton import OPENPOSE18_LIMBS

SPACING_M = 1.2
"""Metres between neighbouring bodies; the same row the GLB and MP4 exports lay out."""
SKIN_INFLUENCES = 4
SKELETON_OPACITY = 0.4
"""The mesh turns see-through while the skeleton is drawn: the bones run inside it."""


def pose_bones(mesh: viser.MeshSkinnedHandle, wxyz: np.ndarray, positions: np.ndarray) -> None:
    """Send one frame's bone poses: the messages `bone.wxyz = …` and `bone.position = …` would send
    (none for a value that has not changed), without their per-value work.

    Those setters cast, compare with np.allclose and queue one value at a time, which for six bodies at
    20 fps took more than half a core from the sampler on a 2-core machine. Here the comparison is one
    array operation for all bones, with np.allclose's tolerances (`benchmarks/probes/playback_cost.py`
    times one body's frame both ways). It reads and writes viser 1.1's private
    bone state (the version pyproject pins); `tests/test_studio_scene.py` checks its messages and state
    against the public setters'.
    """
    states = [bone._impl for bone in mesh.bones]
    owner = states[0].mesh_impl
    if owner.removed:
        raise RuntimeError(f"cannot pose the bones of the removed mesh {states[0].name}")
    rotated = ~np.isclose(wxyz, np.stack([state.wxyz for state in states])).all(axis=1)
    moved = ~np.isclose(positions, np.stack([state.position for state in states])).all(axis=1)
    queue = owner.api._queue_scene_message
    for state, quaternion, position, rotate, move in zip(
        states, wxyz.tolist(), positions.tolist(), rotated, moved, strict=True
    ):
        if rotate:
            state.wxyz[:] = quaternion
            queue(_messages.SetBoneOrientationMessage(state.name, state.bone_index, tuple(quaternion)))
        if move:
            state.position[:] = position
            queue(_messages.SetBonePositionMessage(state.name, state.bone_index, tuple(position)))


MAX_SPACING_M = 4.0
"""The widest lanes: a body that wanders further sideways than this may meet its neighbour's path (a row
spread wider would be too small on screen to see anyway)."""
BODY_WIDTH_M = 0.6
"""A body's width across its lane, shoulders and arms swinging."""


def lane_spacing(clips: Sequence[MotionClip | None]) -> float:
    """Metres between lanes, wide enough that no body's path meets its neighbour's: for each pair of
    neighbours, how far the right one's pelvis ever goes left of its start and the left one's right of
    its start, plus a body's width; at least `SPACING_M`, at most `MAX_SPACING_M`. Bodies at heading 0 face
    +y, and the first body stands on the viewer's left, at the largest x."""
    sideways = [np.zeros(1) if clip is None else clip.transl[:, 0] - clip.transl[0, 0] for clip in clips]
    needed = [float(right.max() - left.min()) + BODY_WIDTH_M for left, right in itertools.pairwise(sideways)]
    return float(np.clip(max(needed, default=SPACING_M), SPACING_M, MAX_SPACING_M))


LABEL_HEIGHT_PX = 40.0
"""A label's two lines and a gap, as the page draws them (viser's labels keep their size on screen)."""


def staggered_lift(slot: int, *, metres_per_pixel: float) -> float:
    """How far the label of the body in `slot` stands above its usual height: every other one by a label's
    own height, so that neighbours' labels, each as wide as its text whatever the lanes, sit on different
    lines instead of over each other."""
    return LABEL_HEIGHT_PX * metres_per_pixel if slot % 2 else 0.0


def lane_offsets(count: int, *, spacing: float = SPACING_M) -> np.ndarray:
    """(count, 3) ground offsets in a row centred on the origin, first body on the viewer's left.

    Bodies at heading 0 face +y, so a viewer facing them sees world −x on their right.
    """
    offsets = np.zeros((count, 3))
    offsets[:, 0] = -(np.arange(count) - (count - 1) / 2) * spacing
    return offsets


@dataclass(frozen=True)
class BoneTrack:
    """Per-frame bone poses of one clip on its body, in the body's own (unshifted) world frame."""

    wxyz: np.ndarray  # (T, 24, 4) float32, each joint's world rotation
    positions: np.ndarray  # (T, 24, 3) float32, each joint's world position
    parents: np.ndarray  # (24,)

    @property
    def num_frames(self) -> int:
        return int(self.wxyz.shape[0])

    def frame(self, index: int, *, in_place: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """One frame's (wxyz, positions); a clip shorter than the timeline holds its last frame.

        `in_place` removes the pelvis's travel over the ground, keeping each body in its lane.
        """
        index = min(index, self.num_frames - 1)
        positions = self.positions[index]
        if in_place:
            positions = positions.copy()
            positions[:, :2] -= self.positions[index, 0, :2] - self.positions[0, 0, :2]
        return self.wxyz[index], positions


def bone_track(clip: MotionClip, body: BodyModel) -> BoneTrack:
    """Forward kinematics of `clip` on `body` (the clip's gender): world rotation and position per joint."""
    frames = clip.num_frames
    local = np.concatenate(
        [clip.global_orient[:, None], clip.body_pose, np.zeros((frames, 2, 3))], axis=1
    )  # SMPL's two hand joints stay at rest, as in the motion representation
    local_matrices = axis_angle_to_matrix(torch.as_tensor(local, dtype=torch.float64)).numpy()
    rest = body.rest_joints(clip.shape.betas_array())[0].numpy()
    parents = body.parents.numpy()
    rotations = np.empty_like(local_matrices)
    positions = np.empty((frames, len(parents), 3))
    rotations[:, 0] = local_matrices[:, 0]
    positions[:, 0] = rest[0] + clip.transl
    for joint in range(1, len(parents)):
        parent = parents[joint]
        rotations[:, joint] = rotations[:, parent] @ local_matrices[:, joint]
        positions[:, joint] = positions[:, parent] + rotations[:, parent] @ (rest[joint] - rest[parent])
    wxyz = matrix_to_quaternion(torch.from_numpy(rotations)).numpy()
    return BoneTrack(wxyz=wxyz.astype(np.float32), positions=positions.astype(np.float32), parents=parents)


def top_skin_weights(weights: np.ndarray, *, count: int = SKIN_INFLUENCES) -> np.ndarray:
    """(V, J) weights keeping each vertex's `count` largest, renormalised: viser drops the rest unscaled."""
    weights = np.asarray(weights, dtype=np.float64)
    keep = np.argsort(weights, axis=1)[:, -count:]
    kept = np.zeros_like(weights)
    rows = np.arange(weights.shape[0])[:, None]
    kept[rows, keep] = weights[rows, keep]
    return (kept / np.maximum(kept.sum(axis=1, keepdims=True), 1e-12)).astype(np.float32)


def stick_skeleton(
    rest: np.ndarray, parents: np.ndarray, *, radius: float = 0.012
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, skin weights) of a thin box along each bone of the rest pose `rest` (J, 3), each
    box skinned wholly to its parent joint. Driven by the body mesh's own bone transforms, the skeleton
    cannot show another frame than the mesh: a line overlay updated separately drifted from it in playback."""
    vertices, faces, weights = [], [], []
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    box = np.array([[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7],
                    [0, 3, 2], [0, 2, 1], [4, 5, 6], [4, 6, 7]])  # fmt: skip
    for joint in range(1, len(parents)):
        start, end = rest[parents[joint]], rest[joint]
        along = (end - start) / max(float(np.linalg.norm(end - start)), 1e-9)
        side = np.cross(along, [0.0, 0.0, 1.0] if abs(along[2]) < 0.9 else [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        up = np.cross(along, side)
        ring = radius * (corners[:, :1] * side + corners[:, 1:] * up)
        faces.append(box + 8 * len(faces))
        vertices.append(np.concatenate([start + ring, end + ring]))
        weight = np.zeros((8, len(parents)))
        weight[:, parents[joint]] = 1.0
        weights.append(weight)
    return (
        np.concatenate(vertices).astype(np.float32),
        np.concatenate(faces).astype(np.uint32),
        np.concatenate(weights).astype(np.float32),
    )


BOARD_HEIGHT_M = 1.5
BOARD_BEHIND_M = 1.1
"""The input keypoints of an estimated body stand on a board this far behind its lane, drawn about as
tall as a person, so the input and the estimate can be watched side by side from the front."""


def board_segments(keypoints: np.ndarray, frame: int, *, min_confidence: float = 0.05) -> np.ndarray:
    """(L, 2, 3) line segments of one frame's OpenPose-18 limbs on the board (its local frame: x across,
    z up, from the floor). Keypoints are box-normalised image coordinates (x right, y down, in [-0.5, 0.5]);
    a viewer facing the bodies has world −x on the right. A limb with an unseen end collapses to a point."""
    points = keypoints[min(frame, len(keypoints) - 1)]
    segments = np.zeros((len(OPENPOSE18_LIMBS), 2, 3))
    for index, (start, end) in enumerate(OPENPOSE18_LIMBS):
        if points[start, 2] >= min_confidence and points[end, 2] >= min_confidence:
            for side, joint in enumerate((start, end)):
                x, y = points[joint, :2]
                segments[index, side] = (-x * BOARD_HEIGHT_M, 0.0, (0.5 - y) * BOARD_HEIGHT_M)
    return segments


class KeypointBoard:
    """The 2D keypoints an estimate came from, animated in step with it, with how much of it was seen."""

    def __init__(
        self, scene: viser.SceneApi, root: str, *, keypoints: np.ndarray, note: str, offset: np.ndarray, frame: int
    ) -> None:
        self._keypoints = keypoints
        position = np.asarray(offset) + np.array([0.0, -BOARD_BEHIND_M, 0.0])
        self._lines = scene.add_line_segments(
            f"{root}/input", board_segments(keypoints, frame), colors=(60, 60, 60), thickness=0.015, position=position
        )
        frame_corners = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0.5, 0, 1], [-0.5, 0, 1]]) * BOARD_HEIGHT_M
        self._frame = scene.add_line_segments(
            f"{root}/input_frame",
            np.stack([frame_corners, np.roll(frame_corners, -1, axis=0)], axis=1),
            colors=(170, 170, 170),
            thickness=0.006,
            position=position,
        )
        self._label = scene.add_label(  # at the board's foot: over it, it met the bodies' own labels
            f"{root}/input_label", note, position=position, anchor="top-center"
        )

    def show(self, frame: int) -> None:
        self._lines.points = board_segments(self._keypoints, frame)

    def set_offset(self, offset: np.ndarray) -> None:
        position = np.asarray(offset) + np.array([0.0, -BOARD_BEHIND_M, 0.0])
        self._lines.position = self._frame.position = position
        self._label.position = position

    def remove(self) -> None:
        for handle in (self._lines, self._frame, self._label):
            handle.remove()


class BodyRig:
    """One place in the row: a skinned mesh plus its label, skeleton and trajectory overlays.

    Rigs are kept per place and hidden, never removed, when a body leaves: removing a skinned mesh
    breaks viser 1.1.1's browser client (its bone cleanup reads the node's ref after React has nulled it,
    "Cannot read properties of null (reading 'remove')", and the page goes blank). Re-adding a mesh under
    the same name, as a β edit does, is safe.
    """

    def __init__(self, scene: viser.SceneApi, *, slot: int, on_click: Callable[[], None] | None = None) -> None:
        self._scene = scene
        self._on_click = on_click
        self._root = f"/bodies/{slot}"
        self.uid: int | None = None
        """The body this place shows, None while hidden."""
        self._mesh: viser.MeshSkinnedHandle | None = None
        self._label: viser.LabelHandle | None = None
        self._skeleton: viser.MeshSkinnedHandle | None = None
        self._trajectory: viser.SplineCatmullRomHandle | None = None
        self._track: BoneTrack | None = None
        self._offset = np.zeros(3)
        self._color = BODY_COLOURS[0]
        self._top = 1.9
        self._label_lift = 0.0
        """Metres the label stands above its usual place (every other body's, `staggered_lift`)."""
        self._label_anchor: tuple[np.ndarray | None, float] = (None, 0.0)
        """The pelvis and the highest joint the label was last placed over, to lift it without re-posing."""
        self._board: KeypointBoard | None = None

    def build(
        self,
        body: BodyModel,
        shape: Shape,
        *,
        uid: int,
        color: tuple[int, int, int],
        label: str,
        offset: np.ndarray,
        clip: MotionClip | None,
        frame: int,
        in_place: bool,
        skeleton: bool,
        trajectory: bool,
    ) -> None:
        """(Re)create the mesh for `shape` (β change the rest geometry, so the mesh is sent again)."""
        self.uid = uid
        self._color = color
        self._offset = np.asarray(offset, dtype=np.float64)
        betas = shape.betas_array()
        vertices = body.shaped_vertices(betas)[0].numpy().astype(np.float32)
        rest = body.rest_joints(betas)[0].numpy().astype(np.float32)
        self._top = float(vertices[:, 1].max() - vertices[:, 1].min())
        self._mesh = self._scene.add_mesh_skinned(
            f"{self._root}/mesh",
            vertices=vertices,
            faces=body.faces.astype(np.uint32),
            bone_wxyzs=np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (len(rest), 1)),
            bone_positions=rest,
            skin_weights=top_skin_weights(body.weights.numpy()),
            color=color,
            opacity=SKELETON_OPACITY if skeleton else None,
            position=self._offset,
        )
        if self._on_click is not None:
            self._mesh.on_click(lambda _: self._on_click())  # type: ignore[misc]
        stick_vertices, stick_faces, stick_weights = stick_skeleton(rest, body.parents.numpy())
        self._skeleton = self._scene.add_mesh_skinned(
            f"{self._root}/skeleton",
            vertices=stick_vertices,
            faces=stick_faces,
            bone_wxyzs=np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (len(rest), 1)),
            bone_positions=rest,
            skin_weights=stick_weights,
            color=(30, 30, 30),
            position=self._offset,
            visible=skeleton,
        )
        self._label = self._scene.add_label(
            f"{self._root}/label", label, position=self._label_position(None), anchor="bottom-center"
        )
        self.set_clip(clip, body=body, frame=frame, in_place=in_place, skeleton=skeleton, trajectory=trajectory)

    def set_input(self, keypoints: np.ndarray | None, *, note: str = "", frame: int = 0) -> None:
        """Show the keypoints an estimated body came from behind it (None: the body was not estimated)."""
        if self._board is not None:
            self._board.remove()
            self._board = None
        if keypoints is not None:
            self._board = KeypointBoard(
                self._scene, self._root, keypoints=keypoints, note=note, offset=self._offset, frame=frame
            )

    @property
    def label(self) -> str:
        """The text over the body, as the scene shows it."""
        return "" if self._label is None else self._label.text

    @property
    def label_position(self) -> np.ndarray:
        return np.zeros(3) if self._label is None else np.asarray(self._label.position, dtype=np.float64)

    def set_label(self, text: str) -> None:
        if self._label is not None:
            self._label.text = text

    def set_clip(
        self, clip: MotionClip | None, *, body: BodyModel, frame: int, in_place: bool, skeleton: bool, trajectory: bool
    ) -> None:
        self._track = None if clip is None else bone_track(clip, body)
        self._remove_trajectory()
        if self._track is not None:
            self._trajectory = self._scene.add_spline_catmull_rom(
                f"{self._root}/trajectory",
                self._ground_path(),
                color=self._color,
                thickness=0.02,
                position=self._offset,
                visible=trajectory,
            )
        self.show(frame, in_place=in_place)

    def set_offset(self, offset: np.ndarray) -> None:
        self._offset = np.asarray(offset, dtype=np.float64)
        if self._board is not None:
            self._board.set_offset(self._offset)
        for handle in (self._mesh, self._skeleton, self._trajectory):
            if handle is not None:
                handle.position = self._offset

    def set_overlays(self, *, skeleton: bool, trajectory: bool) -> None:
        if self._mesh is not None:
            self._mesh.opacity = SKELETON_OPACITY if skeleton else None
        if self._skeleton is not None:
            self._skeleton.visible = skeleton
        if self._trajectory is not None:
            self._trajectory.visible = trajectory

    def show(self, frame: int, *, in_place: bool) -> None:
        """Pose the mesh at a timeline frame: 24 bone updates, as many for the skeleton when it is shown,
        and the label."""
        if self._mesh is None or self.uid is None:
            return
        if self._track is None:
            self._place_label(None, 0.0)
            return
        if self._board is not None:
            self._board.show(frame)
        wxyz, positions = self._track.frame(frame, in_place=in_place)
        meshes = [self._mesh] + ([self._skeleton] if self._skeleton is not None and self._skeleton.visible else [])
        for mesh in meshes:
            pose_bones(mesh, wxyz, positions)
        self._place_label(positions[0], float(positions[:, 2].max()))
        if self._trajectory is not None and self._trajectory.visible:
            # In place the body stays in its lane, so its path slides under it like a treadmill: the point
            # of this frame is always beneath the pelvis.
            index = min(frame, self._track.num_frames - 1)
            travel = self._track.positions[index, 0] - self._track.positions[0, 0] if in_place else np.zeros(3)
            self._trajectory.position = self._offset - np.array([travel[0], travel[1], 0.0])

    def pelvis(self, frame: int, *, in_place: bool) -> np.ndarray | None:
        """The world position of the body's pelvis at `frame` (None while it has no motion)."""
        if self._track is None or self.uid is None:
            return None
        _, positions = self._track.frame(frame, in_place=in_place)
        return self._offset + positions[0]

    def hide(self) -> None:
        self._remove_trajectory()
        self.set_input(None)
        for handle in (self._mesh, self._label, self._skeleton):
            if handle is not None:
                handle.visible = False
        self.uid = None
        self._track = None

    def _remove_trajectory(self) -> None:
        if self._trajectory is not None:
            self._trajectory.remove()
        self._trajectory = None

    def _label_position(self, pelvis: np.ndarray | None, *, highest: float = 0.0) -> np.ndarray:
        """Over the head, and over raised hands (the highest joint, plus a hand's length) when they are up."""
        ground = np.zeros(3) if pelvis is None else np.array([pelvis[0], pelvis[1], 0.0])
        return self._offset + ground + np.array([0.0, 0.0, max(self._top + 0.15, highest + 0.3) + self._label_lift])

    def set_label_lift(self, metres: float) -> None:
        self._label_lift = float(metres)
        self._place_label(*self._label_anchor)

    def _place_label(self, pelvis: np.ndarray | None, highest: float) -> None:
        self._label_anchor = (pelvis, highest)
        if self._label is not None:
            self._label.position = self._label_position(pelvis, highest=highest)

    def _ground_path(self) -> np.ndarray:
        assert self._track is not None
        pelvis = self._track.positions[:, 0].astype(np.float64)
        step = max(1, len(pelvis) // 100)
        path = pelvis[::step].copy()
        path[:, 2] = 0.01
        if len(path) < 2:  # a spline needs two points; a one-frame clip stands still
            path = np.concatenate([path, path + [0.0, 0.0, 0.001]])
        return path


def add_stage(scene: viser.SceneApi, *, shadows: bool) -> None:
    """The ground and the lights. A hemisphere light stands in for viser's default environment map: in the
    software WebGL of a machine without a GPU, tearing down the map's prefiltered cube textures held every
    reload and closing tab for 1.5-2.8 s before the page could go (docs/performance.md), and the
    hemisphere lights a matte body much as the map did."""
    scene.set_up_direction("+z")
    scene.add_grid("/ground", width=20.0, height=20.0, plane="xy", cell_size=0.5, section_size=1.0)
    scene.configure_environment_map(hdri=None)
    scene.add_light_hemisphere("/sky", sky_color=(255, 255, 255), ground_color=(138, 131, 120), intensity=1.8)
    set_shadows(scene, shadows)


def set_shadows(scene: viser.SceneApi, on: bool) -> None:
    """Off by default: the default lights' three shadow maps make every frame four passes instead of one,
    which in the software WebGL of a machine without a GPU slows every tab open beside it, for a soft
    patch under each body (docs/performance.md)."""
    scene.configure_default_lights(enabled=True, cast_shadow=on)


def palette_color(index: int, *, used: Sequence[tuple[int, int, int]] = ()) -> tuple[int, int, int]:
    """The first palette colour not in use, else one by index."""
    for color in BODY_COLOURS:
        if color not in used:
            return color
    return BODY_COLOURS[index % len(BODY_COLOURS)]
