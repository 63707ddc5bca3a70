"""The procedural corpus: conventions, determinism, physical sanity, shape rules, captions, music, keypoints."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.corpus import ALL_FAMILIES, build_corpus, generate_clip, load_corpus
from odoriko_core.data.corpus.anatomy import J, compose_pose, decompose, decompose_shoulder
from odoriko_core.data.corpus.captions import CONNECTORS, FRAMES, IDLE_PHRASES, PHRASES, _slots, captions
from odoriko_core.data.corpus.checks import foot_skating, leg_clearance, limit_violations
from odoriko_core.data.corpus.dance import dance
from odoriko_core.data.corpus.generate import FAMILIES
from odoriko_core.data.corpus.idle import ACTIVITIES, idle
from odoriko_core.data.corpus.music import AUDIO_DIR, analyse, catalogue, track
from odoriko_core.data.corpus.rig import REST_TO_WORLD, Rig
from odoriko_core.data.corpus.solve import solve
from odoriko_core.data.corpus.subject import make_subject
from odoriko_core.evaluation.shape_rules import corpus_rules
from odoriko_core.motion import MOTION_FPS, append_camera_root, canonicalize, clip_joints, clip_vertices, encode

# Stated thresholds (docs/corpus.md): per clip, the mean stance-foot speed; over a sample, its mean and
# the skating ratio (contact frames faster than 2.5 cm/frame). HumanML3D's own mocap scores ≈ 0.09 on
# that ratio in GMD's measurement.
CLIP_SKATING = 0.015  # m/frame
SAMPLE_SKATING = 0.006  # m/frame
SAMPLE_SKATING_RATIO = 0.10
PENETRATION = 0.01  # m below the floor, any vertex, any frame
LEG_CLEARANCE = 0.06  # m between the knees and between the ankles
SAMPLE = range(14)  # corpus clips checked in the fast tests (seed 0)


@functools.lru_cache(maxsize=2)
def _body(gender: str) -> BodyModel:
    return BodyModel.load(gender)


@functools.lru_cache(maxsize=32)
def _clip(index: int):
    return generate_clip(index, seed=0)


def _matrices(axis_angle: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis_angle).reshape(-1, 3)).as_matrix()


# --- conventions ---------------------------------------------------------------------------------


def test_rig_kinematics_and_skinning_match_the_body_model() -> None:
    shape = Shape("female", tuple(np.linspace(-1.5, 1.5, 10)))
    body = _body("female")
    rig = Rig(body, shape)
    rng = np.random.default_rng(0)
    local = Rotation.from_rotvec(rng.normal(scale=0.4, size=(6 * 22, 3))).as_matrix().reshape(6, 22, 3, 3)
    pelvis = rng.normal(size=(6, 3))
    pose = rig.forward(local, pelvis)
    rotvec = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_rotvec().reshape(6, 22, 3)
    out = body.forward(
        global_orient=rotvec[:, 0], body_pose=rotvec[:, 1:], betas=shape.betas_array(), transl=pelvis - rig.rest_pelvis
    )
    assert np.allclose(pose.positions, out.joints.numpy(), atol=1e-9)
    assert np.allclose(rig.skin(pose, rig.sole), out.vertices.numpy()[:, rig.sole.vertex_ids], atol=1e-9)
    assert np.allclose(rig.skin(pose, rig.face), out.vertices.numpy()[:, rig.face.vertex_ids], atol=1e-9)


@pytest.mark.parametrize(
    ("joint", "dof", "child", "direction"),
    [
        ("left_hip", 0, "left_knee", (0, 0, 1)),  # hip flexion: knee forward (+z in SMPL's rest frame)
        ("right_hip", 1, "right_knee", (-1, 0, 0)),  # abduction: outward (right = −x)
        ("left_knee", 0, "left_ankle", (0, 0, -1)),  # knee flexion: shank back
        ("left_ankle", 0, "left_foot", (0, 1, 0)),  # dorsiflexion: toes up
        ("left_shoulder", 0, "left_elbow", (0, 0, 1)),  # shoulder flexion from hanging: forward
        ("right_shoulder", 1, "right_elbow", (-1, 0, 0)),  # abduction: sideways
        ("spine1", 0, "neck", (0, 0, 1)),  # trunk flexion: forward
        ("spine1", 1, "neck", (1, 0, 0)),  # lateral bend to the left (+x)
    ],
)
def test_anatomical_angles_move_limbs_the_named_way(joint: str, dof: int, child: str, direction: tuple) -> None:
    rig = Rig(_body("male"), Shape("male"))
    angles = np.zeros((2, 22, 3))
    angles[1, J[joint], dof] = np.radians(30.0)
    positions = rig.forward(compose_pose(angles), np.zeros((2, 3))).positions
    moved = positions[1, J[child]] - positions[0, J[child]]
    assert moved @ np.asarray(direction, dtype=float) > 0.7 * np.linalg.norm(moved)


def test_compose_and_decompose_are_inverse() -> None:
    rng = np.random.default_rng(1)
    for joint in range(22):
        angles = rng.uniform(-0.6, 0.6, size=(20, 3))
        local = compose_pose(np.repeat(angles[:, None], 22, axis=1))[:, joint]
        back = decompose_shoulder(joint, local) if joint in (16, 17) else decompose(joint, local)
        assert np.allclose(back, angles, atol=1e-9)
    raised = np.zeros((1, 22, 3))
    raised[0, J["left_shoulder"]] = np.radians([20.0, 120.0, -80.0])  # a wave: past 90° of abduction
    local = compose_pose(raised)[:, J["left_shoulder"]]
    assert np.allclose(np.degrees(decompose_shoulder(J["left_shoulder"], local)), [[20.0, 120.0, -80.0]], atol=1e-6)


# --- one sample ----------------------------------------------------------------------------------


def test_a_sample_is_grounded_canonical_and_complete() -> None:
    for index in SAMPLE:
        sample = _clip(index)
        clip = sample.clip
        body = _body(clip.shape.gender)
        assert 40 <= clip.num_frames <= 196 and clip.fps == MOTION_FPS
        lowest = clip_vertices(clip, body)[..., 2]
        assert float(lowest.min()) == pytest.approx(0.0, abs=1e-6)  # lowest (foot) vertex on the floor
        canonical = canonicalize(clip, body)
        assert np.allclose(canonical.transl, clip.transl, atol=1e-9)
        assert np.allclose(_matrices(canonical.global_orient), _matrices(clip.global_orient), atol=1e-9)
        pelvis = clip.transl[0] + body.rest_joints(clip.shape.betas_array())[0, 0].numpy()
        assert np.allclose(pelvis[:2], 0.0, atol=1e-9)
        assert len(sample.captions) >= 3 and len(sample.template_ids) == len(sample.captions)
        assert sample.task in ("t2m", "m2d") and sample.split in ("train", "heldout")
        assert set(sample.families) <= set(ALL_FAMILIES)
        assert sample.keypoints_2d.shape == (clip.num_frames, 18, 3)
        rotation = sample.camera_rotation
        assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9) and np.linalg.det(rotation) > 0
        features, _ = encode(clip, body)
        assert append_camera_root(features, clip, rotation).shape == (clip.num_frames, 142)
        if sample.task == "m2d":
            assert sample.music_path is not None and sample.music_path.is_file()
            assert np.all((sample.beat_frames >= 0) & (sample.beat_frames < clip.num_frames))


def test_keypoints_are_the_projected_joints_plus_detector_noise() -> None:
    sample = next(_clip(i) for i in SAMPLE if (_clip(i).keypoints_2d[..., 2] > 0).mean() > 0.8)
    joints = clip_joints(sample.clip, _body(sample.clip.shape.gender)).numpy()
    camera = sample.camera
    pixels, _ = camera.project(joints[:, [J["left_knee"]]])
    detected = sample.keypoints_2d[:, 12]  # OpenPose left_knee
    seen = detected[:, 2] > 0.3
    error = np.linalg.norm(detected[seen, :2] - pixels[seen, 0], axis=1)
    assert 1.0 < np.median(error) < 8.0  # σ 2–5 px per axis
    assert (sample.keypoints_2d[..., 2] == 0).any() or sample.clip.num_frames < 60  # some points are dropped


def test_generation_is_a_pure_function_of_seed_and_index() -> None:
    a, b = generate_clip(5, seed=9), generate_clip(5, seed=9)
    assert np.array_equal(a.clip.body_pose, b.clip.body_pose) and np.array_equal(a.keypoints_2d, b.keypoints_2d)
    assert a.captions == b.captions
    other = generate_clip(6, seed=9)
    assert other.clip.shape != a.clip.shape


def test_build_corpus_is_byte_identical_and_round_trips(tmp_path: Path) -> None:
    first = build_corpus(tmp_path / "one", size=5, seed=4, workers=1)
    build_corpus(tmp_path / "two", size=5, seed=4, workers=2)
    for name in (*first.shards, "manifest.json"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()
    loaded = load_corpus(tmp_path / "one")
    generated = generate_clip(3, seed=4)
    assert [s.index for s in loaded] == list(range(5))
    assert np.allclose(loaded[3].clip.body_pose, generated.clip.body_pose, atol=1e-6)
    assert loaded[3].captions == generated.captions and loaded[3].camera.focal == pytest.approx(generated.camera.focal)
    assert first.split_indices("train") + first.split_indices("heldout") != []


# --- physical sanity -----------------------------------------------------------------------------


def _family_motion(family: str, shape: Shape, *, seconds: float = 5.0):
    subject = make_subject(shape)
    rng = np.random.default_rng(ALL_FAMILIES.index(family))
    frames = int(max(seconds, FAMILIES[family].min_seconds + 0.5) * MOTION_FPS)
    segment = FAMILIES[family].generate(rng, subject, frames=frames, fps=MOTION_FPS)
    return solve(segment, subject.rig, fps=MOTION_FPS)


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_family_is_physically_sane(family: str) -> None:
    for shape in (Shape("female", (-2.0,) + (0.0,) * 9), Shape("male", (2.0, 2.0) + (0.0,) * 8)):
        motion = _family_motion(family, shape)
        joints = motion.pose.positions
        assert foot_skating(joints).mean < CLIP_SKATING
        assert motion.sole[..., 2].min() > -PENETRATION
        assert limit_violations(motion.global_orient, motion.body_pose) == []
        assert leg_clearance(joints) > LEG_CLEARANCE


def test_a_corpus_sample_is_physically_sane() -> None:
    speeds, ratios = [], []
    for index in SAMPLE:
        clip = _clip(index).clip
        body = _body(clip.shape.gender)
        joints = clip_joints(clip, body).numpy()
        skating = foot_skating(joints)
        speeds.append(skating.mean)
        ratios.append(skating.ratio)
        assert skating.mean < CLIP_SKATING
        assert float(clip_vertices(clip, body)[..., 2].min()) > -PENETRATION
        assert limit_violations(clip.global_orient, clip.body_pose) == []
        assert leg_clearance(joints) > LEG_CLEARANCE
    assert np.mean(speeds) < SAMPLE_SKATING and np.mean(ratios) < SAMPLE_SKATING_RATIO


def _idle(activity: str, shape: Shape, *, seed: int = 0, seconds: float = 8.0):
    subject = make_subject(shape)
    segment = idle(
        np.random.default_rng(seed), subject, frames=int(seconds * MOTION_FPS), fps=MOTION_FPS, activity=activity
    )
    return solve(segment, subject.rig, fps=MOTION_FPS).pose.positions


@pytest.mark.parametrize("activity", ACTIVITIES)
def test_idle_stays_put_on_planted_feet(activity: str) -> None:
    for shape in (Shape("female", (-2.0,) + (0.0,) * 9), Shape("male", (2.0, 2.0) + (0.0,) * 8)):
        joints = _idle(activity, shape)
        feet = joints[:, [7, 8, 10, 11], :2]
        assert np.abs(feet - feet[:1]).max() < 0.01  # the feet never leave their place
        pelvis = joints[:, 0]
        assert np.ptp(pelvis[:, 2]) <= 0.03 and np.linalg.norm(pelvis[-1, :2] - pelvis[0, :2]) <= 0.1
        assert np.ptp(pelvis[:, :2], axis=0).max() <= 0.15


def test_heavier_bodies_sway_less_when_idle() -> None:
    """R11: the mediolateral pelvis range of quiet standing follows idle_sway_scale; weight shifts shrink
    further (the heavier body's wider stance takes more hip angle for the same shift)."""
    for gender in ("female", "male"):
        slim, heavy = Shape(gender, (0.0, -2.0) + (0.0,) * 8), Shape(gender, (0.0, 2.0) + (0.0,) * 8)
        expected = make_subject(heavy).style.idle_sway_scale / make_subject(slim).style.idle_sway_scale
        for activity in ("stand", "shift"):
            ratios = [
                np.ptp(_idle(activity, heavy, seed=s)[:, 0, 0]) / np.ptp(_idle(activity, slim, seed=s)[:, 0, 0])
                for s in range(3)
            ]
            assert max(ratios) < 1.0, (gender, activity, ratios)
            if activity == "stand":
                assert np.mean(ratios) == pytest.approx(expected, rel=0.15), (gender, ratios)


def test_idle_captions_name_the_activity() -> None:
    for activity in ACTIVITIES:
        for pool in ("train", "heldout"):
            for seed in range(6):
                (caption,) = captions(
                    [("idle", {"activity": activity})], split=pool, rng=np.random.default_rng(seed), count=1
                )
                phrase = (
                    caption.text.split(" ", 2)[-1] if caption.text.startswith(("a ", "an ", "the ")) else caption.text
                )
                assert any(phrase.endswith(p) for p in IDLE_PHRASES[activity][pool]), (activity, caption.text)


def test_idle_clips_take_the_place_of_some_action_clips_only() -> None:
    samples = [generate_clip(i, seed=0) for i in range(60)]
    idle_clips = [s for s in samples if "idle" in s.families]
    assert 1 <= len(idle_clips) <= 15 and all(s.task == "t2m" for s in idle_clips)


def test_jumps_fly_ballistically() -> None:
    subject = make_subject(Shape("male"))
    segment = FAMILIES["jump_in_place"].generate(np.random.default_rng(3), subject, frames=60, fps=MOTION_FPS)
    pelvis = solve(segment, subject.rig, fps=MOTION_FPS).pose.positions[:, 0, 2]
    flying = np.flatnonzero(segment.flight)
    arc = pelvis[flying[0] - 1 : flying[-1] + 2]
    second_difference = np.diff(arc, 2) * MOTION_FPS**2
    assert np.allclose(second_difference, -9.81, atol=0.05)  # constant gravity in flight


# --- shape rules ---------------------------------------------------------------------------------


def test_every_shape_rule_is_measurable_in_the_joints() -> None:
    for result in corpus_rules():
        if np.isnan(result.expected):
            assert result.corpus > 1.15, result  # female > male, the direction the literature reports
        else:
            assert result.corpus == pytest.approx(result.expected, rel=0.15), result
            assert np.sign(result.corpus - 1.0) == np.sign(result.expected - 1.0), result


# --- captions, splits, music ---------------------------------------------------------------------


def test_heldout_templates_never_caption_training_clips() -> None:
    for family, pools in PHRASES.items():
        assert set(pools["train"]).isdisjoint(pools["heldout"]), family
    assert set(FRAMES["train"]).isdisjoint(FRAMES["heldout"])
    assert set(CONNECTORS["train"]).isdisjoint(CONNECTORS["heldout"])
    seen = {"train": 0, "heldout": 0}
    for index in range(40):
        sample = generate_clip(index, seed=0) if index >= len(SAMPLE) else _clip(index)
        for template in sample.template_ids:
            pools = {part.split(".")[1] for part in template.replace("|", ",").split(",") if part}
            assert pools == {sample.split}
        seen[sample.split] += 1
    assert seen["heldout"] >= 1 and seen["train"] >= 25


# Words each family's generator emits (odoriko_core/data/corpus/*.py), including the awkward values:
# counts past five (no count word), a two-handed wave, alternating punches, an unset jump height.
_GAIT_WORDS = [{"speed": s, "direction": d} for s in ("slow", "normal", "brisk") for d in ("forward", "circle_left")]
TYPICAL_WORDS: dict[str, list[dict[str, str]]] = {
    "walk": [*_GAIT_WORDS, {"speed": "normal", "direction": "backward"}],
    "jog": _GAIT_WORDS,
    "run": [*_GAIT_WORDS, {"speed": "brisk", "direction": "curve_right"}],
    "turn": [{"direction": side, "angle": a} for side in ("left", "right") for a in ("90", "180", "360")],
    "side_step": [{"direction": "left", "count": "3"}, {"direction": "right", "count": "8"}],
    "jump_in_place": [{"count": c, "height": h} for c in ("1", "3") for h in ("high", "small", "")],
    "jump_forward": [{"count": c, "height": h} for c in ("1", "2") for h in ("high", "")],
    "hop": [
        {"side": "left", "count": "4", "direction": "forward"},
        {"side": "right", "count": "7", "direction": "in_place"},
    ],
    "squat": [{"count": "2", "depth": "deep", "arms": "forward"}, {"count": "6", "depth": "", "arms": "hips"}],
    "lunge": [{"side": "left", "count": "1"}, {"side": "right", "count": "3"}],
    "kick": [{"side": "right", "count": "2"}],
    "punch": [{"side": "left", "count": "3"}, {"side": "alternate", "count": "6"}],
    "wave": [{"side": "right"}, {"side": "both"}],
    "clap": [{"count": "4", "where": ""}, {"count": "9", "where": "overhead"}],
    "stretch": [{"moves": "reach_up,twist", "side": "left"}],
    "sit_stand": [{}],
    "dance": [{"moves": "bounce", "tempo": t} for t in ("slow", "medium", "fast")],
    "idle": [{"activity": a, "arms": "hanging"} for a in ACTIVITIES],
}
# Light verbs open both pools' phrasings ("does a light jog", "does a lunge"), so they are not compared.
LIGHT_VERBS = {"is", "does", "performs", "gives", "takes", "makes"}


def test_every_family_has_many_disjoint_phrasings_that_format_cleanly() -> None:
    assert set(TYPICAL_WORDS) == set(PHRASES)
    rng = np.random.default_rng(0)
    for family, pools in PHRASES.items():
        train, heldout = pools["train"], pools["heldout"]
        assert len(set(train)) == len(train) >= 20 and len(set(heldout)) == len(heldout) >= 4, family
        assert set(train).isdisjoint(heldout), family
        train_words = {word for phrase in train for word in phrase.split()}
        for phrase in heldout:
            verb = phrase.split()[0]
            assert verb in LIGHT_VERBS or verb not in train_words, (family, phrase)
        for template in train + heldout:
            assert template == " ".join(template.split()), (family, template)
            for words in TYPICAL_WORDS[family]:
                for _ in range(4):  # several surface forms of each slot
                    text = " ".join(template.format(**_slots(words, rng)).split())
                    assert text and not any(mark in text for mark in ("{", "}", " ,", ",,")), (family, text)


def test_dance_accents_land_on_the_beats() -> None:
    subject = make_subject(Shape("female"))
    music = track("energetic_electronic_2")
    beats = music.dance_beats()[music.dance_beats() < 160]
    segment = dance(
        np.random.default_rng(0), subject, frames=160, fps=MOTION_FPS, beats=beats, bpm=150.0, moves=("bounce",)
    )
    height = solve(segment, subject.rig, fps=MOTION_FPS).pose.positions[:, 0, 2]
    lows = [t for t in range(1, 159) if height[t] < height[t - 1] and height[t] <= height[t + 1]]
    inner = [b for b in beats if 20 <= b < 150]
    assert all(min(abs(b - t) for t in lows) <= 1 for b in inner)  # the bounce bottoms out on each beat


def test_tempo_sets_the_dance_style() -> None:
    subject = make_subject(Shape("male"))
    slow = dance(np.random.default_rng(2), subject, frames=196, fps=MOTION_FPS, beats=np.arange(5, 196, 18), bpm=66.0)
    fast = dance(np.random.default_rng(2), subject, frames=196, fps=MOTION_FPS, beats=np.arange(5, 196, 8), bpm=150.0)
    assert slow.words["tempo"] == "slow" and fast.words["tempo"] == "fast"
    assert set(fast.words["moves"].split(",")) != set(slow.words["moves"].split(","))


def test_bundled_music_is_small_and_catalogued() -> None:
    tracks = catalogue()
    assert len(tracks) >= 6 and sum(t.path.stat().st_size for t in tracks) < 6e6
    assert (AUDIO_DIR / "PROVENANCE.md").is_file()
    assert len({round(t.label_bpm) for t in tracks}) >= 6  # varied tempi
    for t in tracks:
        assert len(t.beat_frames) > 10 and t.beat_frames.max() < t.frames


@pytest.mark.slow
def test_catalogued_beats_are_what_the_music_encoder_finds() -> None:
    for t in catalogue():
        assert analyse(t.path)[0]["beat_frames"] == t.beat_frames.tolist()


def test_contact_sheets_exist_for_every_family() -> None:
    folder = Path(__file__).resolve().parents[1] / "docs" / "images" / "corpus"
    for family in ALL_FAMILIES:
        image = folder / f"{family}.png"
        assert image.is_file() and image.stat().st_size < 250_000, family
    assert len(ALL_FAMILIES) >= 15


def test_rest_to_world_faces_plus_y() -> None:
    forward = torch.as_tensor(REST_TO_WORLD) @ torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    assert torch.allclose(forward, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64))


