"""The `odoriko` command: one parser for every subcommand (`--help` and the docs are read from it); the flags
and their types in `flags.py`, the handlers in `commands.py`, which call into the library."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from odoriko_core.cli import commands as handlers
from odoriko_core.cli.flags import (
    ASSETS,
    EXPORT_FORMATS,
    SKELETON_PRESETS,
    add_dataset_flags,
    add_guidance_flags,
    add_model_flags,
    add_output_flags,
    add_smoothing_flag,
    batch_size_int,
    count_int,
    finite_float,
    fps_float,
    parse_shape,
    seed_int,
    threads_int,
)
from odoriko_core.io import interrupt_on_sigterm

__all__ = ["EXPORT_FORMATS", "SKELETON_PRESETS", "build_parser", "main", "parse_shape"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="odoriko", description="Shape-aware multimodal motion diffusion.")
    commands = parser.add_subparsers(dest="command", required=True)

    generate = commands.add_parser("generate", help="motion from text and/or music for one or more bodies")
    generate.add_argument("--text", default=None, help="a prompt, e.g. 'a person walks forward then waves'")
    generate.add_argument("--music", default=None, help="an audio file (wav, flac, ogg, mp3 where supported)")
    generate.add_argument("--music-offset", type=finite_float, default=0.0, help="start of the music, seconds")
    generate.add_argument(
        "--shape",
        type=parse_shape,
        action="append",
        help="a body: 'female', 'male:1.5,-0.5' (leading betas); repeat for a comparison",
    )
    generate.add_argument("--seconds", type=finite_float, default=None, help="duration (default: 6 s, or the music's)")
    generate.add_argument("--sampler", choices=("unipc", "ddim"), default="unipc")
    add_guidance_flags(generate)
    generate.add_argument(
        "--independent-noise",
        action="store_true",
        help="draw separate noise per body instead of sharing one (bodies then differ by more than shape)",
    )
    add_model_flags(generate)
    add_smoothing_flag(generate)
    add_output_flags(generate)
    generate.set_defaults(handler=handlers.generate)

    estimate = commands.add_parser("estimate", help="motion and body shape from 2D keypoints or a video")
    source = estimate.add_mutually_exclusive_group(required=True)
    source.add_argument("--keypoints", default=None, help="OpenPose JSON folder or .npy/.npz (frames, 18, 3)")
    source.add_argument("--video", default=None, help="a video file (needs the optional pose detector)")
    estimate.add_argument(
        "--fps", type=fps_float, default=None, help="frame rate of the keypoints, 1-1000 (default: 20)"
    )
    add_model_flags(estimate)
    add_smoothing_flag(estimate)
    add_output_flags(estimate)
    estimate.set_defaults(handler=handlers.estimate)

    export = commands.add_parser("export", help="convert AMASS-style .npz clips to BVH, GLB or MP4")
    export.add_argument("inputs", nargs="+", help=".npz clips (several make a comparison in GLB/MP4)")
    export.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    export.add_argument(
        "--music",
        default=None,
        help="the MP4's soundtrack (default: the song the clips were generated from, if it is still there)",
    )
    export.add_argument(
        "--music-offset",
        type=finite_float,
        default=None,
        help="seconds into the song where the motion starts (default: the clips' recorded offset, else 0)",
    )
    export.add_argument(
        "--fps",
        type=fps_float,
        default=None,
        help="frame rate of the file, e.g. 24, 30 or 60 for an editor's scene (default: the clip's, 20): "
        "rotations slerped, the same duration",
    )
    add_output_flags(export)
    export.set_defaults(handler=handlers.export)

    assembled = commands.add_parser(
        "assemble-checkpoint", help="one checkpoint from one's generator and another's estimator"
    )
    assembled.add_argument("--generator", required=True, help="checkpoint whose generator half is taken")
    assembled.add_argument("--estimator", required=True, help="checkpoint whose estimation half is taken")
    assembled.add_argument(
        "--blend",
        default=None,
        metavar="CHECKPOINT",
        help="a continuation of --generator's: the generator's weights become (1 - w)·generator + w·blend",
    )
    assembled.add_argument(
        "--blend-weight", type=finite_float, default=0.5, metavar="W", help="w of --blend, in [0, 1] (default: 0.5)"
    )
    assembled.add_argument("--out", required=True, help="the new checkpoint folder")
    assembled.add_argument("--overwrite", action="store_true")
    assembled.set_defaults(handler=handlers.assemble)

    train = commands.add_parser("train", help="train a model (t2m, m2d and v2m mixed); resumes from --out")
    train.add_argument("--out", required=True, help="run folder: checkpoint/ and the resumable state go here")
    train.add_argument("--corpus", default=None, help="a corpus folder made by `odoriko build-corpus`")
    train.add_argument(
        "--partner-corpus",
        default=None,
        help="the same corpus on other bodies (`build-corpus --body-stream N`), for --paired-shape-weight",
    )
    train.add_argument(
        "--paired-shape-weight",
        type=finite_float,
        default=0.0,
        help="weight of the paired-shape term: half of each batch is the other half's clips on other bodies",
    )
    add_dataset_flags(train)
    train.add_argument("--config", choices=("demo", "paper"), default="demo", help="model size (default: demo)")
    train.add_argument("--steps", type=count_int, default=10_000)
    train.add_argument(
        "--minutes", type=finite_float, default=None, help="stop (and save) after this much training time"
    )
    train.add_argument(
        "--frames-per-token", type=int, default=None, help="the generator's temporal patch size (default: the config's)"
    )
    train.add_argument(
        "--proportion-norm",
        choices=("batch", "layer"),
        default=None,
        help="how the estimator scales its proportion features (default: the --init-from checkpoint's, "
        "else the config's)",
    )
    train.add_argument(
        "--proportion-shape-head",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="whether the proportions also reach the estimator's gender and β directly (default: the "
        "--init-from checkpoint's, else the config's)",
    )
    train.add_argument("--batch-size", type=batch_size_int, default=32, help="generation samples per step, all ranks")
    train.add_argument("--estimation-batch-size", type=batch_size_int, default=16, help="estimation samples per step")
    train.add_argument("--estimation-max-frames", type=count_int, default=64, help="longest estimation window")
    train.add_argument("--lr", type=finite_float, default=1e-4)
    train.add_argument(
        "--lr-decay-steps",
        type=int,
        default=0,
        help="lower --lr linearly to zero over the last N of --steps (default 0: constant)",
    )
    train.add_argument("--ema-decay", type=finite_float, default=0.9999)
    train.add_argument("--seed", type=seed_int, default=0)
    train.add_argument(
        "--velocity-loss-weight",
        type=finite_float,
        default=0.0,
        help="MDM's velocity term (default 0, the paper's loss)",
    )
    train.add_argument(
        "--foot-step-loss-weight",
        type=finite_float,
        default=0.0,
        help="weight of the foot term: the feet's steps to the next frame against the target's, m² "
        "(default 0, the paper's loss)",
    )
    train.add_argument(
        "--speed-loss-weight",
        type=finite_float,
        default=0.0,
        help="weight of the speed term, (|Δx̂0| − |Δx0|)² per frame (default 0, the paper's loss)",
    )
    train.add_argument(
        "--dance-fraction",
        type=finite_float,
        default=None,
        help="share of dances per generation batch (default: the data's)",
    )
    train.add_argument(
        "--music-high-noise-probability",
        type=finite_float,
        default=0.0,
        help="how often a dance trains at the upper half of the noise levels (default 0, uniform)",
    )
    train.add_argument(
        "--low-noise-probability",
        type=finite_float,
        default=0.0,
        help="how often a sample trains at the lowest noise levels, t < 6 (default 0, uniform)",
    )
    train.add_argument(
        "--text-token-drop-probability",
        type=finite_float,
        default=0.0,
        help="how often each caption token but the first is masked out in training (default 0)",
    )
    train.add_argument(
        "--train-only",
        action="append",
        metavar="PREFIX",
        help="train only the parameters whose names start with PREFIX (repeatable), e.g. estimator.shape_head: "
        "the rest stays frozen (default: all)",
    )
    train.add_argument(
        "--init-from", default=None, help="checkpoint folder to start a new run from (tensors that fit are copied)"
    )
    train.add_argument("--save-every", type=count_int, default=500)
    train.add_argument("--threads", type=threads_int, default=0, help="torch CPU threads (default: torch's choice)")
    train.add_argument("--cpu", action="store_true", help="train on the CPU even when a GPU is present")
    train.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    train.set_defaults(handler=handlers.train)

    evaluate = commands.add_parser("evaluate", help="the paper's metrics on held-out corpus conditions")
    add_model_flags(evaluate)
    evaluate.add_argument("--out", default="docs/results.md", help="markdown report; the JSON goes beside it")
    evaluate.add_argument("--quick", action="store_true", help="fewer samples and one repeat (minutes, for training)")
    evaluate.add_argument(
        "--raw", action="store_true", help="measure the network's motion: no contact cleanup or seam blending"
    )
    add_guidance_flags(evaluate)
    evaluate.add_argument(
        "--evaluators", default=str(ASSETS / "evaluators"), help="evaluator folder (default: assets/evaluators)"
    )
    evaluate.add_argument(
        "--shape-rule-seeds",
        type=int,
        default=None,
        help="seeds of the shape-rule table (default 10, 5 with --quick; 0 leaves it out)",
    )
    evaluate.add_argument("--probes", default=None, help="also write the demo probes (docs/evaluation.md) here")
    evaluate.add_argument("--images", default="docs/images/eval", help="folder for the probes' contact sheets")
    add_dataset_flags(evaluate)
    evaluate.add_argument("--split", default="test", help="the datasets' split to evaluate on (default: test)")
    evaluate.add_argument(
        "--guo-evaluator",
        default=None,
        help="Guo et al.'s text-to-motion release: read the text metrics with their evaluator (needs --humanml3d)",
    )
    evaluate.set_defaults(handler=handlers.evaluate)

    evaluators = commands.add_parser(
        "train-evaluators", help="train the frozen evaluators of the paper's metrics on a corpus's training split"
    )
    evaluators.add_argument("--corpus", required=True, help="a corpus folder made by `odoriko build-corpus`")
    evaluators.add_argument(
        "--out", default=str(ASSETS / "evaluators"), help="output folder (default: assets/evaluators)"
    )
    evaluators.add_argument("--steps", type=count_int, default=None, help="steps per evaluator (default: 1200)")
    evaluators.add_argument("--batch-size", type=count_int, default=None, help="clips per step (default: 32)")
    evaluators.add_argument("--seed", type=seed_int, default=0)
    evaluators.add_argument(
        "--threads", type=threads_int, default=0, help="torch CPU threads (default: torch's choice)"
    )
    evaluators.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    evaluators.set_defaults(handler=handlers.train_evaluators)

    corpus = commands.add_parser("build-corpus", help="generate the procedural shape-aware corpus (deterministic)")
    corpus.add_argument("--out", required=True, help="output folder")
    corpus.add_argument("--size", type=count_int, default=None, help="number of clips (default: the corpus's 4000)")
    corpus.add_argument("--seed", type=seed_int, default=None, help="corpus seed (default: 0)")
    corpus.add_argument("--workers", type=count_int, default=1, help="processes")
    corpus.add_argument(
        "--body-stream",
        type=int,
        default=None,
        help="the partner corpus: every clip's performance on another body drawn from this stream (≥ 4)",
    )
    corpus.set_defaults(handler=handlers.build_corpus)

    body = commands.add_parser("build-body", help="rebuild the bundled procedural body files (deterministic)")
    body.add_argument(
        "--out",
        default=str(ASSETS / "body"),
        help="output folder (default: assets/body)",
    )
    body.set_defaults(handler=handlers.build_body)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    interrupt_on_sigterm()
    try:
        return int(args.handler(args))
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: whatever was being written is gone with its temporary file
        print(f"odoriko {args.command}: interrupted; no file was left half-written", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, FileExistsError) as error:
        print(f"odoriko {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # permission denied, name too long, disk full: the system's words and the path
        where = f": {error.filename}" if error.filename else ""
        print(f"odoriko {args.command}: error: {error.strerror or error}{where}", file=sys.stderr)
        return 2
