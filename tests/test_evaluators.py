"""The learned evaluators and the results protocol: what they read, determinism, files, and the tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from odoriko_core.body import Shape
from odoriko_core.conditions import TextEncoder
from odoriko_core.data.corpus.generate import generate_clip
from odoriko_core.evaluation.evaluators import EvaluatorConfig, EvaluatorSet
from odoriko_core.evaluation.features import EVALUATION_FEATURE_DIM, ReferenceSkeleton, evaluation_features
from odoriko_core.evaluation.train_evaluators import EvaluatorTraining, train_evaluators
from odoriko_core.motion.representation import ROOT_DIMS

TINY = EvaluatorConfig(latent_dim=32, ff_dim=64, num_layers=1, num_heads=4)
STEPS = EvaluatorTraining(steps=4, batch_size=8, seed=3)


@pytest.fixture(scope="module")
def skeleton() -> ReferenceSkeleton:
    return ReferenceSkeleton()


@pytest.fixture(scope="module")
def samples() -> list:
    """Enough clips of enough action chains for R-Precision's 31 distractors from other chains."""
    return [generate_clip(index, seed=0) for index in range(56)]


@pytest.fixture(scope="module")
def text_encoder() -> TextEncoder:
    return TextEncoder(cache_size=4096)


@pytest.fixture(scope="module")
def evaluators(samples: list, skeleton: ReferenceSkeleton, text_encoder: TextEncoder) -> EvaluatorSet:
    return train_evaluators(samples, samples, skeleton=skeleton, text_encoder=text_encoder, config=TINY, training=STEPS)


@pytest.fixture(scope="module")
def untrained():  # an Odoriko, imported late as the protocol tests import it
    """A tiny untrained model: the protocol's sections run on it quickly, whatever the numbers are."""
    from odoriko_core.model import EstimatorConfig, OdorikoConfig, SAMTConfig
    from odoriko_core.pipeline import Odoriko

    return Odoriko.untrained(
        OdorikoConfig(
            generator=SAMTConfig(latent_dim=32, ff_dim=64, num_multimodal_blocks=1, num_refinement_blocks=1),
            estimator=EstimatorConfig(latent_dim=32, ff_dim=64, num_blocks=1),
        )
    )


def test_features_read_the_motion_not_the_skeleton(samples: list, skeleton: ReferenceSkeleton) -> None:
    """Two bodies with the same rotations and translation give the same joint channels: the bones the
    evaluator sees are the reference skeleton's, whatever body the clip was made for."""
    clip = samples[0].clip
    short = clip.with_shape(Shape(clip.shape.gender, betas=[-2.0] + [0.0] * 9))
    tall = clip.with_shape(Shape(clip.shape.gender, betas=[2.0] + [0.0] * 9))
    a, b = evaluation_features(short, skeleton), evaluation_features(tall, skeleton)
    assert a.shape == (clip.num_frames, EVALUATION_FEATURE_DIM) and a.dtype == np.float32
    np.testing.assert_array_equal(a[:, ROOT_DIMS:], b[:, ROOT_DIMS:])
    other = clip.with_shape(Shape("male" if clip.shape.gender == "female" else "female"))
    np.testing.assert_array_equal(evaluation_features(other, skeleton)[:, ROOT_DIMS:], a[:, ROOT_DIMS:])


def test_training_is_deterministic_and_files_round_trip(
    evaluators: EvaluatorSet, samples: list, skeleton: ReferenceSkeleton, text_encoder: TextEncoder, tmp_path: Path
) -> None:
    again = train_evaluators(
        samples, samples, skeleton=skeleton, text_encoder=text_encoder, config=TINY, training=STEPS
    )
    for name, network in evaluators.networks().items():
        for key, value in network.state_dict().items():
            assert torch.equal(value, again.networks()[name].state_dict()[key]), f"{name}.{key}"

    evaluators.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json", "evaluators.safetensors"]
    loaded = EvaluatorSet.load(tmp_path)
    features = [evaluation_features(s.clip, skeleton) for s in samples[:5]]
    np.testing.assert_array_equal(loaded.motion_embeddings(features), evaluators.motion_embeddings(features))
    np.testing.assert_array_equal(loaded.predicted_betas(features), evaluators.predicted_betas(features))
    np.testing.assert_array_equal(loaded.bins.centres, evaluators.bins.centres)
    metadata = json.loads((tmp_path / "config.json").read_text())["metadata"]
    assert metadata["body_model_id"] == skeleton.body_model_id
    report = metadata["heldout_real"]
    assert 0 <= report["gender_accuracy"] <= 1 and len(report["r_precision_other_families"]) == 3


