"""The bundled procedural body: SMPL layout, a closed mesh, sensible shape directions and a usable rig.

Everything is checked on the shipped files through smplx's own LBS, the code path real SMPL files take.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial
import smplx.lbs
import torch
import trimesh

from odoriko_core.body import build
from odoriko_core.body.files import read_body_model_file
from odoriko_core.skeleton import LEFT_RIGHT_PAIRS, SMPL_PARENTS

ASSETS = Path(__file__).resolve().parents[1] / "assets" / "body"
GENDERS = ("female", "male", "neutral")
LEFT_LEG, RIGHT_LEG = (1, 4, 7, 10), (2, 5, 8, 11)
LEFT_ARM, RIGHT_ARM = (13, 16, 18, 20, 22), (14, 17, 19, 21, 23)
TRUNK = (0, 3, 6, 9, 12, 15)


@functools.cache
def load(gender: str) -> dict[str, np.ndarray]:
    with np.load(ASSETS / build.GENDER_FILES[gender], allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def shaped(gender: str, betas: np.ndarray) -> np.ndarray:
    data = load(gender)
    return data["v_template"] + data["shapedirs"].astype(np.float64) @ np.asarray(betas, dtype=np.float64)


def beta(k: int, value: float) -> np.ndarray:
    out = np.zeros(10)
    out[k] = value
    return out


def lbs(gender: str, pose: np.ndarray, betas: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """smplx's LBS on the file's arrays; pose is (24, 3) axis-angle. Returns vertices and joints."""
    data = load(gender)
    t = functools.partial(torch.as_tensor, dtype=torch.float64)
    parents = torch.as_tensor(data["kintree_table"][0].astype(np.int64))
    parents[0] = -1
    vertices, joints = smplx.lbs.lbs(
        t(np.zeros(10) if betas is None else betas)[None],
        t(pose).reshape(1, -1),
        t(data["v_template"]),
        t(data["shapedirs"]),
        t(data["posedirs"].reshape(-1, data["posedirs"].shape[-1]).T),
        t(data["J_regressor"]),
        parents,
        t(data["weights"]),
    )
    return vertices[0].numpy(), joints[0].numpy()


def face_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = verts[faces]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def face_areas(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(face_normals(verts, faces), axis=1)


def height(verts: np.ndarray) -> float:
    return float(np.ptp(verts[:, 1]))


def rest_joints(gender: str, betas: np.ndarray) -> np.ndarray:
    return load(gender)["J_regressor"] @ shaped(gender, betas)


def mirror_map(verts: np.ndarray) -> tuple[np.ndarray, float]:
    distance, index = scipy.spatial.cKDTree(verts).query(verts * (-1.0, 1.0, 1.0))
    return index, float(distance.max())


def rigid_transforms(gender: str, pose: np.ndarray) -> np.ndarray:
    """(24, 4, 4) world transforms of the bones minus their rest offsets, as LBS applies them."""
    joints = rest_joints(gender, np.zeros(10))
    out = np.zeros((24, 4, 4))
    for j in range(24):
        angle = np.linalg.norm(pose[j])
        rot = np.eye(3)
        if angle > 0:
            k = pose[j] / angle
            kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            rot = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx
        local = np.eye(4)
        local[:3, :3] = rot
        local[:3, 3] = joints[j] - (joints[SMPL_PARENTS[j]] if j else 0.0)
        out[j] = local if j == 0 else out[SMPL_PARENTS[j]] @ local
    for j in range(24):
        out[j, :3, 3] -= out[j, :3, :3] @ joints[j]
    return out


# --------------------------------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gender", GENDERS)
def test_files_have_smpl_layout(gender: str) -> None:
    path = ASSETS / build.GENDER_FILES[gender]
    assert path.stat().st_size < 4_000_000
    data = load(gender)
    v = len(data["v_template"])
    assert data["v_template"].shape == (v, 3) and data["v_template"].dtype == np.float64
    assert data["shapedirs"].shape == (v, 3, 10)
    assert data["posedirs"].shape == (v, 3, 207) and not np.any(data["posedirs"])
    assert data["J_regressor"].shape == (24, v) and data["weights"].shape == (v, 24)
    assert data["kintree_table"].dtype == np.int64 and data["f"].dtype == np.int64
    assert data["kintree_table"][0, 0] == 4294967295
    assert data["kintree_table"][0, 1:].tolist() == list(SMPL_PARENTS[1:])
    assert data["kintree_table"][1].tolist() == list(range(24))
    assert data["f"].shape[1] == 3 and data["f"].min() == 0 and data["f"].max() == v - 1
    assert data["landmark_names"].tolist() == list(build.LANDMARK_NAMES)
    assert data["landmark_vertex_ids"].dtype == np.int64
    assert data["beta_names"].tolist() == list(build.BETA_NAMES) and len(set(build.BETA_NAMES)) == 10
    assert str(data["body_model_id"]) == build.BODY_MODEL_ID and str(data["gender"]) == gender
    # the project's own reader accepts it, with its landmarks and β names
    model = read_body_model_file(path, gender=gender)
    assert model.body_model_id == build.BODY_MODEL_ID and model.beta_names == build.BETA_NAMES
    assert set(model.landmark_vertex_ids) == set(build.LANDMARK_NAMES)


def test_genders_share_topology_weights_and_landmarks() -> None:
    first = load("neutral")
    for gender in ("female", "male"):
        data = load(gender)
        for key in ("f", "weights", "landmark_vertex_ids", "kintree_table"):
            assert np.array_equal(data[key], first[key]), key


def test_smplx_smpl_class_runs_the_file() -> None:
    """smplx's SMPL module (given the arrays, as it would be given a real pickle's) poses the body."""
    data = load("male")
    struct = smplx.utils.Struct(**{key: data[key] for key in data})
    ids = dict(zip(data["landmark_names"].tolist(), data["landmark_vertex_ids"].tolist(), strict=True))
    model = smplx.SMPL("unused", data_struct=struct, vertex_ids=ids, dtype=torch.float64)
    output = model(body_pose=torch.full((1, 69), 0.1, dtype=torch.float64))
    assert output.vertices.shape == (1, len(data["v_template"]), 3)
    assert output.joints.shape == (1, 24 + len(build.LANDMARK_NAMES), 3)
    assert torch.all(torch.isfinite(output.vertices))


# --------------------------------------------------------------------------------------------------
# Surface
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gender", GENDERS)
def test_surface_is_closed_oriented_and_one_piece(gender: str) -> None:
    data = load(gender)
    mesh = trimesh.Trimesh(data["v_template"], data["f"], process=False)
    assert len(mesh.vertices) >= 3000
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0.03  # outward normals: a positive enclosed volume of a human's size (m^3)
    assert mesh.euler_number == 2
    assert len(trimesh.graph.connected_components(mesh.edges, nodes=np.arange(len(mesh.vertices)))) == 1
    assert face_areas(data["v_template"], data["f"]).min() > 1e-7
    # outward: vertices move outward along their normals when the body gets heavier
    heavier = trimesh.Trimesh(shaped(gender, beta(1, 1.0)), data["f"], process=False)
    lighter = trimesh.Trimesh(shaped(gender, beta(1, -1.0)), data["f"], process=False)
    assert heavier.volume > mesh.volume > lighter.volume


@pytest.mark.parametrize("gender", GENDERS)
def test_body_is_exactly_mirror_symmetric(gender: str) -> None:
    data = load(gender)
    mirror, gap = mirror_map(data["v_template"])
    assert gap == 0.0
    assert np.array_equal(data["shapedirs"][mirror] * np.array([-1, 1, 1])[:, None], data["shapedirs"])
    swap = np.arange(24)
    for left, right in LEFT_RIGHT_PAIRS:
        swap[left], swap[right] = right, left
    assert np.array_equal(data["weights"][mirror][:, swap], data["weights"])


def test_frame_matches_smpl() -> None:
    """y up, facing +z, left = +x, pelvis near the origin, soles at y ~ -1.1 .. -1.2, T-pose."""
    for gender in GENDERS:
        v = load(gender)["v_template"]
        j = rest_joints(gender, np.zeros(10))
        assert np.linalg.norm(j[0] - (0.0, -0.22, 0.0)) < 0.03
        assert -1.2 < v[:, 1].min() < -1.08
        assert j[1, 0] > 0 and j[16, 0] > 0 and j[20, 0] > 0.55  # left is +x; arms out along x
        assert abs(j[20, 1] - j[16, 1]) < 0.03  # arms horizontal
        nose = v[load(gender)["landmark_vertex_ids"][0]]
        toes = v[load(gender)["landmark_vertex_ids"][5]]
        assert nose[2] > j[15, 2] + 0.05 and toes[2] > j[7, 2] + 0.12  # facing +z, feet forward


@pytest.mark.parametrize("gender", GENDERS)
def test_standing_height(gender: str) -> None:
    expected = {"female": 1.63, "male": 1.76, "neutral": 1.695}[gender]
    assert abs(height(load(gender)["v_template"]) - expected) < 0.015


# --------------------------------------------------------------------------------------------------
# Shape directions
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gender", GENDERS)
def test_height_rises_monotonically_with_beta0(gender: str) -> None:
    heights = np.array([height(shaped(gender, beta(0, b))) for b in np.linspace(-3, 3, 25)])
    assert np.all(np.diff(heights) > 0)
    per_unit = (heights[-1] - heights[0]) / 6 / heights[12]
    assert 0.04 <= per_unit <= 0.05


def test_female_hips_are_wider_relative_to_shoulders() -> None:
    def ratio(gender: str) -> float:
        j = rest_joints(gender, np.zeros(10))
        return float(np.linalg.norm(j[1] - j[2]) / np.linalg.norm(j[16] - j[17]))

    assert ratio("female") > ratio("neutral") > ratio("male")
    assert ratio("female") - ratio("male") > 0.08


def test_male_is_broader_and_female_fuller_at_the_hips() -> None:
    male, female = load("male")["v_template"], load("female")["v_template"]

    trunk = np.isin(np.argmax(load("male")["weights"], axis=1), (0, 1, 2, 3, 6, 9, 12, 13, 14))

    def width(v: np.ndarray, lo: float, hi: float) -> float:
        band = (v[:, 1] > lo) & (v[:, 1] < hi) & trunk
        return float(np.ptp(v[band, 0]))

    jm, jf = rest_joints("male", np.zeros(10)), rest_joints("female", np.zeros(10))
    assert width(male, jm[16, 1] - 0.12, jm[16, 1] - 0.06) > width(female, jf[16, 1] - 0.12, jf[16, 1] - 0.06)
    assert width(female, jf[1, 1] - 0.03, jf[1, 1] + 0.03) > width(male, jm[1, 1] - 0.03, jm[1, 1] + 0.03)
    hand = lambda j, v: np.ptp(v[v[:, 0] > j[20, 0]][:, 0])  # noqa: E731
    assert hand(jm, male) > hand(jf, female)

    def bust(j: np.ndarray, v: np.ndarray) -> float:
        """How far the chest stands out in front of the sternum at nipple height."""
        band = (np.abs(v[:, 1] - j[9, 1]) < 0.03) & (v[:, 2] > j[9, 2])
        sternum = v[band & (np.abs(v[:, 0]) < 0.012), 2].max()
        return float(v[band & (np.abs(v[:, 0]) < 0.14), 2].max() - sternum)

    assert bust(jf, female) > 0.015 > 0.004 > bust(jm, male)


@pytest.mark.parametrize("gender", GENDERS)
def test_leg_length_follows_beta2(gender: str) -> None:
    def leg(b: float) -> float:
        j = rest_joints(gender, beta(2, b))
        return float(np.linalg.norm(j[1] - j[4]) + np.linalg.norm(j[4] - j[7]))

    lengths = np.array([leg(b) for b in np.linspace(-3, 3, 13)])
    assert np.all(np.diff(lengths) > 0)
    assert 0.035 < (lengths[-1] - lengths[0]) / 6 / lengths[6] < 0.055


@pytest.mark.parametrize("gender", GENDERS)
def test_each_beta_does_its_one_thing(gender: str) -> None:
    """The named measurement of each direction changes most, per unit β, in the documented sense."""

    def measures(betas: np.ndarray) -> dict[str, float]:
        v, j = shaped(gender, betas), rest_joints(gender, betas)
        torso_band = (np.abs(v[:, 0]) < 0.25) & (v[:, 1] > j[1, 1]) & (v[:, 1] < j[16, 1])
        waist = torso_band & (np.abs(v[:, 1] - j[3, 1]) < 0.02)
        chest = torso_band & (np.abs(v[:, 1] - j[9, 1]) < 0.02) & (np.abs(v[:, 0]) < 0.05)
        head = v[:, 1] > j[15, 1]
        return {
            "height": height(v),
            "waist_width": float(np.ptp(v[waist, 0])),
            "legs": float(np.linalg.norm(j[1] - j[4]) + np.linalg.norm(j[4] - j[7])),
            "torso": float(j[12, 1] - j[0, 1]),
            "shoulders": float(j[16, 0] - j[17, 0]),
            "hips": float(np.ptp(v[torso_band & (np.abs(v[:, 1] - j[1, 1]) < 0.02), 0])),
            "arms": float(np.linalg.norm(j[16] - j[18]) + np.linalg.norm(j[18] - j[20])),
            "chest": float(np.ptp(v[chest, 2])),
            "belly": float(v[waist & (np.abs(v[:, 0]) < 0.04), 2].max()),
            "head": float(np.ptp(v[head, 1])),
        }

    base = measures(np.zeros(10))
    expected = {0: "height", 1: "waist_width", 2: "legs", 3: "torso", 4: "shoulders", 5: "hips", 6: "arms",
                7: "chest", 8: "belly", 9: "head"}  # fmt: skip
    for k, name in expected.items():
        plus, minus = measures(beta(k, 1.0)), measures(beta(k, -1.0))
        assert plus[name] > base[name] > minus[name], (k, name)
        relative = {m: abs(plus[m] - minus[m]) / abs(base[m]) for m in base}
        if k not in (0, 1):  # size and girth change many measures at once, by design
            others = {m: r for m, r in relative.items() if m not in (name, "height", "waist_width", "hips")}
            assert relative[name] >= max(others.values()), (k, name, relative)


def limb_segments(gender: str, betas: np.ndarray) -> list[tuple[int, np.ndarray, np.ndarray]]:
    j = rest_joints(gender, betas)
    bones = {1: 4, 2: 5, 4: 7, 5: 8, 16: 18, 17: 19, 18: 20, 19: 21}
    return [(bone, j[bone], j[child]) for bone, child in bones.items()]


def radial_offsets(verts: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    axis = (b - a) / np.linalg.norm(b - a)
    t = (verts - a) @ axis / np.linalg.norm(b - a)
    return verts - a - np.outer(t * np.linalg.norm(b - a), axis), t


@pytest.mark.parametrize("gender", GENDERS)
@pytest.mark.parametrize("k", range(10))
def test_extreme_betas_keep_the_body_valid(gender: str, k: int) -> None:
    data = load(gender)
    faces, weights = data["f"], data["weights"]
    rest = data["v_template"]
    n0 = face_normals(rest, faces)
    dominant = np.argmax(weights, axis=1)
    rest_segments = {bone: (a, b) for bone, a, b in limb_segments(gender, np.zeros(10))}
    for value in (-3.0, 3.0):
        v = shaped(gender, beta(k, value))
        n = face_normals(v, faces)
        cos = np.sum(n * n0, axis=1) / np.linalg.norm(n, axis=1) / np.linalg.norm(n0, axis=1)
        assert np.mean(cos < 0.0) < 0.005 and np.mean(cos < 0.5) < 0.01
        # limbs keep a positive girth and nothing passes through a bone's axis
        for bone, a, b in limb_segments(gender, beta(k, value)):
            rigid = weights[:, bone] == 1.0
            offset, t = radial_offsets(v[rigid], a, b)
            offset0, _ = radial_offsets(rest[rigid], *rest_segments[bone])
            inner = (t > 0.1) & (t < 0.9)
            assert np.linalg.norm(offset[inner], axis=1).min() > 0.01, (bone, value)
            assert np.all(np.sum(offset[inner] * offset0[inner], axis=1) > 0), (bone, value)
        # the legs stay apart and the arms stay out of the trunk
        j = rest_joints(gender, beta(k, value))
        below_crotch = v[:, 1] < j[1, 1] - 0.12
        assert np.all(v[below_crotch & np.isin(dominant, LEFT_LEG), 0] > 0.003)
        trunk_band = np.isin(dominant, (3, 6, 9)) & (v[:, 1] > j[16, 1] - 0.1)
        upper_arm = (dominant == 16) & (rest[:, 0] > rest_segments[16][0][0] + 0.05)
        assert v[upper_arm, 0].min() > v[trunk_band, 0].max() + 0.005


# --------------------------------------------------------------------------------------------------
# Rig
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gender", GENDERS)
def test_regressor_lands_on_the_designed_joints(gender: str) -> None:
    data = load(gender)
    regressor = data["J_regressor"]
    assert np.all(regressor >= 0.0) and np.allclose(regressor.sum(axis=1), 1.0, atol=1e-12)
    designed = build.design_joints(build.GENDER_DIMS[gender], build.Controls())
    assert np.abs(regressor @ data["v_template"] - designed).max() < 1e-6
    # joints follow the shape: within a few mm of where the design puts them at β = ±2
    for k in range(10):
        for value in (-2.0, 2.0):
            betas = beta(k, value)
            design = build.design_joints(build.GENDER_DIMS[gender], build.controls_for(betas))
            assert np.abs(rest_joints(gender, betas) - design).max() < 0.01, (k, value)


def test_weights_are_sparse_normalised_and_non_negative() -> None:
    w = load("neutral")["weights"]
    assert np.all(w >= 0.0) and np.allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert np.count_nonzero(w, axis=1).max() <= 4
    # any vertex more than 95 % one bone's is entirely that bone's: it moves rigidly with it
    assert np.all(w[w.max(axis=1) > 0.95].max(axis=1) == 1.0)


def test_dominant_bone_is_on_the_vertex_own_limb() -> None:
    data = load("neutral")
    v, dominant = data["v_template"], np.argmax(data["weights"], axis=1)
    j = rest_joints("neutral", np.zeros(10))
    x, y = v[:, 0], v[:, 1]
    arm_zone = (np.abs(x) > 0.2) & (y > j[3, 1])
    assert np.all(np.isin(dominant[arm_zone & (x > 0)], LEFT_ARM))
    assert np.all(np.isin(dominant[arm_zone & (x < 0)], RIGHT_ARM))
    # below the crotch; the top of the inner thigh, right by the crotch, blends into the pelvis
    leg_zone = (y < j[1, 1] - 0.16) | ((y < j[1, 1] - 0.11) & (np.abs(x) > 0.04))
    assert np.all(np.isin(dominant[leg_zone & (x > 0)], LEFT_LEG))
    assert np.all(np.isin(dominant[leg_zone & (x < 0)], RIGHT_LEG))
    core = (np.abs(x) < 0.06) & (y > j[1, 1] + 0.05)
    assert np.all(np.isin(dominant[core], TRUNK))
    head = y > j[15, 1] + 0.03
    assert np.all(dominant[head] == 15)
    # forearm, hand and shin/foot vertices are never dominated by a bone two joints up
    assert np.all(np.isin(dominant[x > j[18, 0] + 0.05], (18, 20, 22)))
    assert np.all(np.isin(dominant[y < j[4, 1] - 0.06], (4, 5, 7, 8, 10, 11)))
    # left and right never share a vertex
    w = data["weights"]
    left, right = w[:, LEFT_LEG + LEFT_ARM].sum(axis=1) > 0, w[:, RIGHT_LEG + RIGHT_ARM].sum(axis=1) > 0
    assert not np.any(left & right)
    mirror, _ = mirror_map(v)
    swap = np.arange(24)
    for left, right in LEFT_RIGHT_PAIRS:
        swap[left], swap[right] = right, left
    assert np.array_equal(swap[dominant[mirror]], dominant)


BENDS = {
    "left_knee_90": (4, (np.pi / 2, 0.0, 0.0)),
    "left_elbow_90_forward": (18, (0.0, -np.pi / 2, 0.0)),
    "left_elbow_90_up": (18, (0.0, 0.0, np.pi / 2)),
    "right_knee_90": (5, (np.pi / 2, 0.0, 0.0)),
}


@pytest.mark.parametrize("gender", ("female", "male"))
@pytest.mark.parametrize("name", sorted(BENDS))
def test_knee_and_elbow_bend_rigidly_away_from_the_joint(gender: str, name: str) -> None:
    bone, axis_angle = BENDS[name]
    pose = np.zeros((24, 3))
    pose[bone] = axis_angle
    data = load(gender)
    posed, joints = lbs(gender, pose)
    rest = data["v_template"]
    transforms = rigid_transforms(gender, pose)
    homogeneous = np.concatenate([rest, np.ones((len(rest), 1))], axis=1)
    dominant = np.argmax(data["weights"], axis=1)
    rigid = np.einsum("vij,vj->vi", transforms[dominant], homogeneous)[:, :3]
    # vertices fully on the bent bone (and its children) move exactly with it
    chain = [b for b in range(24) if b == bone or bone in _ancestors(b)]
    on_bone = data["weights"][:, chain].sum(axis=1) == 1.0
    assert on_bone.sum() > 100
    assert np.abs(posed[on_bone] - rigid[on_bone]).max() < 1e-6
    # everywhere else within a few cm of the rigid motion of the dominant bone, except near the joint
    joint = rest_joints(gender, np.zeros(10))[bone]
    far = np.linalg.norm(rest - joint, axis=1) > 0.09
    error = np.linalg.norm(posed - rigid, axis=1)
    assert error[far].max() < 0.02
    assert error.max() < 0.08
    # no collapsed triangles and no tearing
    ratio = face_areas(posed, data["f"]) / face_areas(rest, data["f"])
    assert np.mean(ratio < 0.05) < 0.002 and ratio.max() < 4.0


@pytest.mark.parametrize("gender", ("female", "male"))
@pytest.mark.parametrize(
    ("bone", "axis_angle"),
    [(1, (-np.pi / 2, 0, 0)), (1, (np.pi / 2, 0, 0)), (16, (0, 0, -np.pi / 2)), (16, (0, 0, np.pi / 2)),
     (16, (0, -np.pi / 2, 0)), (16, (0, np.pi / 2, 0))],
)  # fmt: skip
def test_hips_and_shoulders_bend_90_without_collapse(gender: str, bone: int, axis_angle: tuple) -> None:
    pose = np.zeros((24, 3))
    pose[bone] = axis_angle
    data = load(gender)
    posed, _ = lbs(gender, pose)
    ratio = face_areas(posed, data["f"]) / face_areas(data["v_template"], data["f"])
    assert np.mean(ratio < 0.05) < 0.005 and ratio.max() < 5.0
    edges = np.concatenate([data["f"][:, [0, 1]], data["f"][:, [1, 2]], data["f"][:, [2, 0]]])
    stretch = np.linalg.norm(posed[edges[:, 0]] - posed[edges[:, 1]], axis=1) / np.linalg.norm(
        data["v_template"][edges[:, 0]] - data["v_template"][edges[:, 1]], axis=1
    )
    # LBS stretches the crotch and armpit; "no tearing": a few edges at most 4x, under 1 % beyond 2x
    assert stretch.max() < 4.0 and np.mean(stretch > 2.0) < 0.01


def _ancestors(j: int) -> set[int]:
    out = set()
    while SMPL_PARENTS[j] >= 0:
        j = SMPL_PARENTS[j]
        out.add(j)
    return out


def test_landmarks_sit_where_their_names_say() -> None:
    data = load("neutral")
    v = data["v_template"]
    ids = dict(zip(data["landmark_names"].tolist(), data["landmark_vertex_ids"].tolist(), strict=True))
    p = {name: v[i] for name, i in ids.items()}
    j = rest_joints("neutral", np.zeros(10))
    head = v[:, 1] > j[15, 1]
    assert p["nose"][2] == v[head, 2].max() and p["nose"][0] == 0.0
    for side, s in (("l", 1), ("r", -1)):
        eye, ear = p[f"{side}eye"], p[f"{side}ear"]
        assert s * eye[0] > 0.015 and eye[1] > p["nose"][1] and eye[2] > j[15, 2] + 0.04
        assert s * ear[0] > s * eye[0] + 0.03 and ear[2] < eye[2] - 0.05
        wrist = j[20 if s == 1 else 21]
        tips = [p[f"{side}{n}"] for n in ("index", "middle", "ring", "pinky")]
        assert all(s * (t[0] - wrist[0]) > 0.13 for t in tips)
        assert all(a[2] > b[2] for a, b in zip(tips, tips[1:], strict=False))  # index (front) .. pinky (back)
        thumb = p[f"{side}thumb"]
        assert thumb[2] > tips[0][2] and s * (thumb[0] - wrist[0]) > 0.05
    for side, s in (("L", 1), ("R", -1)):
        ankle = j[7 if s == 1 else 8]
        big, small, heel = p[f"{side}BigToe"], p[f"{side}SmallToe"], p[f"{side}Heel"]
        assert big[2] > ankle[2] + 0.12 and small[2] > ankle[2] + 0.1 and heel[2] < ankle[2] - 0.04
        assert s * big[0] < s * small[0] and heel[1] < ankle[1] - 0.03


# --------------------------------------------------------------------------------------------------
# Determinism
# --------------------------------------------------------------------------------------------------


def test_npz_writer_is_byte_stable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Same arrays, different clocks, same bytes (older numpy's np.savez stamps the current time)."""
    arrays = {"a": np.arange(12.0).reshape(3, 4), "name": np.array("odoriko"), "ids": np.arange(5)}
    for name, now in (("one", 1.0e9), ("two", 1.5e9)):
        monkeypatch.setattr(time, "time", lambda now=now: now)
        build.write_npz(tmp_path / f"{name}.npz", arrays)
    assert (tmp_path / "one.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    with np.load(tmp_path / "one.npz", allow_pickle=False) as loaded:
        assert np.array_equal(loaded["a"], arrays["a"]) and str(loaded["name"]) == "odoriko"
        assert loaded["name"].shape == ()


ROUNDING_EPS = 4096
"""How far a rebuild on other CPU kernels may stray, in float64 epsilons of each array's largest
magnitude, plus one epsilon of the array's own dtype (a float32 entry may round to its neighbour). The
build computes in float64; numpy's AVX-512 loops against its AVX2 ones moved the shipped arrays by at
most 122 such epsilons (J_regressor, a least-squares solve; shapedirs 96, the vertices 2.5)."""


def assert_same_to_rounding(new: np.ndarray, old: np.ndarray, where: str) -> None:
    scale = float(np.abs(old).max(initial=0.0))
    bound = (ROUNDING_EPS * np.finfo(np.float64).eps + np.finfo(old.dtype).eps) * scale
    error = float(np.abs(new.astype(np.float64) - old).max(initial=0.0))
    assert error <= bound, f"{where}: off by {error:.3g}, more than rounding ({bound:.3g})"


def test_rebuild_reproduces_the_shipped_files(tmp_path: Path) -> None:
    """Everywhere, a rebuild has every entry, dtype and shape of the shipped files and every number to
    float rounding. The bytes are the shipped ones in the environment that built them
    (assets/body/build_environment.json: machine, C library, packages, numpy's SIMD targets, BLAS
    kernels); a CPU with more SIMD than that one rebuilds in a process told to skip the extra targets
    (`kernel_pin`). Where neither is possible, a warning says why bytes were not compared."""
    import json
    import os
    import subprocess
    import sys
    import warnings

    from odoriko_core.body.build.writer import ENVIRONMENT_FILE, build_environment, kernel_pin

    paths = build.build_body_files(tmp_path / "here")
    assert [p.name for p in paths] == [build.GENDER_FILES[g] for g in GENDERS]
    assert json.loads((tmp_path / "here" / ENVIRONMENT_FILE).read_text()) == build_environment()
    for path in paths:
        with np.load(path, allow_pickle=False) as rebuilt, np.load(ASSETS / path.name, allow_pickle=False) as shipped:
            assert rebuilt.files == shipped.files, path.name
            for key in shipped.files:
                new, old = rebuilt[key], shipped[key]
                assert (new.dtype, new.shape) == (old.dtype, old.shape), f"{path.name}:{key}"
                if old.dtype.kind == "f":
                    assert_same_to_rounding(new, old, f"{path.name}:{key}")
                else:
                    assert np.array_equal(new, old), f"{path.name}:{key}"

    recorded = json.loads((ASSETS / ENVIRONMENT_FILE).read_text())
    pin = kernel_pin(recorded)
    if pin is None:
        warnings.warn(f"bytes not compared: built with {recorded}, running {build_environment()}", stacklevel=1)
        return
    if pin:  # numpy only reads NPY_DISABLE_CPU_FEATURES when it starts: a process of its own
        out = tmp_path / "pinned"
        command = [sys.executable, "-m", "odoriko_core.body.build", "--out", str(out)]
        result = subprocess.run(command, env={**os.environ, **pin}, capture_output=True, text=True, check=False)
        assert result.returncode == 0, result.stderr[-2000:]
        assert json.loads((out / ENVIRONMENT_FILE).read_text()) == recorded, f"{pin} gave another environment"
        paths = [out / path.name for path in paths]
    for path in paths:
        assert path.read_bytes() == (ASSETS / path.name).read_bytes(), f"{path.name} (with {pin or 'no pin'})"


def test_kernel_pin_skips_only_simd_targets_this_cpu_has_beyond_the_record(monkeypatch: pytest.MonkeyPatch) -> None:
    """numpy can only be told to skip dispatch targets: a pin never asks for one the CPU lacks or for the
    baseline to go, and anything else that differs (release, BLAS kernel, C library) means no pin."""
    from odoriko_core.body.build import writer

    monkeypatch.setattr(writer, "numpy_simd", lambda: (["X86_V2"], ["X86_V3", "X86_V4", "AVX512_ICL"]))
    monkeypatch.delenv("NPY_DISABLE_CPU_FEATURES", raising=False)
    here = writer.build_environment()
    assert here["numpy_kernels"] == ["X86_V2", "X86_V3", "X86_V4", "AVX512_ICL"]
    assert writer.kernel_pin(here) == {}
    avx2 = {**here, "numpy_kernels": ["X86_V2", "X86_V3"]}
    assert writer.kernel_pin(avx2) == {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL"}
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "AVX512_SPR")  # what the user skipped stays skipped
    assert writer.kernel_pin(avx2) == {"NPY_DISABLE_CPU_FEATURES": "AVX512_SPR X86_V4 AVX512_ICL"}
    assert writer.kernel_pin({**here, "numpy_kernels": ["X86_V2", "X86_V3", "AVX512_SPR"]}) is None  # lacking
    assert writer.kernel_pin({**here, "numpy_kernels": ["X86_V3"]}) is None  # the baseline cannot be skipped
    assert writer.kernel_pin({**here, "packages": {**here["packages"], "numpy": "0.0"}}) is None
    assert writer.kernel_pin({**here, "blas": ["openblas 0.3.30 SkylakeX"]}) is None
    assert writer.kernel_pin({key: value for key, value in here.items() if key != "libc"}) is None
