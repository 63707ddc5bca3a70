"""The `odoriko` command. Each subcommand parses its flags here and calls into the library.

One file for every subcommand's flags and its short handler: the handlers hold no logic of their own
(that is the library's), and one parser in one place is what `--help` and the docs are read from."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from odoriko_core.body.shape import GENDERS, NUM_BETAS, Shape
from odoriko_core.checks import check_integer, check_seed
from odoriko_core.io import interrupt_on_sigterm
from odoriko_core.motion.clip import check_fps

if TYPE_CHECKING:
    pass

EXPORT_FORMATS = ("npz", "bvh-m", "bvh", "glb", "fbx", "mp4")  # bvh-m: BVH in metres (Blender's unit); bvh: centimetres
SKELETON_PRESETS = ("smpl", "mixamo", "ue5", "unity")  # export.skeletons.PRESETS, kept here to parse without torch
_ASSETS = Path(__file__).resolve().parents[1] / "assets"


def parse_shape(text: str) -> Shape:
    """ "female", "male:1.5,-0.5" (leading βs; the rest are 0) or "neutral:0,0,2"."""
    gender, _, values = text.partition(":")
    if gender not in GENDERS:
        raise argparse.ArgumentTypeError(f"gender must be one of {GENDERS}, got {gender!r}")
    try:
        betas = [float(value) for value in values.split(",")] if values else []
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"betas must be comma-separated numbers, got {values!r}") from error
    if len(betas) > NUM_BETAS:
        raise argparse.ArgumentTypeError(f"at most {NUM_BETAS} betas, got {len(betas)}")
    try:
        return Shape(gender=gender, betas=betas + [0.0] * (NUM_BETAS - len(betas)))
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def _load_model(args: argparse.Namespace):  # noqa: ANN202 - imports torch lazily
    from odoriko_core.pipeline import Odoriko

    return Odoriko.from_pretrained(args.checkpoint, smpl_dir=args.smpl_dir)


def _finite(text: str) -> float:
    """argparse's float, without inf and nan (which would overflow or poison what they reach)."""
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


_Value = TypeVar("_Value")


def _checked(parse: Callable[[str], object], check: Callable[[object], _Value]) -> Callable[[str], _Value]:
    """An argparse type that holds the flag to the API's own check, so a bad value ends at parsing, in
    the API's words, before a model is loaded."""

    def convert(text: str) -> _Value:
        try:
            return check(parse(text))
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from error

    return convert


_seed = _checked(int, lambda value: check_seed("seed", value))
_count = _checked(int, lambda value: check_integer("a count", value, 1, 2**31 - 1))
# 0 trains the other network alone; TrainConfig asks that one of the two batches be non-empty
_batch_size = _checked(int, lambda value: check_integer("a batch size", value, 0, 2**31 - 1))
_threads = _checked(int, lambda value: check_integer("threads", value, 0, 1024))
_fps = _checked(_finite, lambda value: check_fps("fps", value))


def _video_size(text: str) -> tuple[int, int]:
    """ "1280x720" -> (1280, 720)."""
    width, separator, height = text.lower().partition("x")
    if not separator or not width.isdigit() or not height.isdigit():
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}")
    return int(width), int(height)


def _write(
    clips: list, args: argparse.Namespace, *, soundtrack: str | None = None, soundtrack_offset_s: float = 0.0
) -> None:
    """Export `clips` as the output flags ask; an MP4 of a dance carries its song from where the dance began,
    and labels each body as the studio does."""
    from odoriko_core.export import export_clips
    from odoriko_core.export.placement import body_label

    # args.out stays a str: Path() would drop the trailing "/" that marks a folder not made yet
    for path in export_clips(
        clips,
        format=args.format,
        path=args.out,
        smpl_dir=args.smpl_dir,
        overwrite=args.overwrite,
        size=args.video_size,
        soundtrack=soundtrack,
        soundtrack_offset_s=soundtrack_offset_s,
        labels=[body_label(index, clip.shape) for index, clip in enumerate(clips)],
        skeleton=args.skeleton,
        in_place=args.in_place,
    ):
        print(path)


