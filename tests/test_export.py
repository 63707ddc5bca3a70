"""Clip export: AMASS-style npz, BVH, animated skinned GLB and MP4, each checked by a reader that is not ours.

The BVH is read back with the PyPI `bvh` parser and a forward kinematics written here from the documented
conventions; the GLB by pygltflib, the Khronos validator and three.js in headless Chromium. Node-based
checks skip when Node.js or Chromium are missing, and fail instead when ODORIKO_REQUIRE_BROWSER=1.
"""

from __future__ import annotations

import functools
import http.server
import io
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import torch
from PIL import Image

import odoriko_core.export.front as front
from odoriko_core.body import BodyModel, Shape
from odoriko_core.export import export_clips, export_to_bytes, load_npz, shape_name
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.motion.physical import physical_measures
from odoriko_core.rotations import SMPL_REST_TO_WORLD, matrix_to_axis_angle, rotation_about_z
from odoriko_core.skeleton import SMPL_JOINT_NAMES, SMPL_PARENTS

REPO = Path(__file__).resolve().parents[1]
JS = REPO / "tests" / "js"
REQUIRE_BROWSER = os.environ.get("ODORIKO_REQUIRE_BROWSER") == "1"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


# ---------------------------------------------------------------- clips and bodies


def dance_clip(shape: Shape, *, frames: int = 40, fps: float = 20.0) -> MotionClip:
    """A turn of 270°, a jump, a squat through 90° of knee flexion (the BVH Euler lock) and busy limbs."""
    time = np.arange(frames) / fps
    yaw = np.linspace(0.0, 1.5 * np.pi, frames)
    upright = torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)
    global_orient = matrix_to_axis_angle(rotation_about_z(torch.as_tensor(yaw)) @ upright).numpy()
    rng = np.random.default_rng(7)
    phases = rng.uniform(0, 2 * np.pi, size=(21, 3))
    body_pose = 0.5 * np.sin(2 * np.pi * 0.8 * time[:, None, None] + phases)
    knee = np.linspace(0.0, 2.0, frames)  # left knee (SMPL joint 4) flexes past 90° about x
    body_pose[:, 3] = np.stack((knee, np.zeros(frames), np.zeros(frames)), axis=-1)
    jump = np.clip(np.sin(np.pi * (time - 0.5) / 0.6), 0.0, None) * (time > 0.5) * (time < 1.1)
    transl = np.stack((0.8 * np.cos(yaw), 0.8 * np.sin(yaw), 0.95 + 0.35 * jump), axis=-1)
    return MotionClip(
        global_orient,
        body_pose,
        transl,
        shape,
        fps=fps,
        metadata={"prompt": "a dancer spins and jumps", "music": "song.wav", "seed": "42"},
    )


TALL = Shape("female", betas=(2.0, -1.0, 0.5, 0.3, -0.2, 0.1, 0.0, 0.4, -0.3, 0.2))
SHORT = Shape("male", betas=(-1.5, 1.0, -0.4, 0.0, 0.2, -0.1, 0.3, 0.0, 0.1, -0.2))


@pytest.fixture(scope="module")
def bodies() -> dict[str, BodyModel]:
    """The bundled bodies: the browser and video checks need a real mesh, not the toy one."""
    return {gender: BodyModel.load(gender) for gender in ("female", "male")}


@pytest.fixture(scope="module")
def comparison(bodies: dict[str, BodyModel]) -> tuple[list[MotionClip], list[BodyModel]]:
    clip = dance_clip(TALL)
    return [clip, clip.with_shape(SHORT)], [bodies["female"], bodies["male"]]


# ---------------------------------------------------------------- npz


def assert_identical(loaded: MotionClip, original: MotionClip) -> None:
    for name in ("global_orient", "body_pose", "transl"):
        assert np.array_equal(getattr(loaded, name), getattr(original, name)), name
    assert loaded.shape == original.shape
    assert loaded.fps == original.fps
    physical = {key: value for key, value in loaded.metadata.items() if key.startswith("physical.")}
    assert {key: value for key, value in loaded.metadata.items() if key not in physical} == original.metadata
    assert set(physical) >= {"physical.float_cm", "physical.skate", "physical.penetration_cm"}  # measured on export


def test_npz_round_trip_is_exact_and_amass_shaped(tmp_path: Path, bodies: dict[str, BodyModel]) -> None:
    clip = dance_clip(TALL)
    (path,) = export_clips(clip, format="npz", path=tmp_path / "dance.npz", body_models=[bodies["female"]])
    loaded = load_npz(path)
    assert_identical(loaded, clip)
    assert float(loaded.metadata["physical.penetration_cm"]) == pytest.approx(
        physical_measures(clip, bodies["female"]).penetration_cm, rel=1e-3
    )
    with np.load(path, allow_pickle=False) as archive:
        assert archive["poses"].shape == (clip.num_frames, 156)
        assert not archive["poses"][:, 66:].any()
        assert archive["betas"].shape == (16,)
        assert str(archive["gender"]) == "female"
        assert float(archive["mocap_framerate"]) == 20.0
        assert archive["trans"].shape == (clip.num_frames, 3)


def test_comparison_npz_download_is_a_zip_of_identical_clips(comparison: tuple) -> None:
    clips, models = comparison
    download = export_to_bytes(clips, format="npz", body_models=models)
    assert download.name == "a_dancer_spins_and_jumps_npz.zip"
    with zipfile.ZipFile(io.BytesIO(download.data)) as bundle:
        names = sorted(bundle.namelist())
        assert names == [  # each body by its shape: gender and the two largest βs
            "a_dancer_spins_and_jumps_1_female_beta0_2.0_beta1_-1.0.npz",
            "a_dancer_spins_and_jumps_2_male_beta0_-1.5_beta1_1.0.npz",
        ]
        for name, clip in zip(names, clips, strict=True):
            with bundle.open(name) as member:
                assert_identical(load_npz(io.BytesIO(member.read())), clip)


# ---------------------------------------------------------------- BVH


