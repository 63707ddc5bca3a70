"""Can the demo generator fit the beat at all? Fine-tune it on a handful of training dances, then run
`odoriko evaluate`'s beat check on those same dances.

The shipped generator misses the beat on dances it was trained on as much as on held-out ones, so the
question is whether the chain from music features through the model, the sampler and the joints to the
beat metric is sound and the full corpus simply too much for the model, or whether something along that
chain is broken. A model that memorises a few dances must land their accents where the corpus does.
Shuffled music is no control here: shuffling keeps the music's temporal mean, which tells a few memorised
dances apart, so the model replays the right dance anyway.

    python benchmarks/probes/fit_few_dances.py --dances 16 --steps 1500 --out runs/fit16
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from odoriko_core.body import BodyModel
from odoriko_core.checkpoint import DEMO_CHECKPOINT, load_checkpoint
from odoriko_core.conditions import TextEncoder
from odoriko_core.data.corpus.generate import generate_clip
from odoriko_core.evaluation.demo_protocol import Conditions, ProtocolConfig, beats
from odoriko_core.model.config import OdorikoConfig
from odoriko_core.pipeline import Odoriko
from odoriko_core.training import TrainConfig, Trainer, prepare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dances", type=int, default=16, help="the first training-split dances of the corpus")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--out", type=Path, required=True, help="run folder (resumed if it holds a run)")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    dances, index = [], 0
    while len(dances) < args.dances:
        sample = generate_clip(index, seed=0)
        if sample.task == "m2d" and sample.split == "train":
            dances.append(sample)
        index += 1
    config = OdorikoConfig.demo()
    trainer = Trainer(
        prepare(dances, text_encoder=TextEncoder(max_tokens=config.generator.max_text_tokens)),
        model_config=config,
        train_config=TrainConfig(
            steps=args.steps,
            batch_size=16,
            estimation_batch_size=0,
            learning_rate=2e-4,
            ema_decay=0.999,
            dance_fraction=1.0,
            velocity_loss_weight=1.0,
            save_every=250,
            seed=11,
        ),
        out_dir=args.out,
        body_model_id=BodyModel.load("neutral").body_model_id,
    )
    if not trainer.resume():
        trainer.warm_start(load_checkpoint(DEMO_CHECKPOINT))
    trainer.fit()

    conditions = Conditions(by_family={}, walks=[], jumps=[], dances=dances, any=[])
    for name, checkpoint in (("shipped", None), (f"fitted to {args.dances} dances", args.out / "checkpoint")):
        model = Odoriko.from_pretrained(checkpoint)
        for guidance in (2.5, 1.0):
            print(f"\n{name}, guidance {guidance:g} (the table's dances are the training dances above):\n")
            print("\n".join(beats(model, conditions, ProtocolConfig(guidance=guidance))))


if __name__ == "__main__":
    main()
