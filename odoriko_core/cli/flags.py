"""The flags the subcommands share and their types: each bad value ends at parsing, in the API's words,
before a model is loaded. Nothing here imports torch, so `odoriko --help` answers at once."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from odoriko_core.body.shape import GENDERS, NUM_BETAS, Shape
from odoriko_core.checks import check_integer, check_seed
from odoriko_core.motion.clip import check_fps

EXPORT_FORMATS = ("npz", "bvh-m", "bvh", "glb", "fbx", "mp4")  # bvh-m: BVH in metres (Blender's unit); bvh: centimetres

SKELETON_PRESETS = ("smpl", "mixamo", "ue5", "unity")  # export.skeletons.PRESETS, kept here to parse without torch

ASSETS = Path(__file__).resolve().parents[2] / "assets"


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


def load_model(args: argparse.Namespace):  # noqa: ANN202 - imports torch lazily
    from odoriko_core.pipeline import Odoriko

    return Odoriko.from_pretrained(args.checkpoint, smpl_dir=args.smpl_dir)


def finite_float(text: str) -> float:
    """argparse's float, without inf and nan (which would overflow or poison what they reach)."""
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


_Value = TypeVar("_Value")


def checked(parse: Callable[[str], object], check: Callable[[object], _Value]) -> Callable[[str], _Value]:
    """An argparse type that holds the flag to the API's own check, so a bad value ends at parsing, in
    the API's words, before a model is loaded."""

    def convert(text: str) -> _Value:
        try:
            return check(parse(text))
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from error

    return convert


seed_int = checked(int, lambda value: check_seed("seed", value))

count_int = checked(int, lambda value: check_integer("a count", value, 1, 2**31 - 1))
# 0 trains the other network alone; TrainConfig asks that one of the two batches be non-empty

batch_size_int = checked(int, lambda value: check_integer("a batch size", value, 0, 2**31 - 1))

threads_int = checked(int, lambda value: check_integer("threads", value, 0, 1024))

fps_float = checked(finite_float, lambda value: check_fps("fps", value))


def video_size(text: str) -> tuple[int, int]:
    """ "1280x720" -> (1280, 720)."""
    width, separator, height = text.lower().partition("x")
    if not separator or not width.isdigit() or not height.isdigit():
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}")
    return int(width), int(height)


def add_dataset_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--amass", default=None, help="AMASS root (needs --humanml3d); see docs/datasets.md")
    parser.add_argument("--humanml3d", default=None, help="HumanML3D root (index.csv, texts/)")
    parser.add_argument("--aistpp", default=None, help="AIST++ root (motions/, music/)")
    parser.add_argument("--aistpp-genders", default=None, help='JSON file of dancer genders, {"d04": "female"}')
    parser.add_argument("--finedance", default=None, help="FineDance root (motion/, music_wav/)")
    parser.add_argument("--3dpw", dest="pw3d", default=None, help="3DPW root (sequenceFiles/)")
    parser.add_argument("--emdb", default=None, help="EMDB root")


def dataset_samples(args: argparse.Namespace, *, split: str | None) -> list:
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


def add_model_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", default=None, help="checkpoint directory (default: the shipped demo)")
    parser.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    parser.add_argument("--steps", type=count_int, default=25, help="sampling steps (default: 25)")
    parser.add_argument("--seed", type=seed_int, default=0, help="random seed (default: 0)")


def add_smoothing_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--smoothing",
        type=finite_float,
        default=None,
        help="σ in frames of the Gaussian that filters the motion's jitter (default: the pipeline's, 0.75; 0: raw)",
    )
    parser.add_argument(
        "--raw",
        action="store_true",
        help="keep the network's motion on one floor offset: no contact grounding, foot locking or seam blending",
    )


def given(args: argparse.Namespace, *names: str) -> dict[str, Any]:
    """The named flags that were given; the others are left out, so the pipeline's own defaults apply
    (the parser does not import the pipeline, and torch with it, to read those defaults)."""
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def add_guidance_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--guidance", type=finite_float, default=None, help="classifier-free guidance scale (default: the pipeline's)"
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


def add_output_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="output file or folder")
    parser.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        default="npz",
        help="file format (default: npz); bvh-m is BVH in metres (Blender's unit), bvh in centimetres",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace existing files")
    parser.add_argument(
        "--video-size", type=video_size, default=(640, 480), help="MP4 width x height (default: 640x480)"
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