def elementary(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {
        "X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def bvh_world_joints(text: str) -> dict[str, np.ndarray]:
    """Joint positions (T, 3) in the z-up world in metres, by the `bvh` package and FK written here."""
    from bvh import Bvh

    mocap = Bvh(text)
    names = mocap.get_joints_names()
    positions: dict[str, list[np.ndarray]] = {name: [] for name in names}
    for frame in range(mocap.nframes):
        world: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in names:  # parents come first in a BVH file
            channels = mocap.joint_channels(name)
            values = dict(zip(channels, mocap.frame_joint_channels(frame, name, channels), strict=True))
            local = np.eye(3)
            for channel in channels:
                if channel.endswith("rotation"):
                    local = local @ elementary(channel[0], values[channel])
            # A joint with position channels stands where they say (its whole local position), else at its OFFSET.
            offset = np.array(mocap.joint_offset(name))
            if "Xposition" in values:
                offset = np.array([values["Xposition"], values["Yposition"], values["Zposition"]])
            parent = mocap.joint_parent(name)
            if parent is None:
                world[name] = (local, offset)
            else:
                parent_rotation, parent_position = world[parent.name]
                world[name] = (parent_rotation @ local, parent_position + parent_rotation @ offset)
            y_up = world[name][1] / 100.0  # centimetres, y up, facing +z: world (X, Y, Z) = (−x, z, y)
            positions[name].append(np.array([-y_up[0], y_up[2], y_up[1]]))
    return {name: np.stack(values) for name, values in positions.items()}


def test_bvh_round_trip_reproduces_joint_positions(tmp_path: Path, comparison: tuple) -> None:
    clips, models = comparison
    paths = export_clips(clips, format="bvh", path=tmp_path, body_models=models)
    assert [path.name for path in paths] == [
        "a_dancer_spins_and_jumps_1_female_beta0_2.0_beta1_-1.0.bvh",
        "a_dancer_spins_and_jumps_2_male_beta0_-1.5_beta1_1.0.bvh",
    ]
    bone_lengths = []
    for path, clip, body in zip(paths, clips, models, strict=True):
        text = path.read_text()
        assert text.startswith("HIERARCHY\n# odoriko {") and "\nROOT pelvis\n" in text
        assert text.count("End Site") == 5
        assert "Frame Time: 0.05000000" in text
        parsed = bvh_world_joints(text)
        assert set(parsed) == set(SMPL_JOINT_NAMES)
        expected = clip_joints(clip, body).numpy()
        error = max(np.abs(parsed[name] - expected[:, index]).max() for index, name in enumerate(SMPL_JOINT_NAMES))
        assert error < 1e-3, f"{path.name}: joints off by {error * 1000:.3f} mm"
        rest = body.rest_joints(clip.shape.betas_array())[0].numpy()
        bone_lengths.append(np.linalg.norm(rest[1:] - rest[list(SMPL_PARENTS[1:])], axis=1).sum())
    assert bone_lengths[0] != bone_lengths[1]  # each file carries its own body's bones


def test_bvh_euler_angles_are_continuous(tmp_path: Path, bodies: dict[str, BodyModel]) -> None:
    text = export_to_bytes(dance_clip(TALL, frames=80), format="bvh", body_models=[bodies["female"]]).data.decode()
    motion = np.array([line.split() for line in text.split("Frame Time:")[1].splitlines()[1:]], dtype=float)
    assert np.abs(np.diff(motion[:, 3:], axis=0)).max() < 90.0  # degrees per frame: no 360° wraps or flips


# ---------------------------------------------------------------- GLB structure


def node_world_matrices(
    gltf: pygltflib.GLTF2, rotations: dict[int, list[float]] | None = None
) -> dict[int, np.ndarray]:
    """World matrices of every node from its TRS (xyzw quaternions), overriding rotations where given."""
    worlds: dict[int, np.ndarray] = {}

    def visit(index: int, parent: np.ndarray) -> None:
        node = gltf.nodes[index]
        local = np.eye(4)
        x, y, z, w = (rotations or {}).get(index, node.rotation or [0, 0, 0, 1])
        local[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
        local[:3, 3] = node.translation or [0, 0, 0]
        worlds[index] = parent @ local
        for child in node.children or []:
            visit(child, worlds[index])

    for root in gltf.scenes[gltf.scene].nodes:
        visit(root, np.eye(4))
    return worlds


def read_accessor(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    dtype = {pygltflib.FLOAT: np.float32, pygltflib.UNSIGNED_BYTE: np.uint8, pygltflib.UNSIGNED_SHORT: np.uint16}
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[accessor.type]
    start = view.byteOffset + (accessor.byteOffset or 0)
    data = np.frombuffer(
        gltf.binary_blob(), dtype=dtype[accessor.componentType], count=accessor.count * width, offset=start
    )
    return data.reshape(accessor.count, width)


def test_glb_structure_skin_and_animation(comparison: tuple) -> None:
    clips, models = comparison
    download = export_to_bytes(clips, format="glb", body_models=models)
    assert download.media_type == "model/gltf-binary" and download.data[:4] == b"glTF"
    gltf = pygltflib.GLTF2.load_from_bytes(download.data)
    assert len(gltf.nodes) == 2 * 26 and len(gltf.skins) == 2 and len(gltf.meshes) == 2
    assert len(gltf.animations) == 1 and len(gltf.animations[0].channels) == 2 * 25
    rest_worlds = node_world_matrices(gltf)
    for body_index, (skin, body) in enumerate(zip(gltf.skins, models, strict=True)):
        names = [gltf.nodes[joint].name for joint in skin.joints]
        assert names == [f"b{body_index + 1}_{name}" for name in SMPL_JOINT_NAMES]
        attributes = gltf.meshes[body_index].primitives[0].attributes
        for attribute in (attributes.POSITION, attributes.NORMAL, attributes.JOINTS_0, attributes.WEIGHTS_0):
            assert gltf.accessors[attribute].count == body.num_vertices
        weights = read_accessor(gltf, attributes.WEIGHTS_0)
        assert np.abs(weights.sum(1) - 1).max() < 1e-6
        inverse_bind = read_accessor(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        for joint, matrix in zip(skin.joints, inverse_bind, strict=True):
            assert np.allclose(rest_worlds[joint] @ matrix, np.eye(4), atol=1e-5)

    # The animation reproduces the clip's joints (back in the z-up world, less the side-by-side offset).
    frame = 25
    rotations, translations = {}, {}
    for channel in gltf.animations[0].channels:
        sampler = gltf.animations[0].samplers[channel.sampler]
        values = read_accessor(gltf, sampler.output)[frame]
        (rotations if channel.target.path == "rotation" else translations)[channel.target.node] = values.tolist()
    for node, translation in translations.items():
        gltf.nodes[node].translation = translation
    posed = node_world_matrices(gltf, rotations)
    for skin, clip, body, offset_x in zip(gltf.skins, clips, models, (0.6, -0.6), strict=True):
        y_up = np.array([posed[joint][:3, 3] for joint in skin.joints])
        world = np.stack((-y_up[:, 0] - offset_x, y_up[:, 2], y_up[:, 1]), axis=-1)
        expected = clip_joints(clip.slice(frame, frame + 1), body)[0].numpy()
        assert np.abs(world - expected).max() < 1e-4


def test_a_comparison_glb_has_one_armature_per_body(comparison: tuple) -> None:
    """Blender makes one armature per plain node above a skin's joints: each body needs its own, or the
    importer merges every body into one 48-bone armature. Each skinned mesh stands at the scene's root
    beside its armature (glTF ignores a skinned mesh node's transform; the validator warns of one under a
    parent), and Blender's importer puts it under the armature of its skin."""
    clips, models = comparison
    gltf = pygltflib.GLTF2.load_from_bytes(export_to_bytes(clips, format="glb", body_models=models).data)
    roots = gltf.scenes[gltf.scene].nodes
    assert len(roots) == 2 * len(gltf.skins) == 4
    joints_of = [set(skin.joints) for skin in gltf.skins]
    assert not joints_of[0] & joints_of[1]
    for (armature_index, mesh_index), skin, joints in zip(
        zip(roots[::2], roots[1::2], strict=True), gltf.skins, joints_of, strict=True
    ):
        armature, mesh = gltf.nodes[armature_index], gltf.nodes[mesh_index]
        assert armature.mesh is None and armature.skin is None and armature_index not in joints
        assert armature.children == [skin.skeleton] == [skin.joints[0]]  # the pelvis, the one root joint
        assert mesh.mesh is not None and mesh.skin == gltf.skins.index(skin) and not mesh.children


def test_glb_bodies_wear_the_colours_asked_for(comparison: tuple) -> None:
    clips, models = comparison
    colours = [(255, 0, 0), (0, 0, 255)]
    gltf = pygltflib.GLTF2.load_from_bytes(
        export_to_bytes(clips, format="glb", body_models=models, colours=colours).data
    )
    factors = [material.pbrMetallicRoughness.baseColorFactor for material in gltf.materials]
    assert np.allclose(factors, [[1, 0, 0, 1], [0, 0, 1, 1]])  # sRGB 0 and 255 are linear 0 and 1
    with pytest.raises(ValueError, match="colours"):
        export_to_bytes(clips, format="glb", body_models=models, colours=colours[:1])


# ---------------------------------------------------------------- Node.js: validator and browser playback


def require(condition: bool, reason: str) -> None:
    """Skip with `reason`, or fail with it when the CI demands browser checks."""
    if not condition:
        (pytest.fail if REQUIRE_BROWSER else pytest.skip)(reason)


@pytest.fixture(scope="module")
def node_modules() -> Path:
    require(shutil.which("node") is not None and shutil.which("npm") is not None, "Node.js/npm not installed")
    folder = REPO / "node_modules"
    if not all((folder / package).is_dir() for package in ("gltf-validator", "three", "playwright-core")):
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=REPO, check=True, timeout=300)
    return folder


def test_glb_passes_the_khronos_validator(tmp_path: Path, comparison: tuple, node_modules: Path) -> None:
    clips, models = comparison
    (path,) = export_clips(clips, format="glb", path=tmp_path / "dance.glb", body_models=models)
    result = subprocess.run(
        ["node", str(JS / "validate_gltf.mjs"), str(path)], capture_output=True, text=True, timeout=60, check=True
    )
    report = json.loads(result.stdout)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report["issues"]["messages"]
    assert report["info"]["hasSkins"] and report["info"]["animationCount"] == 1


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


def test_glb_plays_in_threejs(tmp_path: Path, comparison: tuple, node_modules: Path) -> None:
    require(Path(CHROMIUM).exists(), f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    clips, models = comparison
    site = tmp_path / "site"
    site.mkdir()
    export_clips(clips, format="glb", path=site / "model.glb", body_models=models)
    shutil.copy(JS / "player.html", site / "player.html")
    (site / "three").symlink_to(node_modules / "three")
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_QuietHandler, directory=site))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/player.html?model=model.glb"
        result = subprocess.run(
            ["node", str(JS / "play_glb.mjs"), url, str(tmp_path / "shot"), "0", "1.2"],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "CHROMIUM": CHROMIUM},
        )
    finally:
        server.shutdown()
        server.server_close()
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["skinnedMeshes"] == 2 and info["tracks"] == 50
    assert abs(info["duration"] - (clips[0].num_frames - 1) / clips[0].fps) < 1e-4
    first, second = (np.asarray(Image.open(shot).convert("RGB"), dtype=np.int16) for shot in info["shots"])
    background = first[0, 0]
    for image in (first, second):
        assert (np.abs(image - background).sum(-1) > 30).mean() > 0.01  # the bodies cover over 1% of the frame
    assert (np.abs(first - second).sum(-1) > 30).mean() > 0.005  # the bodies moved


# ---------------------------------------------------------------- MP4


def test_the_rasteriser_draws_what_a_per_pixel_search_finds() -> None:
    """Against the definition, pixel by pixel: the nearest triangle whose edges contain the pixel centre
    (edges included, the first triangle of equal depth), its colour; triangles behind the camera skipped."""
    from odoriko_core.export.raster import rasterize

    rng = np.random.default_rng(0)
    height, width, count = 24, 32, 40
    projected = np.column_stack([rng.uniform(-6, width + 6, 3 * count), rng.uniform(-6, height + 6, 3 * count)])
    projected = np.column_stack([projected, rng.uniform(0.5, 5.0, 3 * count)])
    projected[[0, 1]] = (4.0, 4.5, 1.0), (20.0, 4.5, 1.0)  # triangle 0 shares an edge with triangle 1, through
    projected[3] = (4.0, 4.5, 1.0)  # pixel centres: both cover them, at equal depth
    projected[4] = (20.0, 4.5, 1.0)
    projected[6, 2] = -1.0  # triangle 2 has a corner behind the camera
    faces = np.arange(3 * count).reshape(count, 3)
    colours = rng.uniform(0, 1, (count, 3))
    image, depth = np.zeros((height, width, 3)), np.full((height, width), np.inf)
    rasterize(image, depth, projected, faces, colours)

    expected, nearest = np.zeros_like(image), np.full_like(depth, np.inf)
    for face, (a, b, c) in enumerate(projected[faces]):
        if min(a[2], b[2], c[2]) <= 1e-3:
            continue
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        for y in range(height):
            for x in range(width):
                px, py = x + 0.5, y + 0.5
                weight_a = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) / area
                weight_b = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) / area
                weight_c = 1.0 - weight_a - weight_b
                z = weight_a * a[2] + weight_b * b[2] + weight_c * c[2]  # in this order: ties are exact
                if min(weight_a, weight_b, weight_c) >= 0 and z < nearest[y, x]:
                    nearest[y, x], expected[y, x] = z, colours[face]
    assert (nearest < np.inf).mean() > 0.5  # the case covers most of the image
    np.testing.assert_allclose(depth, nearest)
    np.testing.assert_array_equal(image, expected)
    assert not (image == colours[2]).all(-1).any()  # the triangle behind the camera


