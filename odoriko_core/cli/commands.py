"""The subcommands' handlers: each reads its parsed flags and calls into the library, which holds the logic;
heavy imports (torch, the model) stay inside them."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from odoriko_core.body.shape import Shape
from odoriko_core.cli.flags import dataset_samples, given, load_model


def write_clips(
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


def generate(args: argparse.Namespace) -> int:
    model = load_model(args)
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
        **given(args, "smoothing", "guidance", "guidance_min_timestep", "shape_guidance"),
    )
    write_clips(clips, args, soundtrack=args.music, soundtrack_offset_s=args.music_offset)
    return 0


def estimate(args: argparse.Namespace) -> int:
    model = load_model(args)
    result = model.estimate(
        keypoints=args.keypoints,
        video=args.video,
        source_fps=args.fps,
        steps=args.steps,
        seed=args.seed,
        raw=args.raw,
        **given(args, "smoothing"),
    )
    print(
        f"estimated {result.shape.gender} (p_male = {result.male_probability:.2f}), "
        f"betas = {', '.join(f'{b:+.2f}' for b in result.shape.betas)}"
    )
    write_clips([result.clip], args)
    return 0


def assemble(args: argparse.Namespace) -> int:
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


def export(args: argparse.Namespace) -> int:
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
    write_clips(clips, args, soundtrack=song, soundtrack_offset_s=offset or 0.0)
    return 0


def train(args: argparse.Namespace) -> int:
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
    samples += dataset_samples(args, split=None)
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
        attach_partner_corpus(data, samples, args, body_model_id=body_model_id)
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


def attach_partner_corpus(data: object, samples: list, args: argparse.Namespace, *, body_model_id: str) -> None:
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


def evaluate(args: argparse.Namespace) -> int:
    import json

    from odoriko_core.evaluation.evaluators import EvaluatorSet
    from odoriko_core.evaluation.features import ReferenceSkeleton
    from odoriko_core.evaluation.results import ResultsConfig, collect_datasets, run_protocol
    from odoriko_core.io import atomic_path

    model = load_model(args)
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
        **given(args, "guidance", "guidance_min_timestep", "shape_guidance", "shape_rule_seeds"),
    )
    text_motion = None
    if args.guo_evaluator:
        from odoriko_core.evaluation.guo import GuoTextMotion

        if not args.humanml3d:
            raise ValueError("--guo-evaluator needs --humanml3d (its reference skeleton and caption tokens)")
        text_motion = GuoTextMotion.from_release(
            Path(args.guo_evaluator), humanml3d=Path(args.humanml3d), skeleton=skeleton
        )
    real = dataset_samples(args, split=args.split)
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


def train_evaluators(args: argparse.Namespace) -> int:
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


def build_corpus(args: argparse.Namespace) -> int:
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


def build_body(args: argparse.Namespace) -> int:
    from odoriko_core.body.build import build_body_files

    for path in build_body_files(Path(args.out)):
        print(path)
    return 0
