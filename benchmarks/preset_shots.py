"""Each retarget preset as Blender imports it: a corpus walk exported as FBX (GLB for smpl) on each
skeleton, imported by Blender's own importer, rendered at one frame with its root, pelvis, a foot and a
hand labelled with the bone names Blender read. Needs Blender (`apt install blender python3-numpy`).

    python -m benchmarks.preset_shots --out docs/images
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

from odoriko_core.body import BodyModel
from odoriko_core.data.corpus import generate_clip
from odoriko_core.export import export_clips
from odoriko_core.export.fbx import blender_executable
from odoriko_core.export.skeletons import PRESETS
from odoriko_core.export.video import label_font
from odoriko_core.skeleton import SMPL_JOINT_NAMES

SCRIPT = Path(__file__).parent / "blender" / "render_rig.py"
LABELLED = ("pelvis", "left_ankle", "right_wrist")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--frame", type=int, default=30)
    args = parser.parse_args()
    blender = blender_executable()
    if blender is None:
        raise SystemExit("needs Blender: apt install blender python3-numpy")
    clip = next(sample for i in range(40) if "walk" in (sample := generate_clip(i, seed=0)).families).clip
    body = BodyModel.load(clip.shape.gender)
    with tempfile.TemporaryDirectory() as folder:
        for name, chosen in PRESETS.items():
            format = "glb" if name == "smpl" else "fbx"
            (path,) = export_clips([clip], format=format, path=Path(folder) / name, body_models=[body], skeleton=name)
            image = args.out / f"export_preset_{name}.png"
            run = subprocess.run(
                [
                    blender,
                    "-b",
                    "--factory-startup",
                    "--python",
                    str(SCRIPT),
                    "--",
                    str(path),
                    str(image),
                    str(args.frame),
                ],
                capture_output=True,
                text=True,
                check=True,
            )
            (line,) = [line for line in run.stdout.splitlines() if line.startswith("BONES")]
            pixels = json.loads(line[5:])
            bones = [chosen.bones[SMPL_JOINT_NAMES.index(joint)] for joint in LABELLED]
            shown = ([chosen.root] if chosen.root else []) + bones
            canvas = Image.open(image).convert("RGB")
            draw = ImageDraw.Draw(canvas)
            font = label_font(14)
            for bone in shown:
                x, y = pixels[bone]
                draw.ellipse((x - 4, y - 4, x + 4, y + 4), fill=(220, 60, 40))
                draw.text((x + 8, y - 8), bone, font=font, fill=(20, 20, 20))
            draw.text(
                (10, 10), f"{name} ({format.upper()}), as Blender imports it", font=label_font(16), fill=(20, 20, 20)
            )
            canvas.save(image)
            print(image)


if __name__ == "__main__":
    main()