def test_mp4_has_one_video_frame_per_clip_frame(tmp_path: Path, comparison: tuple) -> None:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="MP4 export needs imageio-ffmpeg")
    clips, models = comparison
    short = [clip.slice(0, 12) for clip in clips]
    (path,) = export_clips(short, format="mp4", path=tmp_path / "dance.mp4", body_models=models, size=(320, 240))
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == 12 and abs(seconds - 0.6) < 1e-6


def _audio_seconds(ffmpeg: str, path: Path) -> float | None:
    """The decoded length of the file's audio stream by ffmpeg's own probe (None: no audio stream)."""
    probe = subprocess.run([ffmpeg, "-hide_banner", "-i", str(path)], capture_output=True, text=True)
    if "Audio:" not in probe.stderr:
        return None
    decoded = subprocess.run(
        [ffmpeg, "-hide_banner", "-i", str(path), "-map", "0:a", "-f", "null", "-"], capture_output=True, text=True
    )
    hours, minutes, seconds = decoded.stderr.rsplit("time=", 1)[1].split()[0].split(":")
    return 3600 * float(hours) + 60 * float(minutes) + float(seconds)


def test_mp4_of_a_dance_carries_its_song_for_the_clip_s_duration(tmp_path: Path, comparison: tuple) -> None:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="MP4 export needs imageio-ffmpeg")
    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    clips, models = comparison
    short = [clip.slice(0, 30) for clip in clips]  # 1.5 s of a 30 s song
    song = REPO / "assets" / "audio" / "happy_electronic_1.ogg"
    (silent,) = export_clips(short, format="mp4", path=tmp_path / "silent.mp4", body_models=models, size=(160, 120))
    (dance,) = export_clips(
        short,
        format="mp4",
        path=tmp_path / "dance.mp4",
        body_models=models,
        size=(160, 120),
        soundtrack=song,
        soundtrack_offset_s=2.0,
        labels=["1 · female", "2 · male"],
    )
    assert _audio_seconds(ffmpeg, silent) is None
    seconds = _audio_seconds(ffmpeg, dance)
    assert seconds is not None and abs(seconds - 1.5) < 0.1, seconds
    assert imageio_ffmpeg.count_frames_and_secs(str(dance))[0] == 30