def _generate(args: argparse.Namespace) -> int:
    model = _load_model(args)
    clips = model.generate(
        text=args.text,
        music=args.music,
        shapes=args.shape or [Shape()],
        num_frames=None if args.seconds is None else round(args.seconds * 20),
        steps=args.steps,
        sampler=args.sampler,
        seed=args.seed,
        lock_noise=not args.independent_noise,
        music_offset_s=args.music_offset,
        raw=args.raw,
        **_given(args, "smoothing", "guidance", "guidance_min_timestep", "shape_guidance"),
    )
    _write(clips, args, soundtrack=args.music, soundtrack_offset_s=args.music_offset)
    return 0


def _estimate(args: argparse.Namespace) -> int:
    model = _load_model(args)
    result = model.estimate(
        keypoints=args.keypoints,
        video=args.video,
        source_fps=args.fps,
        steps=args.steps,
        seed=args.seed,
        raw=args.raw,
        **_given(args, "smoothing"),
    )
    print(
        f"estimated {result.shape.gender} (p_male = {result.male_probability:.2f}), "
        f"betas = {', '.join(f'{b:+.2f}' for b in result.shape.betas)}"
    )
    _write([result.clip], args)
    return 0


def _assemble(args: argparse.Namespace) -> int:
    from odoriko_core.checkpoint import assemble, blend_generators, load_checkpoint, save_checkpoint

    out = Path(args.out)
    if out.exists() and not args.overwrite:
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it")
    generator, estimator = load_checkpoint(Path(args.generator)), load_checkpoint(Path(args.estimator))
    if args.blend is not None:
        generator = blend_generators(generator, load_checkpoint(Path(args.blend)), weight=args.blend_weight)
    combined = assemble(generator=generator, estimator=estimator)
    save_checkpoint(combined, out)
    print(out)
    return 0


def _export(args: argparse.Namespace) -> int:
    from odoriko_core.export import load_npz

    clips = [load_npz(Path(path)) for path in args.inputs]
    if args.fps is not None:
        from odoriko_core.motion import resample

        clips = [resample(clip, args.fps) for clip in clips]
    song, offset = args.music, args.music_offset
    recorded = {(clip.metadata.get("music", ""), clip.metadata.get("music_offset_s", "")) for clip in clips}
    if song is None and args.format == "mp4" and len(recorded) == 1:  # the clips' own song, where it still is
        ((path, recorded_offset),) = recorded
        if path and Path(path).is_file():
            song = path
            offset = float(recorded_offset or 0.0) if offset is None else offset
    _write(clips, args, soundtrack=song, soundtrack_offset_s=offset or 0.0)
    return 0


