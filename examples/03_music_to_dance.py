"""Music to dance: a bundled song, its beats, and how often the dance's motion beats land on them.

python examples/03_music_to_dance.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

from odoriko_core.body import Shape
from odoriko_core.motion import clip_joints
from odoriko_core.motion.beats import beat_hit_rate, kinematic_beats
from odoriko_core.pipeline import Odoriko

TRACK = Path(__file__).resolve().parents[1] / "assets" / "audio" / "energetic_acoustic_1.ogg"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--music", type=Path, default=TRACK)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--steps", type=int, default=25)
    args = parser.parse_args()

    model = Odoriko.from_pretrained()
    music = model.encode_music(args.music)  # librosa features at 20 fps, with the beats
    beats = music.extras["beat_frames"]
    print(f"{args.music.name}: {music.length / 20:.1f} s, {music.extras['tempo_bpm']:.0f} BPM, {len(beats)} beats")
    clip = model.generate(music=music, shapes=[Shape("female")], num_frames=round(args.seconds * 20), steps=args.steps)[
        0
    ]
    joints = clip_joints(clip, model.body("female")).numpy()
    motion_beats = kinematic_beats(joints)
    in_clip = beats[beats < clip.num_frames]
    print(
        f"{len(motion_beats)} motion beats; {beat_hit_rate(motion_beats, in_clip):.2f} of them within two "
        "frames of a music beat"
    )


if __name__ == "__main__":
    main()