def test_outputs_have_their_documented_forms(evaluators: EvaluatorSet, samples: list, skeleton) -> None:
    features = [evaluation_features(s.clip, skeleton) for s in samples[:7]]
    embeddings = evaluators.motion_embeddings(features)
    np.testing.assert_allclose(np.linalg.norm(embeddings, axis=1), 1.0, atol=1e-5)
    families = evaluators.family_probabilities(features)
    assert families.shape == (7, len(evaluators.config.families))
    np.testing.assert_allclose(families.sum(1), 1.0, atol=1e-5)
    assert set(evaluators.predicted_bins(features)) <= set(range(10))
    male = evaluators.male_probability(features)
    assert male.shape == (7,) and np.all((male >= 0) & (male <= 1))


def test_loading_names_what_is_missing(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="train-evaluators"):
        EvaluatorSet.load(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"format": "something else"}))
    (tmp_path / "evaluators.safetensors").write_bytes(b"")
    with pytest.raises(ValueError, match="not an odoriko-evaluators"):
        EvaluatorSet.load(tmp_path)


@pytest.mark.slow
def test_results_protocol_writes_every_table(evaluators: EvaluatorSet, skeleton: ReferenceSkeleton) -> None:
    """The whole protocol on a tiny untrained model: every section, every row, finite numbers where
    the definitions give them, and the real row's FID against another real set, not 0. Slow (~3 min
    on two cores): it generates and grounds ~300 bodies."""
    from odoriko_core.evaluation.results import ResultsConfig, run_protocol
    from odoriko_core.evaluation.results.reader import SHAPE_ROWS
    from odoriko_core.evaluation.shape_rules import COMPARISONS
    from odoriko_core.model import EstimatorConfig, OdorikoConfig, SAMTConfig
    from odoriko_core.pipeline import Odoriko

    tiny = OdorikoConfig(
        generator=SAMTConfig(
            latent_dim=32, ff_dim=64, num_multimodal_blocks=1, num_refinement_blocks=1, frames_per_token=4
        ),
        estimator=EstimatorConfig(latent_dim=32, ff_dim=64, num_blocks=1),
    )
    config = ResultsConfig(
        captions=48,
        dances=3,
        walks=2,
        estimations=2,
        sampler_captions=48,
        sampler_rows=(("unipc", 1), ("ddim", 2)),
        repeats=2,
        shape_rule_seeds=2,
        steps=2,
    )
    report, document = run_protocol(
        Odoriko.untrained(tiny), evaluators, config=config, skeleton=skeleton, log=lambda _: None
    )
    titles = ("Evaluators", "Text to motion", "Per family", "Music to dance", "Table 5", "Physical", "Shape rules")
    for title in (*titles, "Table 6", "Estimation"):
        assert title in report
    text = document["text_to_motion"]["rows"]
    assert list(text) == ["real", *SHAPE_ROWS]
    assert text["real"]["fid"]["mean"] > 0 and text["true shape"]["r3"]["n"] == 2
    assert np.isfinite(text["true shape"]["gender_acc"]["ci95"])
    assert np.isfinite(text["true shape"]["multimodality"]["mean"])
    dance_rows = document["music_to_dance"]["rows"]
    assert list(dance_rows) == ["real", *SHAPE_ROWS, "true shape, shuffled music"]
    # The paired margin's mean is the two rows' difference in mean hit rate, and the report says it.
    margin = document["music_to_dance"]["beat_margin"]
    expected = dance_rows["true shape"]["hits"]["mean"] - dance_rows["true shape, shuffled music"]["hits"]["mean"]
    assert margin["margin"] == pytest.approx(expected) and margin["standard_error"] >= 0
    assert f"{margin['margin']:+.3f}, standard error" in report
    physical = document["physical"]
    assert list(physical["rows"]) == [f"text: {row}" for row in ("real", *SHAPE_ROWS)] + [
        f"dance: {row}" for row in ("real", *SHAPE_ROWS, "true shape, shuffled music")
    ]
    assert len(physical["seam_pop"]["pops"]) == 2  # walks=2 caps the default 6
    assert set(document["samplers"]["rows"]) == {"UNIPC 1", "DDIM 2"}
    assert set(document["biomechanics"]) - {"seconds"} == {
        "walks/real",
        "walks/generated",
        "dances/real",
        "dances/generated",
    }
    assert [len(row["generated"]) for row in document["shape_rules"]["rows"]] == [2] * len(COMPARISONS)
    estimation = document["estimation"]["rows"]
    assert all(np.isfinite(row[name]["mean"]) for row in estimation.values() for name in ("mpjpe", "pa_mpjpe", "pve"))
    json.dumps(document, default=float)