def _train(args: argparse.Namespace) -> int:
    import hashlib
    import logging

    import torch

    from odoriko_core.body import BodyModel
    from odoriko_core.checkpoint import load_checkpoint
    from odoriko_core.conditions import TextEncoder
    from odoriko_core.model.config import OdorikoConfig
    from odoriko_core.training import TrainConfig, Trainer, init_distributed, load_prepared, prepare, save_prepared
    from odoriko_core.training.run_config import config_of_run

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    # the run's settings are checked before any data is read
    train_config = TrainConfig(
        steps=args.steps,
        batch_size=args.batch_size,
        estimation_batch_size=args.estimation_batch_size,
        learning_rate=args.lr,
        lr_decay_steps=args.lr_decay_steps,
        ema_decay=args.ema_decay,
        seed=args.seed,
        save_every=args.save_every,
        estimation_max_frames=args.estimation_max_frames,
        velocity_loss_weight=args.velocity_loss_weight,
        speed_loss_weight=args.speed_loss_weight,
        dance_fraction=args.dance_fraction,
        music_high_noise_probability=args.music_high_noise_probability,
        low_noise_probability=args.low_noise_probability,
        text_token_drop_probability=args.text_token_drop_probability,
        paired_shape_weight=args.paired_shape_weight,
        foot_step_loss_weight=args.foot_step_loss_weight,
        train_only=tuple(args.train_only or ()),
    )
    init_distributed()
    samples: list = []
    if args.corpus:
        from odoriko_core.data.corpus import load_corpus

        samples += load_corpus(Path(args.corpus), split="train")
    corpus_size = len(samples)
    samples += _dataset_samples(args, split=None)
    if not samples:
        raise ValueError("no training data: pass --corpus DIR (see `odoriko build-corpus`) and/or dataset folders")
    model_config = OdorikoConfig.paper() if args.config == "paper" else OdorikoConfig.demo()
    if args.frames_per_token is not None:
        generator = dataclasses.replace(model_config.generator, frames_per_token=args.frames_per_token)
        model_config = dataclasses.replace(model_config, generator=generator)
    init_from = None if args.init_from is None else load_checkpoint(Path(args.init_from))
    model_config = config_of_run(
        Path(args.out),
        requested=model_config,
        init_from=None if init_from is None else init_from.config,
        estimator_changes={
            name: value
            for name, value in (
                ("proportion_norm", args.proportion_norm),
                ("proportion_shape_head", args.proportion_shape_head),
            )
            if value is not None
        },
    )
    if args.threads:
        torch.set_num_threads(args.threads)
    text_encoder = TextEncoder(max_tokens=model_config.generator.max_text_tokens)
    body_model_id = BodyModel.load("neutral", smpl_dir=args.smpl_dir).body_model_id
    # A corpus-only run keeps its prepared tensors beside the corpus, for the next run on the same data.
    cache = Path(args.corpus) / "prepared.safetensors" if args.corpus and len(samples) == corpus_size else None
    key = ""
    if cache is not None:
        manifest = hashlib.sha256((Path(args.corpus) / "manifest.json").read_bytes()).hexdigest()
        key = f"{manifest}|{text_encoder.token_source}|{text_encoder.max_tokens}|{body_model_id}"
    data = load_prepared(cache, key=key) if cache is not None else None
    if data is None:
        data = prepare(samples, text_encoder=text_encoder, smpl_dir=args.smpl_dir)
        if cache is not None and int(os.environ.get("RANK", "0")) == 0:
            save_prepared(data, cache, key=key)
    if args.partner_corpus:
        _attach_partner_corpus(data, samples, args, body_model_id=body_model_id)
    device = "cuda" if torch.cuda.is_available() and not args.cpu else "cpu"
    if device == "cuda" and "LOCAL_RANK" in os.environ:
        device = f"cuda:{int(os.environ['LOCAL_RANK'])}"
    trainer = Trainer(
        data,
        model_config=model_config,
        train_config=train_config,
        out_dir=Path(args.out),
        body_model_id=body_model_id,
        device=device,
        smpl_dir=None if args.smpl_dir is None else Path(args.smpl_dir),
    )
    if trainer.resume():
        print(f"resuming {args.out} at step {trainer.step}")
    elif args.init_from is not None:
        fresh = trainer.warm_start(init_from)
        print(f"starting from the weights of {args.init_from}; initialised afresh: {', '.join(fresh) or 'none'}")
    trainer.fit(max_seconds=None if args.minutes is None else 60 * args.minutes)
    return 0


def _attach_partner_corpus(data: object, samples: list, args: argparse.Namespace, *, body_model_id: str) -> None:
    """Every training clip's partner from --partner-corpus, encoded once and kept beside that corpus."""
    from odoriko_core.data.corpus import load_corpus
    from odoriko_core.training.partners import (
        CACHE_NAME,
        attach_partners,
        cache_key,
        encode_partners,
        load_partners,
        save_partners,
    )

    if not args.corpus or len(samples) != len(data.samples):
        raise ValueError("--partner-corpus pairs the clips of --corpus, and works on a corpus-only run")
    partner_dir = Path(args.partner_corpus)
    key = cache_key(Path(args.corpus), partner_dir, body_model_id)
    partners = load_partners(partner_dir / CACHE_NAME, key=key)
    if partners is None:
        partners = encode_partners(samples, load_corpus(partner_dir, split="train"), smpl_dir=args.smpl_dir)
        if int(os.environ.get("RANK", "0")) == 0:
            save_partners(partners, partner_dir / CACHE_NAME, key=key)
    attach_partners(data, partners)


