"""How much of a held-out caption's action does the frozen text encoder carry? The generator reads
captions only through the encoder's token states and sentence embedding, so if a classifier fitted on
training captions' embeddings cannot tell a held-out caption's family, no amount of generator training
will: the paraphrase gap is then the encoder's, and the lever is the encoder (or the captions), not the
generator.

Captions of one action per family are drawn from each pool's templates (slot words at random), embedded
by the model's `TextEncoder`, and the held-out ones classified by three readers fitted on the training
ones: the nearest training caption, the nearest family centroid and a logistic regression (all on the
unit sentence embedding, cosine). Fresh training-pool captions are classified alike, as the control.
With the model's own encoder, two readers of the token states the generator attends to come beside
them: logistic regressions on each caption's max over its tokens (any one token can carry the family)
and on the mean and the max side by side.

    python benchmarks/probes/text_encoder_ceiling.py --captions 40
    python benchmarks/probes/text_encoder_ceiling.py --captions 30 --sentence-model path/to/all-mpnet-base-v2
"""

from __future__ import annotations

import argparse
import collections
import functools
from collections.abc import Callable

import numpy as np
import torch
from sklearn.linear_model import LogisticRegression

from odoriko_core.conditions.text import TextEncoder
from odoriko_core.data.corpus.captions import (
    ANGLE,
    COUNT,
    DIRECTION,
    FAMILIES,
    HEIGHT,
    SPEED,
    TEMPO,
    captions,
)

_WORDS = {
    "speed": tuple(SPEED),
    "direction": tuple(DIRECTION),
    "count": tuple(COUNT),
    "angle": tuple(ANGLE),
    "height": tuple(HEIGHT),
    "tempo": tuple(TEMPO),
    "side": ("left", "right"),
}


def _captions(family: str, split: str, count: int, rng: np.random.Generator) -> list[str]:
    """`count` captions of one `family` action from `split`'s templates, each with fresh slot words."""
    found: dict[str, None] = {}
    for _ in range(count * 20):
        words = {slot: str(options[int(rng.integers(len(options)))]) for slot, options in _WORDS.items()}
        for caption in captions([(family, words)], split=split, rng=rng, count=1):
            found[caption.text] = None
        if len(found) == count:
            break
    return list(found)


def _embed(encoder: TextEncoder, texts: list[str]) -> np.ndarray:
    return torch.stack([encoder.encode(text).global_feature for text in texts]).numpy()


def _pooled_tokens(encoder: TextEncoder, texts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Each caption's (max, mean) over its token states, the sequence the generator's text half reads (from
    the encoder's cache, filled by `_embed`)."""
    tokens = [encoder.encode(text).tokens for text in texts]
    return (
        torch.stack([states.max(0).values for states in tokens]).numpy(),
        torch.stack([states.mean(0) for states in tokens]).numpy(),
    )


def _mean_pooling_embedder(directory: str) -> Callable[[list[str]], np.ndarray]:
    """A local sentence-transformers folder (a BERT-style model whose sentence embedding is the masked
    mean of its token states), to ask whether another encoder would carry more of a held-out caption."""
    from transformers import AutoModel, AutoTokenizer

    tokenizer = AutoTokenizer.from_pretrained(directory, local_files_only=True)
    network = AutoModel.from_pretrained(directory, local_files_only=True).eval()

    def embed(texts: list[str]) -> np.ndarray:
        with torch.no_grad():
            batch = tokenizer(texts, padding=True, truncation=True, return_tensors="pt")
            states = network(**batch).last_hidden_state
            mask = batch["attention_mask"][..., None].to(states.dtype)
            return torch.nn.functional.normalize((states * mask).sum(1) / mask.sum(1), dim=-1).numpy()

    return embed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--captions", type=int, default=40, help="captions per family and pool")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--sentence-model",
        help="a local sentence-transformers folder (mean pooling) to read in place of the model's encoder",
    )
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    families = [f for f in FAMILIES if f != "dance"]
    if args.sentence_model:
        embed, source = _mean_pooling_embedder(args.sentence_model), args.sentence_model
    else:
        # Room for every drawn caption: the token readers below read the encodings the sentence readers made.
        encoder = TextEncoder(cache_size=3 * len(families) * args.captions)
        embed, source = functools.partial(_embed, encoder), encoder.global_source

    def drawn(split: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
        texts, labels = [], []
        for label, family in enumerate(families):
            found = _captions(family, split, args.captions, rng)
            texts += found
            labels += [label] * len(found)
        return embed(texts), np.array(labels), texts

    train_x, train_y, train_texts = drawn("train")
    control_x, control_y, control_texts = drawn("train")
    held_x, held_y, held_texts = drawn("heldout")
    centroids = np.stack([train_x[train_y == i].mean(0) for i in range(len(families))])
    centroids /= np.linalg.norm(centroids, axis=1, keepdims=True)
    logistic = LogisticRegression(max_iter=2000).fit(train_x, train_y)

    readers = {
        "nearest training caption": lambda x: train_y[(x @ train_x.T).argmax(1)],
        "nearest family centroid": lambda x: (x @ centroids.T).argmax(1),
        "logistic regression": logistic.predict,
    }
    print(f"encoder {source}; {len(train_y)} training captions, {len(families)} families\n")
    print("| reader | fresh training-pool captions | held-out captions |")
    print("|---|---:|---:|")
    for name, read in readers.items():
        print(f"| {name} | {np.mean(read(control_x) == control_y):.3f} | {np.mean(read(held_x) == held_y):.3f} |")
    if not args.sentence_model:
        pooled = {
            name: _pooled_tokens(encoder, texts)
            for name, texts in (("train", train_texts), ("control", control_texts), ("held", held_texts))
        }
        for name, features in (
            ("logistic regression, token max", lambda split: pooled[split][0]),
            ("logistic regression, token mean and max", lambda split: np.concatenate(pooled[split], axis=1)),
        ):
            fitted = LogisticRegression(max_iter=5000).fit(features("train"), train_y)
            fresh, held = (
                np.mean(fitted.predict(features(split)) == y) for split, y in (("control", control_y), ("held", held_y))
            )
            print(f"| {name} | {fresh:.3f} | {held:.3f} |")

    guesses = readers["nearest family centroid"](held_x)
    print("\n| family | held-out, centroid reader | most common confusion | a caption → its nearest training caption |")
    print("|---|---:|---|---|")
    for label, family in enumerate(families):
        rows = held_y == label
        confusions = collections.Counter(families[g] for g in guesses[rows] if g != label)
        worst = ", ".join(f"{f} ({n})" for f, n in confusions.most_common(2))
        example = int(np.flatnonzero(rows)[0])
        nearest = train_texts[int((held_x[example] @ train_x.T).argmax())]
        print(f"| {family} | {np.mean(guesses[rows] == label):.3f} | {worst} | {held_texts[example]!r} → {nearest!r} |")


if __name__ == "__main__":
    main()