def test_a_run_ending_in_a_short_stance_still_chains_into_a_jump() -> None:
    """Clip 1083 of seed 0 plans a 9-frame cross-fade after a run whose last stance lasts 8 frames."""
    sample = generate_clip(1083, seed=0)
    assert sample.families == ("run", "jump_forward")
    assert sample.clip.num_frames == sample.action_spans[-1][1]


def test_a_dance_window_always_holds_a_beat(monkeypatch: pytest.MonkeyPatch) -> None:
    """A track whose beats all sit in its last fifth: most windows would be beatless (which used to crash
    the dance generator deep in its beat interpolation); the window is redrawn until it holds one."""
    from dataclasses import replace

    from odoriko_core.data.corpus import generate
    from odoriko_core.data.corpus.subject import sample_shape

    real = catalogue()[0]
    late = replace(real, frames=1000, beat_frames=np.arange(800, 1000, 10), librosa_bpm=real.label_bpm)
    monkeypatch.setattr(generate, "catalogue", lambda: [late])
    rng = np.random.default_rng(0)
    subject = make_subject(sample_shape(rng))
    for _ in range(3):
        segment, _, offset, beats = generate._dance(rng, subject, 80, MOTION_FPS)
        assert len(beats) > 0 and offset + 80 > 800 and segment.num_frames == 80
