"""The input board behind an estimated body: limbs drawn where the keypoints are, upright and mirrored
as a viewer facing the bodies sees them."""

from __future__ import annotations

import numpy as np

from odoriko_core.skeleton import OPENPOSE18_LIMBS, OPENPOSE18_NAMES
from studio.stage.scene import BOARD_HEIGHT_M, board_segments


def test_board_segments_place_each_limb_and_collapse_unseen_ones() -> None:
    keypoints = np.zeros((2, 18, 3))
    neck, shoulder, elbow = (OPENPOSE18_NAMES.index(n) for n in ("neck", "right_shoulder", "right_elbow"))
    keypoints[1, neck] = (0.0, -0.3, 0.9)  # high in the image: y down
    keypoints[1, shoulder] = (-0.1, -0.25, 0.8)  # left in the image
    keypoints[1, elbow] = (-0.15, 0.0, 0.01)  # below the confidence floor: unseen
    segments = board_segments(keypoints, 1)
    neck_to_shoulder = segments[OPENPOSE18_LIMBS.index((neck, shoulder))]
    np.testing.assert_allclose(neck_to_shoulder[0], [0.0, 0.0, 0.8 * BOARD_HEIGHT_M])
    np.testing.assert_allclose(neck_to_shoulder[1], [0.1 * BOARD_HEIGHT_M, 0.0, 0.75 * BOARD_HEIGHT_M])  # world +x
    assert np.all(segments[OPENPOSE18_LIMBS.index((shoulder, elbow))] == 0)
    assert np.all(board_segments(keypoints, 0) == 0)  # a frame with nobody seen draws nothing
    np.testing.assert_array_equal(board_segments(keypoints, 99), segments)  # past the end: the last frame


def test_the_skeleton_follows_the_mesh_s_bones_at_every_frame() -> None:
    """The stick skeleton is skinned to the body mesh's own bones: posed by the bone transforms the studio
    sends for a frame, each stick runs from its joint to its child's, within 2 cm, at every frame."""
    import torch

    from odoriko_core.body import BodyModel, Shape
    from odoriko_core.motion import MotionClip, clip_joints
    from odoriko_core.rotations import quaternion_to_matrix
    from studio.stage.scene import bone_track, stick_skeleton

    body = BodyModel.load("female")
    shape = Shape("female", [1.5, -0.5] + [0.0] * 8)
    rng = np.random.default_rng(0)
    frames = 30
    clip = MotionClip(
        global_orient=rng.normal(size=(frames, 3)) * 0.3,
        body_pose=rng.normal(size=(frames, 21, 3)) * 0.3,
        transl=np.cumsum(rng.normal(size=(frames, 3)) * 0.05, axis=0),
        shape=shape,
    )
    rest = body.rest_joints(shape.betas_array())[0].numpy()
    parents = body.parents.numpy()
    vertices, _, weights = stick_skeleton(rest, parents)
    owner = weights.argmax(axis=1)
    track = bone_track(clip, body)
    joints = clip_joints(clip, body).numpy()
    for frame in range(frames):
        wxyz, positions = track.frame(frame)
        rotations = quaternion_to_matrix(torch.from_numpy(wxyz.astype(np.float64))).numpy()  # wxyz, as viser
        posed = np.einsum("vij,vj->vi", rotations[owner], vertices - rest[owner]) + positions[owner]
        for bone, child in enumerate(range(1, len(parents))):
            box = posed[8 * bone : 8 * bone + 8]
            start, end = box[:4].mean(0), box[4:].mean(0)
            assert np.linalg.norm(start - joints[frame, parents[child]]) < 0.02
            assert np.linalg.norm(end - joints[frame, child]) < 0.02