def _evaluate(args: argparse.Namespace) -> int:
    import json

    from odoriko_core.evaluation.evaluators import EvaluatorSet
    from odoriko_core.evaluation.features import ReferenceSkeleton
    from odoriko_core.evaluation.results import ResultsConfig, collect_datasets, run_protocol
    from odoriko_core.io import atomic_path

    model = _load_model(args)
    if args.probes:
        from odoriko_core.evaluation.demo_protocol import ProtocolConfig, run

        probes = run(
            model,
            config=ProtocolConfig(steps=args.steps, corpus_seed=args.seed, raw=args.raw),
            image_dir=Path(args.images),
        )
        with atomic_path(Path(args.probes)) as temporary:
            temporary.write_text(probes)
    evaluators = EvaluatorSet.load(Path(args.evaluators))
    skeleton = ReferenceSkeleton(smpl_dir=args.smpl_dir)
    if evaluators.metadata.get("body_model_id") not in (None, skeleton.body_model_id):
        print(
            f"warning: the evaluators were trained on body {evaluators.metadata['body_model_id']!r}, "
            f"not {skeleton.body_model_id!r}",
            file=sys.stderr,
        )
    config = ResultsConfig.quick() if args.quick else ResultsConfig()
    config = dataclasses.replace(
        config,
        steps=args.steps,
        corpus_seed=args.seed,
        raw=args.raw,
        **_given(args, "guidance", "guidance_min_timestep", "shape_guidance", "shape_rule_seeds"),
    )
    text_motion = None
    if args.guo_evaluator:
        from odoriko_core.evaluation.guo import GuoTextMotion

        if not args.humanml3d:
            raise ValueError("--guo-evaluator needs --humanml3d (its reference skeleton and caption tokens)")
        text_motion = GuoTextMotion.from_release(
            Path(args.guo_evaluator), humanml3d=Path(args.humanml3d), skeleton=skeleton
        )
    real = _dataset_samples(args, split=args.split)
    held = collect_datasets(model, real, config) if real else None
    report, document = run_protocol(
        model, evaluators, config=config, skeleton=skeleton, held=held, text_motion=text_motion
    )
    command = "odoriko evaluate " + " ".join(sys.argv[2:]) if len(sys.argv) > 1 else "odoriko evaluate"
    header = (
        f"# Results: {args.checkpoint or 'the shipped demo checkpoint'}\n\n"
        f"Made by `{command}` in {document['seconds'] / 60:.1f} min "
        f"({'quick' if args.quick else 'full'} protocol). Every number below is measured; see "
        "docs/metrics.md for the definitions.\n\n"
        + ("Text metrics read by Guo et al.'s released evaluator.\n\n" if text_motion is not None else "")
        + (
            "`--raw`: the network's motion, without the contact cleanup or the windows' cross-fade.\n\n"
            if args.raw
            else ""
        )
    )
    out = Path(args.out)
    document["command"] = command
    with atomic_path(out) as temporary:
        temporary.write_text(header + report)
    with atomic_path(out.with_suffix(".json")) as temporary:
        temporary.write_text(json.dumps(document, indent=1, sort_keys=True, default=float) + "\n")
    print(header + report)
    return 0


def _train_evaluators(args: argparse.Namespace) -> int:
    import logging

    import torch

    from odoriko_core.conditions import TextEncoder
    from odoriko_core.data.corpus.store import CorpusManifest, load_corpus
    from odoriko_core.evaluation.features import ReferenceSkeleton
    from odoriko_core.evaluation.train_evaluators import EvaluatorTraining, train_evaluators

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.threads:
        torch.set_num_threads(args.threads)
    corpus = Path(args.corpus)
    manifest = CorpusManifest.load(corpus)
    evaluators = train_evaluators(
        load_corpus(corpus, split="train"),
        load_corpus(corpus, split="heldout"),
        skeleton=ReferenceSkeleton(smpl_dir=args.smpl_dir),
        text_encoder=TextEncoder(),
        training=EvaluatorTraining(
            seed=args.seed,
            **{name: value for name, value in (("steps", args.steps), ("batch_size", args.batch_size)) if value},
        ),
        recipe={"seed": manifest.seed, "size": manifest.size, "provenance": manifest.provenance},
    )
    evaluators.save(Path(args.out))
    metadata = evaluators.metadata
    print(f"trained in {metadata['train_seconds']:.0f} s -> {args.out}")
    for name, value in metadata["heldout_real"].items():
        print(f"  held-out real clips, {name}: {value}")
    return 0


