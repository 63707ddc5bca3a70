"""HumanML3D's 263-d vectors and Guo et al.'s evaluator adapter, on fixture files in the release's formats."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import smooth_turning_clip

from odoriko_core.body import BodyModel
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.guo import (
    POS_INDEX,
    GuoEvaluatorError,
    GuoTextMotion,
    MotionEncoderBiGRUCo,
    MovementConvEncoder,
    TextEncoderBiGRUCo,
)
from odoriko_core.evaluation.humanml3d_vectors import (
    HUMANML3D_VECTOR_DIM,
    PARENTS,
    Z_UP_TO_HUMANML3D,
    canonical_joints,
    humanml3d_vectors,
    recover_from_ric,
    skeleton_offsets,
)
from odoriko_core.motion import clip_joints
from odoriko_core.rotations import rotation_about_z

WORD_SIZE, EMBEDDING = 300, 32
CAPTION = "a person walks forward."


@pytest.fixture(scope="module")
def skeleton() -> ReferenceSkeleton:
    return ReferenceSkeleton()


@pytest.fixture(scope="module")
def world_joints() -> np.ndarray:
    clip = smooth_turning_clip(frames=120, seed=3)
    return clip_joints(clip, BodyModel.load("male")).numpy()[:, :22]


@pytest.fixture(scope="module")
def target_offsets(world_joints: np.ndarray) -> np.ndarray:
    # A skeleton unlike the clip's own: the same directions, every bone 10 % longer.
    return skeleton_offsets(world_joints[0] @ Z_UP_TO_HUMANML3D) * 1.1


def test_vectors_read_back_as_the_canonical_joints(world_joints: np.ndarray, target_offsets: np.ndarray) -> None:
    vectors = humanml3d_vectors(world_joints, target_offsets)
    canonical = canonical_joints(world_joints, target_offsets)
    assert vectors.shape == (len(world_joints) - 1, HUMANML3D_VECTOR_DIM) and vectors.dtype == np.float32
    np.testing.assert_allclose(recover_from_ric(vectors), canonical[:-1], atol=2e-4)
    # Canonical: on the floor, over the origin, every bone as long as the target skeleton's.
    assert canonical[..., 1].min() == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(canonical[0, 0, [0, 2]], 0.0, atol=1e-9)
    lengths = np.linalg.norm(canonical[:, 1:] - canonical[:, PARENTS[1:]], axis=-1)
    np.testing.assert_allclose(lengths, np.linalg.norm(target_offsets[1:], axis=-1)[None].repeat(len(canonical), 0))


def test_vectors_ignore_where_the_clip_starts_and_which_way_it_faces(
    world_joints: np.ndarray, target_offsets: np.ndarray
) -> None:
    turn = rotation_about_z(torch.tensor(2.2, dtype=torch.float64)).numpy()
    moved = world_joints @ turn.T + np.array([3.0, -1.5, 0.4])
    np.testing.assert_allclose(
        humanml3d_vectors(moved, target_offsets), humanml3d_vectors(world_joints, target_offsets), atol=1e-4
    )


def test_a_body_standing_still_has_planted_feet_and_no_velocity(
    world_joints: np.ndarray, target_offsets: np.ndarray
) -> None:
    still = np.repeat(world_joints[:1], 10, axis=0)
    vectors = humanml3d_vectors(still, target_offsets)
    np.testing.assert_array_equal(vectors[:, -4:], 1.0)
    np.testing.assert_allclose(vectors[:, 1:3], 0.0, atol=1e-7)
    # Their inverse kinematics fixes the first frame's root rotation at the identity, so the first yaw
    # step is the facing of frame 1 (their quirk, kept); after it a still body does not turn.
    np.testing.assert_allclose(vectors[1:, 0], 0.0, atol=1e-7)
    np.testing.assert_allclose(vectors[:, -70:-4], 0.0, atol=1e-7)


def test_bad_joints_are_refused_with_their_shape() -> None:
    with pytest.raises(ValueError, match=r"\(T >= 2, 22, 3\)"):
        humanml3d_vectors(np.zeros((5, 24, 3)), np.zeros((22, 3)))
    with pytest.raises(ValueError, match="finite"):
        humanml3d_vectors(np.full((5, 22, 3), np.nan), np.zeros((22, 3)))


def _write_release(root: Path, humanml3d: Path, reference: np.ndarray) -> None:
    torch.manual_seed(0)
    model = root / "checkpoints/t2m/text_mot_match/model"
    model.mkdir(parents=True)
    networks = {
        "movement_encoder": MovementConvEncoder(HUMANML3D_VECTOR_DIM - 4, 48, 40),
        "motion_encoder": MotionEncoderBiGRUCo(40, 24, EMBEDDING),
        "text_encoder": TextEncoderBiGRUCo(WORD_SIZE, len(POS_INDEX), 24, EMBEDDING),
    }
    torch.save({**{k: v.state_dict() for k, v in networks.items()}, "epoch": 3, "iter": 100}, model / "finest.tar")
    meta = root / "checkpoints/t2m/Comp_v6_KLD01/meta"
    meta.mkdir(parents=True)
    rng = np.random.default_rng(0)
    np.save(meta / "mean.npy", rng.normal(size=HUMANML3D_VECTOR_DIM).astype(np.float32) * 0.01)
    np.save(meta / "std.npy", rng.uniform(0.5, 2.0, HUMANML3D_VECTOR_DIM).astype(np.float32))
    glove = root / "glove"
    glove.mkdir()
    words = ["unk", "sos", "eos", "a", "person", "walk", "walks", "forward", "jumps", "up"]
    np.save(glove / "our_vab_data.npy", rng.normal(size=(len(words), WORD_SIZE)).astype(np.float32))
    (glove / "our_vab_words.pkl").write_bytes(pickle.dumps(words))
    (glove / "our_vab_idx.pkl").write_bytes(pickle.dumps({word: i for i, word in enumerate(words)}))
    (humanml3d / "new_joints").mkdir(parents=True)
    np.save(humanml3d / "new_joints/000021.npy", reference.astype(np.float32))
    (humanml3d / "texts").mkdir()
    (humanml3d / "texts/000021.txt").write_text(
        f"{CAPTION}#a/DET person/NOUN walk/VERB forward/ADV#0.0#0.0\n", encoding="utf-8"
    )


@pytest.fixture()
def release(tmp_path: Path, world_joints: np.ndarray, target_offsets: np.ndarray) -> tuple[Path, Path]:
    root, humanml3d = tmp_path / "text-to-motion", tmp_path / "HumanML3D"
    _write_release(root, humanml3d, canonical_joints(world_joints, target_offsets))
    return root, humanml3d


def test_the_release_loads_and_embeds_captions_and_clips(
    release: tuple[Path, Path], skeleton: ReferenceSkeleton, target_offsets: np.ndarray
) -> None:
    root, humanml3d = release
    guo = GuoTextMotion.from_release(root, humanml3d=humanml3d, skeleton=skeleton)
    np.testing.assert_allclose(guo.target_offsets, target_offsets, rtol=1e-5, atol=1e-6)
    assert guo.tokens[CAPTION] == ["a/DET", "person/NOUN", "walk/VERB", "forward/ADV"]
    texts = guo.embed_texts([CAPTION, "a person jumps up", CAPTION])
    assert texts.shape == (3, EMBEDDING) and np.isfinite(texts).all()
    np.testing.assert_array_equal(texts[0], texts[2])
    assert not np.allclose(texts[0], texts[1])

    short, long = smooth_turning_clip(frames=61, seed=1), smooth_turning_clip(frames=150, seed=2)
    alone = guo.embed_clips([short])
    together = guo.embed_clips([long, short])
    assert together.shape == (2, EMBEDDING) and np.isfinite(together).all()
    # The longer clip's padding must not reach the shorter one's embedding.
    np.testing.assert_allclose(together[1], alone[0], atol=1e-5)


def test_a_checkpoint_without_a_network_is_named(release: tuple[Path, Path], skeleton: ReferenceSkeleton) -> None:
    root, humanml3d = release
    path = root / "checkpoints/t2m/text_mot_match/model/finest.tar"
    state = torch.load(path, weights_only=True)
    del state["motion_encoder"]
    torch.save(state, path)
    with pytest.raises(GuoEvaluatorError, match="motion_encoder"):
        GuoTextMotion.from_release(root, humanml3d=humanml3d, skeleton=skeleton)


class _Payload:
    def __reduce__(self) -> tuple:
        return (os.system, ("touch pwned",))


def test_code_in_the_release_files_never_runs(
    release: tuple[Path, Path], skeleton: ReferenceSkeleton, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    root, humanml3d = release
    (root / "glove/our_vab_words.pkl").write_bytes(pickle.dumps([_Payload()]))
    with pytest.raises(GuoEvaluatorError, match="GloVe"):
        GuoTextMotion.from_release(root, humanml3d=humanml3d, skeleton=skeleton)
    path = root / "checkpoints/t2m/text_mot_match/model/finest.tar"
    torch.save({"movement_encoder": _Payload()}, path)
    with pytest.raises(GuoEvaluatorError, match="safely"):
        GuoTextMotion.from_release(root, humanml3d=humanml3d, skeleton=skeleton)
    assert not (tmp_path / "pwned").exists()


def test_a_checkpoint_for_other_motion_features_is_refused(
    release: tuple[Path, Path], skeleton: ReferenceSkeleton
) -> None:
    root, humanml3d = release
    kit = {  # KIT-ML's evaluator reads 251-d vectors
        "movement_encoder": MovementConvEncoder(247, 8, 8).state_dict(),
        "motion_encoder": MotionEncoderBiGRUCo(8, 8, 8).state_dict(),
        "text_encoder": TextEncoderBiGRUCo(WORD_SIZE, len(POS_INDEX), 8, 8).state_dict(),
    }
    torch.save(kit, root / "checkpoints/t2m/text_mot_match/model/finest.tar")
    with pytest.raises(GuoEvaluatorError, match="251-d"):
        GuoTextMotion.from_release(root, humanml3d=humanml3d, skeleton=skeleton)