def test_pose_bones_sends_what_the_public_bone_setters_send() -> None:
    """The fast bone path writes viser's private bone state: the same messages, in the same order, and
    the same poses read back through the public handles, as the setters; a removed mesh is refused."""
    import pytest
    import viser

    from studio.stage.scene import pose_bones

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        rng = np.random.default_rng(0)
        meshes = [
            server.scene.add_mesh_skinned(
                f"/body{index}",
                vertices=rng.random((30, 3)).astype(np.float32),
                faces=rng.integers(0, 30, (10, 3)).astype(np.uint32),
                bone_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (24, 1)),
                bone_positions=np.zeros((24, 3)),
                skin_weights=np.full((30, 24), 1 / 24),
            )
            for index in range(2)
        ]
        wxyz = rng.normal(size=(24, 4)).astype(np.float32)
        positions = rng.normal(size=(24, 3)).astype(np.float32)
        sent: list[object] = []
        server.scene._queue_scene_message = sent.append  # type: ignore[method-assign]
        for bone, quaternion, position in zip(meshes[0].bones, wxyz, positions, strict=True):
            bone.wxyz, bone.position = quaternion, position
        pose_bones(meshes[1], wxyz, positions)
        public, fast = sent[:48], sent[48:]
        assert len(fast) == 48
        for by_setter, by_pose in zip(public, fast, strict=True):
            assert type(by_setter) is type(by_pose)
            assert by_pose.name == "/body1" and by_setter.name == "/body0"
            assert by_pose.bone_index == by_setter.bone_index
            value = "wxyz" if hasattr(by_pose, "wxyz") else "position"
            assert getattr(by_pose, value) == getattr(by_setter, value)  # tuples of the same floats
        for first, second in zip(meshes[0].bones, meshes[1].bones, strict=True):
            np.testing.assert_array_equal(first.wxyz, second.wxyz)
            np.testing.assert_array_equal(first.position, second.position)
        sent.clear()  # the same frame again, then one bone moved: only what changed is sent, by either path
        still = positions.copy()
        still[5] += 0.01
        for bone, quaternion, position in zip(meshes[0].bones, wxyz, still, strict=True):
            bone.wxyz, bone.position = quaternion, position
        pose_bones(meshes[1], wxyz, still)
        assert [(type(m).__name__, m.bone_index) for m in sent] == [("SetBonePositionMessage", 5)] * 2
        meshes[1].remove()
        with pytest.raises(RuntimeError, match="removed mesh"):
            pose_bones(meshes[1], wxyz, positions)
    finally:
        server.stop()


def test_the_skeleton_takes_the_mesh_s_bone_poses_at_every_frame_of_playback() -> None:
    """What drifted in the browser was two overlays updated apart: now each frame's bone poses go to the
    mesh and to the skeleton in the same call, so the skeleton's bones hold the mesh's at every frame."""
    import viser

    from odoriko_core.body import BodyModel, Shape
    from odoriko_core.motion import MotionClip
    from studio.stage.scene import BodyRig

    body, shape = BodyModel.load("male"), Shape("male", [0.5] + [0.0] * 9)
    rng = np.random.default_rng(1)
    clip = MotionClip(
        global_orient=rng.normal(size=(12, 3)) * 0.3,
        body_pose=rng.normal(size=(12, 21, 3)) * 0.3,
        transl=np.cumsum(rng.normal(size=(12, 3)) * 0.05, axis=0),
        shape=shape,
    )
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        rig = BodyRig(server.scene, slot=0)
        options = {"offset": np.zeros(3), "frame": 0, "in_place": False, "skeleton": True, "trajectory": False}
        rig.build(body, shape, uid=1, color=(200, 80, 80), label="1", clip=clip, **options)
        for frame in range(clip.num_frames):
            rig.show(frame, in_place=frame % 2 == 1)
            mesh, skeleton = rig._mesh, rig._skeleton
            assert mesh is not None and skeleton is not None
            for mesh_bone, skeleton_bone in zip(mesh.bones, skeleton.bones, strict=True):
                np.testing.assert_array_equal(mesh_bone.wxyz, skeleton_bone.wxyz)
                np.testing.assert_array_equal(mesh_bone.position, skeleton_bone.position)
            np.testing.assert_allclose(mesh.bones[0].position, rig._track.frame(frame, in_place=frame % 2 == 1)[1][0])
    finally:
        server.stop()


def test_the_beat_strip_counts_the_clip_s_beats_not_the_song_s() -> None:
    """A 6 s clip of a 30 s song: its strip ticks and counts the beats under the clip alone."""
    from studio.stage.playback import beat_strip_html

    song_beats = list(range(0, 600, 10))  # a beat every half second for 30 s
    strip = beat_strip_html(num_frames=120, beat_frames=song_beats, frame=0, tempo_bpm=120.0)
    assert strip.count('stroke="#e76f51"') == 12 and "12 beats · 120 BPM" in strip