def test_intervals_follow_the_papers_form() -> None:
    """mean ± 1.96 · s / √n over repeats; one repeat has no interval, and NaNs (undefined values) drop out."""
    from odoriko_core.evaluation.results.tables import cell, interval

    three = interval([0.5, 0.7, 0.6])
    assert three["mean"] == pytest.approx(0.6) and three["n"] == 3
    assert three["ci95"] == pytest.approx(1.96 * 0.1 / np.sqrt(3))
    assert cell(three) == "0.600 ± 0.113"
    single = interval([0.25, float("nan")])
    assert single["n"] == 1 and cell(single) == "0.250"
    assert cell(interval([])) == "—"


@pytest.mark.parametrize(
    ("real_ratio", "generated_ratio", "preserved", "words"),
    [
        (1.12, 1.30, True, "HEA F > M in the corpus, preserved (F/M 1.120 → 1.300)"),
        (0.84, 0.77, True, "HEA F < M in the corpus, preserved (F/M 0.840 → 0.770)"),
        (1.12, 0.87, False, "HEA F > M in the corpus, NOT preserved (F/M 1.120 → 0.870)"),
        (0.84, 1.05, False, "HEA F < M in the corpus, NOT preserved (F/M 0.840 → 1.050)"),
        (float("nan"), 1.05, None, "HEA direction undefined (F/M nan → 1.050)"),
        (1.12, float("nan"), None, "HEA direction undefined (F/M 1.120 → nan)"),
    ],
)
def test_table_5_preserved_is_the_real_rows_female_male_direction_kept(
    real_ratio: float, generated_ratio: float, preserved: bool | None, words: str
) -> None:
    """Preserved: the generated F/M ratio is on the same side of 1 as the real one, whichever side that is;
    a ratio with one gender missing gives no verdict rather than a guessed direction."""
    from odoriko_core.evaluation.results.music import direction_verdict

    assert direction_verdict("HEA", real_ratio, generated_ratio) == (preserved, words)


def test_results_on_a_real_benchmark_in_its_own_format(
    evaluators: EvaluatorSet, skeleton: ReferenceSkeleton, untrained, tmp_path: Path
) -> None:
    """EMDB files in EMDB's layout: the estimation table is measured on them, and the sections the data
    has no conditions for say so instead of drawing corpus clips."""
    from test_datasets import write_emdb

    from odoriko_core.data.datasets import iter_samples, open_datasets
    from odoriko_core.evaluation.results import ResultsConfig, collect_datasets, run_protocol

    write_emdb(tmp_path / "EMDB/P0/00_walk_stairs/P0_00_walk_stairs_data.pkl", frames=61, emdb1=False)
    samples = list(iter_samples(open_datasets(emdb=tmp_path / "EMDB", split="test")))
    config = ResultsConfig(steps=2)
    held = collect_datasets(untrained, samples, config)
    assert len(held.estimations) == 1 and not held.text_a and not held.dances_a
    report, document = run_protocol(
        untrained, evaluators, config=config, skeleton=skeleton, held=held, log=lambda _: None
    )
    assert report.count("(no such held-out conditions in this data)") == 5  # text, dances, Table 5, physical, Table 6
    rows = document["estimation"]["rows"]
    assert set(rows) == {"true shape", "neutral body", "zero β (estimated gender)", "estimated shape"}
    assert all(np.isfinite(row["mpjpe"]["mean"]) for row in rows.values())