def _build_corpus(args: argparse.Namespace) -> int:
    import time

    from odoriko_core.data.corpus.store import DEFAULT_SEED, DEFAULT_SIZE, build_corpus

    size = DEFAULT_SIZE if args.size is None else args.size
    started = time.perf_counter()
    build_corpus(
        Path(args.out),
        size=size,
        seed=DEFAULT_SEED if args.seed is None else args.seed,
        workers=args.workers,
        body_stream=args.body_stream,
    )
    seconds = time.perf_counter() - started
    print(f"{size} clips in {seconds:.1f} s ({size / seconds:.1f} clips/s) -> {args.out}")
    return 0


def _build_body(args: argparse.Namespace) -> int:
    from odoriko_core.body.build import build_body_files

    for path in build_body_files(Path(args.out)):
        print(path)
    return 0


def _add_dataset_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--amass", default=None, help="AMASS root (needs --humanml3d); see docs/datasets.md")
    parser.add_argument("--humanml3d", default=None, help="HumanML3D root (index.csv, texts/)")
    parser.add_argument("--aistpp", default=None, help="AIST++ root (motions/, music/)")
    parser.add_argument("--aistpp-genders", default=None, help='JSON file of dancer genders, {"d04": "female"}')
    parser.add_argument("--finedance", default=None, help="FineDance root (motion/, music_wav/)")
    parser.add_argument("--3dpw", dest="pw3d", default=None, help="3DPW root (sequenceFiles/)")
    parser.add_argument("--emdb", default=None, help="EMDB root")


def _dataset_samples(args: argparse.Namespace, *, split: str | None) -> list:
    """The samples of every dataset folder named on the command line (none: an empty list)."""

    real = {
        "amass": args.amass,
        "humanml3d": args.humanml3d,
        "aistpp": args.aistpp,
        "finedance": args.finedance,
        "pw3d": args.pw3d,
        "emdb": args.emdb,
    }
    if not any(real.values()):
        return []
    from odoriko_core.data.datasets import iter_samples, open_datasets

    genders = Path(args.aistpp_genders) if args.aistpp_genders else None
    loaders = open_datasets(**{k: Path(v) for k, v in real.items() if v}, aistpp_genders=genders, split=split)
    samples = list(iter_samples(loaders))
    for loader in loaders:
        for skipped in loader.skipped:
            print(f"skipped {skipped.path}: {skipped.reason}", file=sys.stderr)
    return samples


def _add_model_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", default=None, help="checkpoint directory (default: the shipped demo)")
    parser.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    parser.add_argument("--steps", type=_count, default=25, help="sampling steps (default: 25)")
    parser.add_argument("--seed", type=_seed, default=0, help="random seed (default: 0)")


def _add_smoothing_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--smoothing",
        type=_finite,
        default=None,
        help="σ in frames of the Gaussian that filters the motion's jitter (default: the pipeline's, 0.75; 0: raw)",
    )
    parser.add_argument(
        "--raw",
        action="store_true",
        help="keep the network's motion on one floor offset: no contact grounding, foot locking or seam blending",
    )


def _given(args: argparse.Namespace, *names: str) -> dict[str, Any]:
    """The named flags that were given; the others are left out, so the pipeline's own defaults apply
    (the parser does not import the pipeline, and torch with it, to read those defaults)."""
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def _add_guidance_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--guidance", type=_finite, default=None, help="classifier-free guidance scale (default: the pipeline's)"
    )
    parser.add_argument(
        "--guidance-min-timestep",
        type=int,
        default=None,
        help="guide only at timesteps t ≥ this of the 50, the conditional pass alone below (default: the pipeline's)",
    )
    parser.add_argument(
        "--shape-guidance",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="guidance sharpens the body's effect on the motion too: the unconditional pass without the shape "
        "(default: the pipeline's)",
    )


