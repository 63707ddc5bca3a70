"""A β0 sweep under one walking prompt, and a plot of stride length against β0.

Each body is generated from the same noise, so what differs between them is the shape; the stride comes
from `odoriko_core.motion.biomechanics.gait_parameters`, the same measure the evaluation uses.

    python examples/02_beta_sweep_stride.py --out runs/examples
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from odoriko_core.body import Shape
from odoriko_core.motion import clip_joints
from odoriko_core.motion.biomechanics import gait_parameters
from odoriko_core.pipeline import Odoriko


def plot(betas: list[float], strides: list[float | None], path: Path) -> None:
    """A small line plot, drawn with Pillow: β0 across, stride up."""
    width, height, margin = 480, 320, 48
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    known = [(b, s) for b, s in zip(betas, strides, strict=True) if s is not None]
    draw.rectangle([margin, margin // 2, width - margin // 2, height - margin], outline="black")
    draw.text((width // 2 - 20, height - margin + 16), "beta0", fill="black")
    draw.text((4, margin // 2), "stride (m)", fill="black")
    if known:
        low, high = min(s for _, s in known) * 0.95, max(s for _, s in known) * 1.05 + 1e-6
        points = [
            (
                margin + (b - betas[0]) / (betas[-1] - betas[0]) * (width - 1.5 * margin),
                height - margin - (s - low) / (high - low) * (height - 1.5 * margin),
            )
            for b, s in known
        ]
        draw.line(points, fill=(86, 148, 220), width=3)
        for (x, y), (_, s) in zip(points, known, strict=True):
            draw.ellipse([x - 4, y - 4, x + 4, y + 4], fill=(231, 111, 81))
            draw.text((x - 14, y - 18), f"{s:.2f}", fill="black")
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prompt", default="a person walks forward")
    parser.add_argument("--bodies", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument("--out", type=Path, default=Path("runs/examples"))
    args = parser.parse_args()

    model = Odoriko.from_pretrained()
    betas = np.linspace(-2.0, 2.0, args.bodies).tolist()
    shapes = [Shape("female", [beta] + [0.0] * 9) for beta in betas]
    clips = model.generate(text=args.prompt, shapes=shapes, num_frames=round(args.seconds * 20), steps=args.steps)
    strides: list[float | None] = []
    for beta, clip in zip(betas, clips, strict=True):
        joints = clip_joints(clip, model.body(clip.shape.gender)).numpy()
        try:
            strides.append(gait_parameters(joints, fps=clip.fps).stride_length)
        except ValueError:  # fewer than two plants of each foot: this body did not walk
            strides.append(None)
        print(f"β0 = {beta:+.1f}: stride " + ("(no steady gait)" if strides[-1] is None else f"{strides[-1]:.2f} m"))
    plot(betas, strides, args.out / "02" / "stride_against_beta0.png")
    print("wrote", args.out / "02" / "stride_against_beta0.png")


if __name__ == "__main__":
    main()