SHAPE_METRICS = ("gender_acc", "bin_acc", "beta_mae", "beta_pve_mm")


def test_results_on_humanml3d_in_its_own_format(
    evaluators: EvaluatorSet, skeleton: ReferenceSkeleton, untrained, tmp_path: Path
) -> None:
    """AMASS motions captioned by HumanML3D's files, its test split: the text table (Table 4's rows) and
    the sampler table are measured on the split's clips alone, two generating (set A) and two the FID
    reference (set B); R-Precision needs 32 clips, so it is left blank rather than made up."""
    from test_datasets import write_amass, write_humanml3d

    from odoriko_core.data.datasets import iter_samples, open_datasets
    from odoriko_core.evaluation.results import ResultsConfig, collect_datasets, run_protocol
    from odoriko_core.evaluation.results.reader import SHAPE_ROWS

    amass, hml = tmp_path / "amass", tmp_path / "HumanML3D/HumanML3D"
    rows, texts = [], {}
    for k, gender in enumerate(("female", "male", "male", "female", "male")):  # 60 fps: 60 HumanML3D frames
        write_amass(amass / f"CMU/0{k}/0{k}_01_poses.npz", frames=180, fps=60.0, gender=np.array(gender), seed=k)
        rows.append((f"./pose_data/CMU/0{k}/0{k}_01_poses.npy", 0, 60, f"00000{k}.npy"))
        texts[f"00000{k}"] = f"a person walks forward and turns {k} times.#a/DET person/NOUN#0.0#0.0\n"
    write_humanml3d(hml, rows, texts, splits={"test": ["000000", "000001", "000002", "000003"], "train": ["000004"]})
    samples = list(iter_samples(open_datasets(amass=amass, humanml3d=hml, split="test")))
    assert sorted(s.clip.metadata["name"] for s in samples) == ["000000", "000001", "000002", "000003"]

    config = ResultsConfig(steps=2, repeats=1, sampler_rows=(("unipc", 1),))
    held = collect_datasets(untrained, samples, config)
    assert (len(held.text_a), len(held.text_b)) == (2, 2) and not held.dances_a and not held.estimations
    report, document = run_protocol(
        untrained, evaluators, config=config, skeleton=skeleton, held=held, log=lambda _: None
    )
    assert "| motion (shape awareness, Table 4) |" in report and "Per family" not in report
    assert report.count("(no such held-out conditions in this data)") == 3  # dances, Table 5, estimation
    text = document["text_to_motion"]
    assert text["captions"] == 2 and list(text["rows"]) == ["real", *SHAPE_ROWS]
    for row in text["rows"].values():
        for name in ("mm_dist", "fid", "diversity", *SHAPE_METRICS):
            assert np.isfinite(row[name]["mean"]) and row[name]["n"] == 1, name
        assert row["r3"]["n"] == 0 and row["family_acc"]["n"] == 0  # fewer than 32 clips; no family labels
    assert text["rows"]["real"]["fid"]["mean"] > 0  # set A against set B, not against itself
    sampler = document["samplers"]["rows"]["UNIPC 1"]
    assert all(np.isfinite(sampler[name]["mean"]) for name in ("fid", "gender_acc", "bin_acc", "seconds"))
    json.dumps(document, default=float)