def _add_output_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="output file or folder")
    parser.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        default="npz",
        help="file format (default: npz); bvh-m is BVH in metres (Blender's unit), bvh in centimetres",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace existing files")
    parser.add_argument(
        "--video-size", type=_video_size, default=(640, 480), help="MP4 width x height (default: 640x480)"
    )
    parser.add_argument(
        "--skeleton",
        choices=SKELETON_PRESETS,
        default="smpl",
        help="GLB and BVH bone names: SMPL's, or a retarget preset's (mixamo, ue5, unity) with a root bone on "
        "the floor carrying the travel (default: smpl)",
    )
    parser.add_argument(
        "--in-place", action="store_true", help="GLB and BVH: keep the body where its motion began (no travel)"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="odoriko", description="Shape-aware multimodal motion diffusion.")
    commands = parser.add_subparsers(dest="command", required=True)

    generate = commands.add_parser("generate", help="motion from text and/or music for one or more bodies")
    generate.add_argument("--text", default=None, help="a prompt, e.g. 'a person walks forward then waves'")
    generate.add_argument("--music", default=None, help="an audio file (wav, flac, ogg, mp3 where supported)")
    generate.add_argument("--music-offset", type=_finite, default=0.0, help="start of the music, seconds")
    generate.add_argument(
        "--shape",
        type=parse_shape,
        action="append",
        help="a body: 'female', 'male:1.5,-0.5' (leading betas); repeat for a comparison",
    )
    generate.add_argument("--seconds", type=_finite, default=None, help="duration (default: 6 s, or the music's)")
    generate.add_argument("--sampler", choices=("unipc", "ddim"), default="unipc")
    _add_guidance_flags(generate)
    generate.add_argument(
        "--independent-noise",
        action="store_true",
        help="draw separate noise per body instead of sharing one (bodies then differ by more than shape)",
    )
    _add_model_flags(generate)
    _add_smoothing_flag(generate)
    _add_output_flags(generate)
    generate.set_defaults(handler=_generate)

    estimate = commands.add_parser("estimate", help="motion and body shape from 2D keypoints or a video")
    source = estimate.add_mutually_exclusive_group(required=True)
    source.add_argument("--keypoints", default=None, help="OpenPose JSON folder or .npy/.npz (frames, 18, 3)")
    source.add_argument("--video", default=None, help="a video file (needs the optional pose detector)")
    estimate.add_argument("--fps", type=_fps, default=None, help="frame rate of the keypoints, 1-1000 (default: 20)")
    _add_model_flags(estimate)
    _add_smoothing_flag(estimate)
    _add_output_flags(estimate)
    estimate.set_defaults(handler=_estimate)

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
        type=_finite,
        default=None,
        help="seconds into the song where the motion starts (default: the clips' recorded offset, else 0)",
    )
    export.add_argument(
        "--fps",
        type=_fps,
        default=None,
        help="frame rate of the file, e.g. 24, 30 or 60 for an editor's scene (default: the clip's, 20): "
        "rotations slerped, the same duration",
    )
    _add_output_flags(export)
    export.set_defaults(handler=_export)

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
        "--blend-weight", type=_finite, default=0.5, metavar="W", help="w of --blend, in [0, 1] (default: 0.5)"
    )
    assembled.add_argument("--out", required=True, help="the new checkpoint folder")
    assembled.add_argument("--overwrite", action="store_true")
    assembled.set_defaults(handler=_assemble)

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
        type=_finite,
        default=0.0,
        help="weight of the paired-shape term: half of each batch is the other half's clips on other bodies",
    )
    _add_dataset_flags(train)
    train.add_argument("--config", choices=("demo", "paper"), default="demo", help="model size (default: demo)")
    train.add_argument("--steps", type=_count, default=10_000)
    train.add_argument("--minutes", type=_finite, default=None, help="stop (and save) after this much training time")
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
    train.add_argument("--batch-size", type=_batch_size, default=32, help="generation samples per step, all ranks")
    train.add_argument("--estimation-batch-size", type=_batch_size, default=16, help="estimation samples per step")
    train.add_argument("--estimation-max-frames", type=_count, default=64, help="longest estimation window")
    train.add_argument("--lr", type=_finite, default=1e-4)
    train.add_argument(
        "--lr-decay-steps",
        type=int,
        default=0,
        help="lower --lr linearly to zero over the last N of --steps (default 0: constant)",
    )
    train.add_argument("--ema-decay", type=_finite, default=0.9999)
    train.add_argument("--seed", type=_seed, default=0)
    train.add_argument(
        "--velocity-loss-weight", type=_finite, default=0.0, help="MDM's velocity term (default 0, the paper's loss)"
    )
    train.add_argument(
        "--foot-step-loss-weight",
        type=_finite,
        default=0.0,
        help="weight of the foot term: the feet's steps to the next frame against the target's, m² "
        "(default 0, the paper's loss)",
    )
    train.add_argument(
        "--speed-loss-weight",
        type=_finite,
        default=0.0,
        help="weight of the speed term, (|Δx̂0| − |Δx0|)² per frame (default 0, the paper's loss)",
    )
    train.add_argument(
        "--dance-fraction",
        type=_finite,
        default=None,
        help="share of dances per generation batch (default: the data's)",
    )
    train.add_argument(
        "--music-high-noise-probability",
        type=_finite,
        default=0.0,
        help="how often a dance trains at the upper half of the noise levels (default 0, uniform)",
    )
    train.add_argument(
        "--low-noise-probability",
        type=_finite,
        default=0.0,
        help="how often a sample trains at the lowest noise levels, t < 6 (default 0, uniform)",
    )
    train.add_argument(
        "--text-token-drop-probability",
        type=_finite,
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
    train.add_argument("--save-every", type=_count, default=500)
    train.add_argument("--threads", type=_threads, default=0, help="torch CPU threads (default: torch's choice)")
    train.add_argument("--cpu", action="store_true", help="train on the CPU even when a GPU is present")
    train.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    train.set_defaults(handler=_train)

    evaluate = commands.add_parser("evaluate", help="the paper's metrics on held-out corpus conditions")
    _add_model_flags(evaluate)
    evaluate.add_argument("--out", default="docs/results.md", help="markdown report; the JSON goes beside it")
    evaluate.add_argument("--quick", action="store_true", help="fewer samples and one repeat (minutes, for training)")
    evaluate.add_argument(
        "--raw", action="store_true", help="measure the network's motion: no contact cleanup or seam blending"
    )
    _add_guidance_flags(evaluate)
    evaluate.add_argument(
        "--evaluators", default=str(_ASSETS / "evaluators"), help="evaluator folder (default: assets/evaluators)"
    )
    evaluate.add_argument(
        "--shape-rule-seeds",
        type=int,
        default=None,
        help="seeds of the shape-rule table (default 10, 5 with --quick; 0 leaves it out)",
    )
    evaluate.add_argument("--probes", default=None, help="also write the demo probes (docs/evaluation.md) here")
    evaluate.add_argument("--images", default="docs/images/eval", help="folder for the probes' contact sheets")
    _add_dataset_flags(evaluate)
    evaluate.add_argument("--split", default="test", help="the datasets' split to evaluate on (default: test)")
    evaluate.add_argument(
        "--guo-evaluator",
        default=None,
        help="Guo et al.'s text-to-motion release: read the text metrics with their evaluator (needs --humanml3d)",
    )
    evaluate.set_defaults(handler=_evaluate)

    evaluators = commands.add_parser(
        "train-evaluators", help="train the frozen evaluators of the paper's metrics on a corpus's training split"
    )
    evaluators.add_argument("--corpus", required=True, help="a corpus folder made by `odoriko build-corpus`")
    evaluators.add_argument(
        "--out", default=str(_ASSETS / "evaluators"), help="output folder (default: assets/evaluators)"
    )
    evaluators.add_argument("--steps", type=_count, default=None, help="steps per evaluator (default: 1200)")
    evaluators.add_argument("--batch-size", type=_count, default=None, help="clips per step (default: 32)")
    evaluators.add_argument("--seed", type=_seed, default=0)
    evaluators.add_argument("--threads", type=_threads, default=0, help="torch CPU threads (default: torch's choice)")
    evaluators.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    evaluators.set_defaults(handler=_train_evaluators)

    corpus = commands.add_parser("build-corpus", help="generate the procedural shape-aware corpus (deterministic)")
    corpus.add_argument("--out", required=True, help="output folder")
    corpus.add_argument("--size", type=_count, default=None, help="number of clips (default: the corpus's 4000)")
    corpus.add_argument("--seed", type=_seed, default=None, help="corpus seed (default: 0)")
    corpus.add_argument("--workers", type=_count, default=1, help="processes")
    corpus.add_argument(
        "--body-stream",
        type=int,
        default=None,
        help="the partner corpus: every clip's performance on another body drawn from this stream (≥ 4)",
    )
    corpus.set_defaults(handler=_build_corpus)

    body = commands.add_parser("build-body", help="rebuild the bundled procedural body files (deterministic)")
    body.add_argument(
        "--out",
        default=str(_ASSETS / "body"),
        help="output folder (default: assets/body)",
    )
    body.set_defaults(handler=_build_body)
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


if __name__ == "__main__":
    raise SystemExit(main())