def test_mp4_labels_are_drawn_over_the_bodies(comparison: tuple) -> None:
    from odoriko_core.export.placement import side_by_side
    from odoriko_core.export.video import render_frames

    clips, models = comparison
    short = [clip.slice(0, 1) for clip in clips]
    offsets = side_by_side(2)
    plain = next(render_frames(short, models, offsets=offsets, size=(320, 240)))
    labelled = next(render_frames(short, models, offsets=offsets, size=(320, 240), labels=["one", "two"]))
    changed = np.abs(plain.astype(int) - labelled).sum(-1) > 60
    rows = np.nonzero(changed.any(1))[0]
    assert changed.sum() > 50 and rows.max() < 120  # dark text in the upper half, above the heads
    with pytest.raises(ValueError, match="labels"):
        next(render_frames(short, models, offsets=offsets, size=(320, 240), labels=["one"]))


def test_mp4_bodies_wear_the_colours_given_and_fill_the_frame_at_any_size(comparison: tuple) -> None:
    """Each body is drawn in its own colour (the studio's, shaded by the light: the channel ratios hold)
    on its own side, and the framing scales with the chosen size."""
    from odoriko_core.export.placement import side_by_side
    from odoriko_core.export.video import render_frames

    clips, models = comparison
    short = [clip.slice(0, 1) for clip in clips]
    colours = [(220, 60, 60), (60, 90, 220)]

    def body_pixels(image: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
        hue = np.array(colour, dtype=float) / max(colour)
        shade = image.max(-1, keepdims=True).clip(1)
        return np.abs(image / shade - hue).max(-1) < 0.12

    for size in ((320, 240), (640, 480)):
        frame = next(render_frames(short, models, offsets=side_by_side(2), size=size, colours=colours)).astype(float)
        masks = [body_pixels(frame, colour) for colour in colours]
        columns = [np.nonzero(mask.any(0))[0] for mask in masks]
        assert all(mask.mean() > 0.01 for mask in masks), [mask.mean() for mask in masks]
        assert columns[0].mean() < size[0] / 2 < columns[1].mean()  # the first body on the left
        height = max(np.ptp(np.nonzero(mask.any(1))[0]) for mask in masks)
        assert height > 0.4 * size[1]  # the bodies are framed large, at either size


def test_mp4_frames_rendered_at_once_are_those_rendered_one_by_one(
    comparison: tuple, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Frames rasterised on several threads come out in order and equal to a one-thread render."""
    import odoriko_core.export.video as video
    from odoriko_core.export.placement import side_by_side

    clips, models = comparison
    short = [clip.slice(0, 12) for clip in clips]
    offsets = side_by_side(2)

    def frames() -> list[np.ndarray]:
        return list(video.render_frames(short, models, offsets=offsets, size=(160, 120), labels=["a", "b"]))

    threaded = frames()
    monkeypatch.setattr(video, "_RENDER_THREADS", 1)
    one_by_one = frames()
    assert len(threaded) == len(one_by_one) == 12
    assert not np.array_equal(one_by_one[0], one_by_one[-1]), "the clip moves: order is visible"
    for mine, reference in zip(threaded, one_by_one, strict=True):
        np.testing.assert_array_equal(mine, reference)


def test_mp4_without_ffmpeg_says_what_to_install(
    tmp_path: Path, bodies: dict[str, BodyModel], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(RuntimeError, match=r"pip install imageio-ffmpeg"):
        export_clips(dance_clip(TALL, frames=2), format="mp4", path=tmp_path, body_models=[bodies["female"]])
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- files: names, overwrite, atomicity


def test_prompt_names_are_sanitised(tmp_path: Path, bodies: dict[str, BodyModel]) -> None:
    clip = MotionClip(**{**vars(dance_clip(TALL, frames=3)), "metadata": {"prompt": "../../etc/passwd walk"}})
    (path,) = export_clips(clip, format="bvh", path=tmp_path, body_models=[bodies["female"]])
    assert path == tmp_path / "etc_passwd_walk.bvh"
    (fresh,) = export_clips(clip, format="bvh", path=f"{tmp_path}/fresh/", body_models=[bodies["female"]])
    assert fresh == tmp_path / "fresh" / "etc_passwd_walk.bvh"
    assert export_to_bytes(clip, format="glb", name="../x/ y", body_models=[bodies["female"]]).name == "x_y.glb"
    (named,) = export_clips(clip, format="npz", path=tmp_path / "my take?.txt", body_models=[bodies["female"]])
    assert named == tmp_path / "my_take_.txt.npz"


def test_exports_never_overwrite_unless_asked(tmp_path: Path, bodies: dict[str, BodyModel]) -> None:
    clip = dance_clip(TALL, frames=3)
    target = tmp_path / "take.bvh"
    target.write_text("keep me")
    with pytest.raises(FileExistsError):
        export_clips(clip, format="bvh", path=target, body_models=[bodies["female"]])
    assert target.read_text() == "keep me"
    export_clips(clip, format="bvh", path=target, body_models=[bodies["female"]], overwrite=True)
    assert target.read_text().startswith("HIERARCHY")


def test_a_failed_export_leaves_nothing_behind(
    tmp_path: Path, comparison: tuple, monkeypatch: pytest.MonkeyPatch
) -> None:
    clips, models = comparison
    existing = tmp_path / "take_1_female_beta0_2.0_beta1_-1.0.npz"
    existing.write_bytes(b"old")
    calls = []

    def fail_on_second(clip: MotionClip, *, body_model_id: str) -> bytes:
        calls.append(clip)
        if len(calls) == 2:
            raise OSError("disk full")
        return b"new"

    monkeypatch.setattr(front, "npz_bytes", fail_on_second)
    with pytest.raises(OSError, match="disk full"):
        export_clips(clips, format="npz", path=tmp_path / "take.npz", body_models=models, overwrite=True)
    assert existing.read_bytes() == b"old"  # all or none: the first body's file was not replaced either
    assert sorted(path.name for path in tmp_path.iterdir()) == ["take_1_female_beta0_2.0_beta1_-1.0.npz"]


def test_bodies_must_match_the_clips(bodies: dict[str, BodyModel]) -> None:
    with pytest.raises(ValueError, match="female clip needs a female body"):
        export_to_bytes(dance_clip(TALL, frames=2), format="npz", body_models=[bodies["male"]])
    with pytest.raises(ValueError, match="format must be one of"):
        export_to_bytes(dance_clip(TALL, frames=2), format="obj", body_models=[bodies["female"]])


def test_bvh_in_metres_is_the_centimetre_file_scaled(tmp_path: Path, comparison: tuple) -> None:
    """bvh-m: the same hierarchy and rotations, every length (offsets and root positions) a hundredth."""
    clips, models = comparison
    (centimetres,) = export_clips(clips[:1], format="bvh", path=tmp_path / "cm", body_models=models[:1])
    (metres,) = export_clips(clips[:1], format="bvh-m", path=tmp_path / "m", body_models=models[:1])
    assert metres.suffix == ".bvh"
    in_metres = bvh_world_joints(metres.read_text())
    for name, joints in bvh_world_joints(centimetres.read_text()).items():
        np.testing.assert_allclose(in_metres[name] * 100.0, joints, atol=1e-4)  # the reader assumes cm


def test_an_export_reports_progress_frame_by_frame_and_a_raise_stops_it(
    tmp_path: Path, bodies: dict[str, BodyModel]
) -> None:
    """The studio's Cancel raises from `progress`: the video stops at that frame and leaves no file."""
    clip = dance_clip(TALL, frames=30)
    heard: list[float] = []
    export_clips(clip, format="mp4", path=tmp_path / "whole.mp4", body_models=[bodies["female"]], progress=heard.append)
    assert len(heard) == 31 and heard == sorted(heard) and heard[-1] == 1.0  # 30 frames, then the file

    class Stop(Exception):
        pass

    def stop_at_tenth(fraction: float) -> None:
        if fraction >= 10 / 30:
            raise Stop

    with pytest.raises(Stop):
        export_clips(
            clip, format="mp4", path=tmp_path / "cut.mp4", body_models=[bodies["female"]], progress=stop_at_tenth
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["whole.mp4"]
    shares: list[float] = []
    export_to_bytes(
        [clip, dance_clip(SHORT)], format="bvh", body_models=[bodies["female"], bodies["male"]], progress=shares.append
    )
    assert shares == [0.5, 1.0]  # one file per body


def test_mp4_labels_draw_every_character_the_studio_puts_in_them() -> None:
    """β, the minus sign, accents and the selection mark each render as their own glyph, not as the font's
    missing-glyph box (Pillow's default font has none of them)."""
    from PIL import Image, ImageDraw

    from odoriko_core.export.video import label_font

    font = label_font(24)

    def drawn(text: str) -> bytes:
        image = Image.new("L", (48, 48))
        ImageDraw.Draw(image).text((8, 8), text, font=font, fill=255)
        return image.tobytes()

    missing = drawn("\uffff")  # a noncharacter: every font's box
    for character in "β−éÉ▶×·":
        assert drawn(character) != missing, character


def test_studio_download_names_tell_bvh_units_and_shapes_apart() -> None:
    """The studio's two BVHs (centimetres, metres) no longer download under one name, and one body's
    file names its shape in the studio's β names."""
    from studio.panels.export_panel import export_name

    clip = dance_clip(TALL)
    names = ("size", "weight", *(f"β{index}" for index in range(2, 10)))
    named = {
        format: export_name([clip], condition="a dancer spins", beta_names=names, format=format)
        for format in ("bvh", "bvh-m", "glb")
    }
    assert named == {
        "bvh": "a_dancer_spins_female_size_2.0_weight_-1.0_cm",
        "bvh-m": "a_dancer_spins_female_size_2.0_weight_-1.0_m",
        "glb": "a_dancer_spins_female_size_2.0_weight_-1.0",
    }
    assert export_name([clip, clip], condition="a dancer spins", beta_names=names, format="mp4") == (
        "a_dancer_spins_2_bodies"
    )


def _pcm(ffmpeg: str, path: Path, *, start_s: float = 0.0, seconds: float = 1.0) -> np.ndarray:
    """`seconds` of a file's audio from `start_s`, mono 8 kHz float32, decoded by ffmpeg."""
    command = [ffmpeg, "-hide_banner", "-loglevel", "error", "-ss", f"{start_s}", "-t", f"{seconds}", "-i", str(path)]
    raw = subprocess.run([*command, "-ac", "1", "-ar", "8000", "-f", "f32le", "-"], capture_output=True, check=True)
    return np.frombuffer(raw.stdout, dtype=np.float32)


def test_cli_export_plays_the_recorded_song_from_where_the_dance_began(tmp_path: Path) -> None:
    """A dance generated 2 s into its song keeps the song and the offset in its npz; `odoriko export` to MP4
    then plays the song from 2 s (before, from 0 s: picture and sound 2 s apart), or as --music-offset says."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="MP4 export needs imageio-ffmpeg")
    from odoriko_core.cli import main
    from odoriko_core.export.npz import npz_bytes

    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    song = REPO / "assets" / "audio" / "happy_electronic_1.ogg"
    clip = dance_clip(TALL, frames=30)
    clip = replace(clip, metadata={**clip.metadata, "music": str(song), "music_offset_s": "2"})
    (tmp_path / "dance.npz").write_bytes(npz_bytes(clip, body_model_id="test"))
    for name, flags, offset in (("recorded", [], 2.0), ("given", ["--music-offset", "5"], 5.0)):
        out = tmp_path / f"{name}.mp4"
        command = ["export", str(tmp_path / "dance.npz"), "--format", "mp4", "--video-size", "64x48"]
        assert main([*command, "--out", str(out), *flags]) == 0
        heard = _pcm(ffmpeg, out, seconds=1.0)
        matches = {
            start: np.corrcoef(heard, _pcm(ffmpeg, song, start_s=start)[: len(heard)])[0, 1] for start in (0.0, offset)
        }
        assert matches[offset] > 0.9 and matches[offset] > matches[0.0] + 0.3, matches


def test_labels_of_bodies_standing_close_are_stacked_not_overlapped() -> None:
    """Six labels 40 px apart, each 90 px wide: every box clear of every other, each still centred over its
    body, the first where it always was."""
    from odoriko_core.export.video import label_boxes

    anchors = np.array([[100.0 + 40 * i, 300.0] for i in range(6)])
    boxes = label_boxes([(90.0, 30.0)] * 6, anchors)
    assert boxes[0] == (55.0, 266.0, 145.0, 296.0)
    for i, a in enumerate(boxes):
        assert (a[0] + a[2]) / 2 == anchors[i, 0]
        for b in boxes[i + 1 :]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)
    apart = label_boxes([(90.0, 30.0)] * 2, np.array([[100.0, 300.0], [300.0, 300.0]]))
    assert apart[0][1] == apart[1][1]  # far enough apart: side by side, at one height


def test_a_clip_resampled_to_an_editor_s_rate_keeps_its_duration_and_its_poses() -> None:
    """20 → 60 fps: every third frame is an original one, frames between lie on the great arc between their
    neighbours (slerp, not a blend of axis-angles), and the root moves linearly; 20 → 24 fps keeps the
    duration. The CLI's --fps writes BVH at the asked rate."""
    from scipy.spatial.transform import Rotation

    from odoriko_core.motion import resample

    clip = dance_clip(TALL, frames=40)
    fast = resample(clip, 60)
    assert fast.fps == 60 and fast.num_frames == 120 and fast.duration == clip.duration
    np.testing.assert_allclose(fast.body_pose[-2:], clip.body_pose[[-1, -1]], atol=1e-9)  # past the last frame: held
    np.testing.assert_allclose(fast.body_pose[::3], clip.body_pose, atol=1e-9)
    np.testing.assert_allclose(fast.transl[1], (2 * clip.transl[0] + clip.transl[1]) / 3, atol=1e-12)
    a, b = (Rotation.from_rotvec(clip.body_pose[i, 5]) for i in (0, 1))
    between = Rotation.from_rotvec(fast.body_pose[1, 5])
    assert abs((a.inv() * between).magnitude() - (a.inv() * b).magnitude() / 3) < 1e-9
    film = resample(clip, 24)
    assert film.num_frames == 48 and film.duration == clip.duration and film.metadata == clip.metadata
    with pytest.raises(ValueError, match="fps"):
        resample(clip, 0)


def test_cli_export_writes_bvh_at_the_frame_rate_asked(tmp_path: Path) -> None:
    from odoriko_core.cli import main
    from odoriko_core.export.bvh import bvh_text
    from odoriko_core.export.npz import npz_bytes

    (tmp_path / "clip.npz").write_bytes(npz_bytes(dance_clip(TALL, frames=40), body_model_id="test"))
    assert (
        main(
            [
                "export",
                str(tmp_path / "clip.npz"),
                "--format",
                "bvh-m",
                "--fps",
                "30",
                "--out",
                str(tmp_path / "at30.bvh"),
            ]
        )
        == 0
    )
    text = (tmp_path / "at30.bvh").read_text()
    assert "Frames: 60" in text and "Frame Time: 0.0333333" in text
    # The same motion at matching times: every 0.1 s is frame 2k at 20 fps and frame 3k at 30 (metres: x100
    # undoes the helper's centimetres).
    at20 = bvh_world_joints(bvh_text(dance_clip(TALL, frames=40), BodyModel.load("female"), metres=True))
    at30 = bvh_world_joints(text)
    for name in ("pelvis", "left_foot", "right_wrist"):
        error = np.abs(at30[name][0:60:3] - at20[name][0:40:2]).max() * 100
        assert error < 1e-3, (name, error)


def test_cli_mp4s_label_bodies_as_the_studio_does(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import odoriko_core.export
    from odoriko_core.cli import main
    from odoriko_core.export.npz import npz_bytes

    asked: dict = {}
    monkeypatch.setattr(odoriko_core.export, "export_clips", lambda clips, **options: asked.update(options) or [])
    for name, shape in (("a.npz", TALL), ("b.npz", SHORT)):
        (tmp_path / name).write_bytes(npz_bytes(dance_clip(shape, frames=4), body_model_id="test"))
    assert main(["export", str(tmp_path / "a.npz"), str(tmp_path / "b.npz"), "--format", "mp4", "--out", "x.mp4"]) == 0
    assert asked["labels"] == ["1 · female\nβ0 +2.0, β1 -1.0", "2 · male\nβ0 -1.5, β1 +1.0"]


def test_the_cli_offers_every_export_format_in_the_library_s_order() -> None:
    """The CLI keeps its own list (parsing flags must not import the exporters); it must not drift."""
    from odoriko_core.cli import EXPORT_FORMATS, SKELETON_PRESETS
    from odoriko_core.export import FORMATS
    from odoriko_core.export.skeletons import PRESETS

    assert EXPORT_FORMATS == FORMATS and SKELETON_PRESETS == tuple(PRESETS)


def test_the_studio_exports_at_the_frame_rate_and_on_the_skeleton_chosen(bodies: dict[str, BodyModel]) -> None:
    from odoriko_core.export.skeletons import PRESETS
    from studio.panels.export_panel import FRAME_RATES, SKELETON_LABELS, ExportChoice, ExportRequest, build_export

    clip = dance_clip(TALL, frames=40)
    request = ExportRequest(
        clips=(clip,),
        bodies=(bodies["female"],),
        condition="a dance",
        colours=((86, 148, 220),),
        labels=("1",),
        soundtrack=None,
    )
    names = ("size", "weight", *(f"β{index}" for index in range(2, 10)))
    as_made = build_export(request, choice=ExportChoice("bvh-m", fps=FRAME_RATES["20 fps (as made)"]), beta_names=names)
    film = build_export(request, choice=ExportChoice("bvh-m", fps=24.0), beta_names=names)
    assert b"Frames: 40" in as_made.data and b"Frame Time: 0.05" in as_made.data
    assert b"Frames: 48" in film.data and b"Frame Time: 0.04166667" in film.data
    assert set(SKELETON_LABELS.values()) == set(PRESETS)
    unreal = build_export(request, choice=ExportChoice("bvh-m", skeleton="ue5"), beta_names=names)
    assert b"ROOT root\n" in unreal.data and b"JOINT pelvis\n" in unreal.data and b"thigh_l" in unreal.data


def test_every_format_carries_the_provenance_of_its_bodies(tmp_path: Path) -> None:
    """The condition, the weights' digest, the software and the body's licence, read back from the npz,
    the BVH's comment, the glTF asset's extras and the MP4's comment tag; a prompt with quotes, braces and
    a line break stays inside its record."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="MP4 export needs imageio-ffmpeg")
    from bvh import Bvh

    from odoriko_core.export.provenance import BVH_COMMENT, read_provenance
    from odoriko_core.pipeline import Odoriko

    model = Odoriko.untrained()
    prompt = 'a "walk"\nthen } # {'
    clip = model.generate(text=prompt, shapes=[Shape("female")], num_frames=8, steps=1, seed=5)[0]
    expected = dict(clip.metadata)
    assert expected["prompt"] == prompt and expected["seed"] == "5"
    assert expected["checkpoint"] == "untrained" and expected["software"].startswith("odoriko-studio ")
    assert "Apache-2.0" in expected["body_licence"]
    body = model.body("female")
    written = {
        format: export_clips(
            [clip], format=format, path=tmp_path / f"clip.{format}", body_models=[body], size=(64, 48)
        )[0]
        for format in ("npz", "bvh", "glb", "mp4")
    }
    assert load_npz(written["npz"]).metadata.items() >= expected.items()  # beside its physical measures
    expected = {key: value for key, value in expected.items() if value}  # the others leave empty fields out
    assert "music" not in expected and "prompt" in expected
    text = written["bvh"].read_text()
    (comment,) = [line for line in text.splitlines() if line.startswith(BVH_COMMENT)]

    def carries(records: list[dict[str, str]]) -> bool:  # the export adds the body's physical measures
        return len(records) == 1 and records[0].items() >= expected.items()

    assert carries(read_provenance(comment[len(BVH_COMMENT) :]))
    assert len(Bvh(text).get_joints_names()) == 24  # a reader still sees the skeleton
    assert carries(pygltflib.GLTF2().load(str(written["glb"])).asset.extras["odoriko"])
    tags = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(written["mp4"]), "-f", "ffmetadata", "-"],
        capture_output=True,
        text=True,
    ).stdout
    (tag,) = [line for line in tags.splitlines() if line.startswith("comment=")]
    unescaped = re.sub(r"\\(.)", r"\1", tag[len("comment=") :])  # ffmetadata escapes \, =, ; and #
    assert carries(read_provenance(unescaped))


def test_files_of_a_dance_are_named_from_its_song_and_glb_nodes_from_each_body(
    tmp_path: Path, comparison: tuple
) -> None:
    clips, models = comparison
    dance = [replace(clip, metadata={"music": "/songs/happy_electronic_1.ogg", "prompt": ""}) for clip in clips]
    (path,) = export_clips(dance[:1], format="npz", path=tmp_path, body_models=models[:1])
    assert path.name == "dance_to_happy_electronic_1.npz"
    estimated = replace(clips[0], metadata={"estimated_from": "/uploads/jump.mp4"})
    (path,) = export_clips([estimated], format="npz", path=tmp_path, body_models=models[:1])
    assert path.name == "estimated_from_jump.npz"
    gltf = pygltflib.GLTF2.load_from_bytes(export_to_bytes(clips, format="glb", body_models=models).data)
    names = {node.name for node in gltf.nodes}
    for index, (clip, body) in enumerate(zip(clips, models, strict=True)):
        armature = f"b{index + 1}_{shape_name(clip.shape, names=body.data.beta_names)}"
        assert armature in names and f"{armature}_mesh" in names, names
        assert clip.shape.gender in armature


def test_a_long_walk_s_mp4_follows_the_row_so_every_body_stays_tall(bodies: dict[str, BodyModel]) -> None:
    """A fixed camera on a 14 s walk left the bodies 35-87 px tall of 480; the camera now follows the
    row's centre whenever a body would stand under 150 px, and a short clip keeps its fixed camera."""
    from odoriko_core.export.placement import side_by_side
    from odoriko_core.export.video import MIN_BODY_SHARE, frame_cameras
    from odoriko_core.motion.kinematics import clip_vertices

    frames = 280
    walks = []
    for shape in (TALL, SHORT):
        upright = matrix_to_axis_angle(torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)).numpy()
        transl = np.stack((np.zeros(frames), np.linspace(0.0, 16.0, frames), np.full(frames, 0.95)), axis=-1)
        walks.append(MotionClip(np.tile(upright, (frames, 1)), np.zeros((frames, 21, 3)), transl, shape, fps=20.0))
    models = [bodies[shape.gender] for shape in (TALL, SHORT)]
    offsets = side_by_side(2)
    size = (640, 480)
    cameras = frame_cameras(walks, models, offsets=offsets, size=size)
    assert len(cameras) == frames and cameras[0] is not cameras[-1]  # it moves
    for frame in range(0, frames, 40):
        for clip, body, offset in zip(walks, models, offsets, strict=True):
            pixels = cameras[frame].project(clip_vertices(clip.slice(frame, frame + 1), body).numpy()[0] + offset)
            assert np.ptp(pixels[:, 1]) >= MIN_BODY_SHARE * size[1], frame
            assert 0 <= pixels[:, 0].min() and pixels[:, 0].max() <= size[0]  # inside the frame
            assert 0 <= pixels[:, 1].min() and pixels[:, 1].max() <= size[1]
    short = [clip.slice(0, 20) for clip in walks]
    fixed = frame_cameras(short, models, offsets=offsets, size=size)
    assert all(camera is fixed[0] for camera in fixed)


@pytest.mark.parametrize("skeleton", ["mixamo", "ue5", "unity"])
def test_a_retarget_preset_s_bvh_names_its_bones_and_stands_on_a_floor_root(
    tmp_path: Path, comparison: tuple, skeleton: str
) -> None:
    """Every joint where the SMPL export puts it (within 0.1 mm), under the preset's names, below a root
    bone on the floor under the pelvis that carries the travel; in place, the root and the body stay."""
    from odoriko_core.export.bvh import bvh_text
    from odoriko_core.export.skeletons import PRESETS

    clips, models = comparison
    clip, body = clips[0], models[0]
    chosen = PRESETS[skeleton]
    smpl = bvh_world_joints(bvh_text(clip, body))
    moving = bvh_world_joints(bvh_text(clip, body, skeleton=skeleton))
    assert set(moving) == {*chosen.bones, chosen.root}
    for smpl_name, bone in zip(SMPL_JOINT_NAMES, chosen.bones, strict=True):
        np.testing.assert_allclose(moving[bone], smpl[smpl_name], atol=1e-4)
    root = moving[chosen.root]
    np.testing.assert_allclose(root[:, 2], 0.0, atol=1e-9)  # on the floor
    np.testing.assert_allclose(root[:, :2], smpl["pelvis"][:, :2], atol=1e-6)  # under the pelvis
    still = bvh_world_joints(bvh_text(clip, body, skeleton=skeleton, in_place=True))
    np.testing.assert_allclose(still[chosen.root], np.broadcast_to(root[:1], root.shape), atol=1e-9)
    np.testing.assert_allclose(
        still[chosen.bones[0]][:, :2], np.broadcast_to(root[:1, :2], root[:, :2].shape), atol=1e-6
    )
    np.testing.assert_allclose(still[chosen.bones[0]][:, 2], smpl["pelvis"][:, 2], atol=1e-6)  # its height kept


BLENDER = shutil.which("blender")


def _blender_rig(path: Path) -> dict:
    """The armature Blender's own importer makes of `path` (tests/blender/import_rig.py)."""
    script = Path(__file__).parent / "blender" / "import_rig.py"
    run = subprocess.run(
        [BLENDER, "-b", "--factory-startup", "--python", str(script), "--", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = [line for line in run.stdout.splitlines() if line.startswith("RIG")]
    assert lines, run.stdout[-2000:] + run.stderr[-2000:]
    return json.loads(lines[0][3:])


@pytest.mark.skipif(BLENDER is None, reason="Blender is not installed (.ci/run installs Debian's)")
@pytest.mark.parametrize("format", ["glb", "bvh-m", "fbx"])
def test_each_retarget_preset_imports_into_blender_with_its_names_and_the_feet_in_place(
    tmp_path: Path, format: str
) -> None:
    """Blender's own importers: the preset's bone names under its root bone, and the feet (ankles and toe
    bases) where the SMPL export's are, within 1 cm, at two frames of a walk; an FBX's where the SMPL GLB's
    are (Blender wrote it from the GLB)."""
    from odoriko_core.data.corpus import generate_clip
    from odoriko_core.export.skeletons import PRESETS

    clip = next(sample for i in range(40) if "walk" in (sample := generate_clip(i, seed=0)).families).clip
    body = BodyModel.load(clip.shape.gender)
    rigs = {}
    for name in PRESETS:
        (path,) = export_clips([clip], format=format, path=tmp_path / name, body_models=[body], skeleton=name)
        rigs[name] = _blender_rig(path)
    baseline = rigs["smpl"]
    if format == "fbx":
        (path,) = export_clips([clip], format="glb", path=tmp_path / "smpl", body_models=[body])
        baseline = _blender_rig(path)
    feet = [SMPL_JOINT_NAMES.index(joint) for joint in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    for name, chosen in PRESETS.items():
        parents = rigs[name]["parents"]
        assert set(chosen.bones) <= set(parents), name
        if chosen.root is not None:
            assert parents[chosen.root] is None and parents[chosen.bones[0]] == chosen.root
        for frame in ("1", "10"):
            for joint in feet:
                theirs = np.array(rigs[name]["heads"][frame][chosen.bones[joint]])
                smpl = np.array(baseline["heads"][frame][SMPL_JOINT_NAMES[joint]])
                assert np.linalg.norm(theirs - smpl) < 0.01, (name, frame, SMPL_JOINT_NAMES[joint])


def test_fbx_without_blender_is_one_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ODORIKO_BLENDER", str(tmp_path / "no-blender"))
    clip = dance_clip(TALL, frames=4)
    with pytest.raises(RuntimeError, match="FBX export needs Blender"):
        export_clips([clip], format="fbx", path=tmp_path / "out.fbx", body_models=[BodyModel.load("female")])
    assert not list(tmp_path.iterdir())  # nothing left behind