def test_results_on_aistpp_in_its_own_format(
    evaluators: EvaluatorSet, skeleton: ReferenceSkeleton, untrained, tmp_path: Path
) -> None:
    """AIST++ motions and music in AIST++'s layout, its cross-modal test split, with dancer genders: the
    dance table and its shape-awareness table (four rows and shuffled music) and Table 5 for dances are
    measured on the split's dances, two generating (set A, one woman, one man) and two the reference."""
    from test_datasets import write_aistpp_motion, write_wav

    from odoriko_core.data.datasets import iter_samples, open_datasets
    from odoriko_core.evaluation.results import ResultsConfig, collect_datasets, run_protocol
    from odoriko_core.evaluation.results.reader import SHAPE_ROWS

    root = tmp_path / "aist_plusplus_final"
    names = [f"gBR_sBM_cAll_d0{k}_mBR{k}_ch0{k}" for k in range(1, 6)]
    for k, name in enumerate(names, start=1):
        write_aistpp_motion(root / f"motions/{name}.pkl", frames=240, seed=k)
        write_wav(root / f"wavs/mBR{k}.wav", 4.0, bpm=120.0)
    (root / "splits").mkdir()
    (root / "splits/crossmodal_test.txt").write_text("\n".join(names[:4]) + "\n")
    genders = tmp_path / "genders.json"  # sorted, the test dances alternate A, B, A, B: A holds d01 and d03
    genders.write_text(json.dumps({"d01": "female", "d02": "female", "d03": "male", "d04": "male", "d05": "male"}))
    samples = list(iter_samples(open_datasets(aistpp=root, aistpp_genders=genders, split="test")))
    assert [s.clip.metadata["name"] for s in samples] == names[:4]

    config = ResultsConfig(steps=2, repeats=1, sampler_rows=())
    held = collect_datasets(untrained, samples, config)
    assert (len(held.dances_a), len(held.dances_b)) == (2, 2) and not held.text_a and not held.walks
    assert all(len(c.beat_frames) > 0 for c in held.dances_a)  # the clicks are heard as beats
    report, document = run_protocol(
        untrained, evaluators, config=config, skeleton=skeleton, held=held, log=lambda _: None
    )
    assert "| dance (shape awareness, Table 4) |" in report
    assert report.count("(no such held-out conditions in this data)") == 2  # text, estimation
    dance = document["music_to_dance"]
    assert dance["dances"] == 2 and list(dance["rows"]) == ["real", *SHAPE_ROWS, "true shape, shuffled music"]
    for row in dance["rows"].values():
        for name in ("fid_k", "fid_g", "div_k", "div_g", "bas", "hits", *SHAPE_METRICS):
            assert np.isfinite(row[name]["mean"]) and row[name]["n"] == 1, name
    table5 = document["biomechanics"]
    assert set(table5) - {"seconds"} == {"dances/real", "dances/generated"}
    for name in ("HEA", "HSA", "MCD"):
        assert np.isfinite(table5["dances/real"][name]["ratio"]) and np.isfinite(
            table5["dances/generated"][name]["ratio"]
        )
        assert table5["dances/generated"][name]["preserved"] in (True, False)
    json.dumps(document, default=float)


def test_the_shipped_evaluators_read_real_clips(skeleton: ReferenceSkeleton) -> None:
    """assets/evaluators belongs to the bundled body and corpus recipe, and says how well it reads the
    corpus's held-out real clips: an evaluator that cannot read real clips cannot judge generated ones."""
    shipped = EvaluatorSet.load(Path(__file__).resolve().parents[1] / "assets" / "evaluators")
    assert shipped.metadata["body_model_id"] == skeleton.body_model_id
    assert shipped.metadata["corpus"]["size"] == 4000 and shipped.metadata["corpus"]["seed"] == 0
    real = shipped.metadata["heldout_real"]
    assert real["gender_accuracy"] > 0.9 and real["family_accuracy"] > 0.9
    assert real["r_precision_other_families"][2] > 0.5


def test_another_text_motion_evaluator_plugs_in(evaluators: EvaluatorSet, samples: list, skeleton, untrained) -> None:
    """The text metrics read whatever `TextMotionEmbedder` the protocol is given (Guo et al.'s, say):
    one that embeds each caption and its clip at the same point gives R-Precision 1 and MM-Dist 0."""
    from odoriko_core.evaluation.results.reader import Reader
    from odoriko_core.evaluation.results.text import text_values

    class Perfect:
        def __init__(self, clips: list) -> None:
            self.index = {id(clip): i for i, clip in enumerate(clips)}

        def embed_texts(self, captions: list[str]) -> np.ndarray:
            return np.eye(len(captions))

        def embed_clips(self, clips: list) -> np.ndarray:
            return np.eye(len(self.index))[[self.index[id(c)] for c in clips]]

    clips = [s.clip for s in samples[:40]]
    reader = Reader(untrained, evaluators, skeleton, text_motion=Perfect(clips))
    text = reader.text_motion.embed_texts([s.captions[0] for s in samples[:40]])
    values, embeddings = text_values(reader, text, None, clips, np.eye(40), 0)
    assert values["r1"] == 1.0 and values["mm_dist"] == 0.0 and embeddings.shape == (40, 40)
