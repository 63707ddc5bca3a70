"""Guo et al.'s released HumanML3D text–motion evaluator behind `TextMotionEmbedder`.

Published text-to-motion figures (R-Precision, FID, MM-Dist, Diversity on HumanML3D) are all read by one
frozen network pair, Guo et al.'s "text_mot_match" (CVPR 2022). With their release and HumanML3D on disk,
`odoriko evaluate --humanml3d ... --guo-evaluator RELEASE` reads this project's text metrics with it, so
that they can be set beside published ones. Nothing ships or downloads; `from_release` reads the
release's own layout:

    RELEASE/checkpoints/t2m/text_mot_match/model/finest.tar   torch checkpoint: text_encoder,
                                                              movement_encoder, motion_encoder
    RELEASE/checkpoints/t2m/Comp_v6_KLD01/meta/{mean,std}.npy the 263-d normalisation of their evaluation
    RELEASE/glove/our_vab_{data.npy,words.pkl,idx.pkl}       their GloVe vocabulary
    HUMANML3D/new_joints/000021.npy                           the reference skeleton of the vectors
    HUMANML3D/texts/*.txt                                     each caption's spaCy tokens

No code from these files runs: the checkpoint is read by `torch.load(weights_only=True)`, which admits
tensors and plain containers only, and the vocabulary pickles by the datasets' restricted unpickler. The
networks are sized from the checkpoint's tensor shapes, so a wrong file fails before anything is built.

Their evaluation is followed: a caption is its tokens wrapped in sos/eos and padded with unk to 22; a
clip becomes HumanML3D vectors (`humanml3d_vectors`), cropped to a multiple of 4 frames (196 at most),
normalised, zero-padded to 196 (the convolutions read into the padding, so the length is fixed), its foot
contacts dropped, downsampled ×4 by the movement encoder and read by a bidirectional GRU over the
valid steps. A caption HumanML3D does not list (this corpus's) is split into lower-case words tagged
OTHER, or their "VIP" classes; that is not their spaCy tagging, so such scores are not comparable to
published ones.
"""

from __future__ import annotations

import pickle
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import Tensor, nn

from odoriko_core.data.amass import read_captions
from odoriko_core.data.safe_pickle import load_pickle
from odoriko_core.evaluation.humanml3d_vectors import HUMANML3D_VECTOR_DIM, humanml3d_vectors, skeleton_offsets
from odoriko_core.motion import clip_joints

if TYPE_CHECKING:
    from odoriko_core.evaluation.features import ReferenceSkeleton
    from odoriko_core.motion import MotionClip

__all__ = ["GuoEvaluatorError", "GuoTextMotion", "MotionEncoderBiGRUCo", "MovementConvEncoder", "TextEncoderBiGRUCo"]

MAX_TEXT_TOKENS = 20
UNIT_LENGTH = 4  # frames per movement-encoder step
MAX_MOTION_FRAMES = 196  # every motion is zero-padded to this, so its convolutions see the same padding
POS_INDEX = {
    name: index
    for index, name in enumerate(
        ("VERB", "NOUN", "DET", "ADP", "NUM", "AUX", "PRON", "ADJ", "ADV", "Loc_VIP", "Body_VIP", "Obj_VIP",
         "Act_VIP", "Desc_VIP", "OTHER")
    )
}  # fmt: skip
VIP_WORDS = {
    "Loc_VIP": ("left", "right", "clockwise", "counterclockwise", "anticlockwise", "forward", "back", "backward",
                "up", "down", "straight", "curve"),
    "Body_VIP": ("arm", "chin", "foot", "feet", "face", "hand", "mouth", "leg", "waist", "eye", "knee", "shoulder",
                 "thigh"),
    "Obj_VIP": ("stair", "dumbbell", "chair", "window", "floor", "car", "ball", "handrail", "baseball", "basketball"),
    "Act_VIP": ("walk", "run", "swing", "pick", "bring", "kick", "put", "squat", "throw", "hop", "dance", "jump",
                "turn", "stumble", "stop", "sit", "lift", "lower", "raise", "wash", "stand", "kneel", "stroll",
                "rub", "bend", "balance", "flap", "jog", "shuffle", "lean", "rotate", "spin", "spread", "climb"),
    "Desc_VIP": ("slowly", "carefully", "fast", "careful", "slow", "quickly", "happy", "angry", "sad", "happily",
                 "angrily", "sadly"),
}  # fmt: skip
_VIP_CLASS = {word: name for name, words in VIP_WORDS.items() for word in words}


class GuoEvaluatorError(ValueError):
    """A release file that is missing, unreadable or not what the evaluator needs; names the file."""


class MovementConvEncoder(nn.Module):
    """Two stride-2 convolutions: 4 frames of 259-d motion to one 512-d movement step."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__()
        self.main = nn.Sequential(
            nn.Conv1d(input_size, hidden_size, 4, 2, 1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
            nn.Conv1d(hidden_size, output_size, 4, 2, 1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
        )
        self.out_net = nn.Linear(output_size, output_size)

    def forward(self, motion: Tensor) -> Tensor:
        return self.out_net(self.main(motion.transpose(1, 2)).transpose(1, 2))


class MotionEncoderBiGRUCo(nn.Module):
    """A bidirectional GRU whose two last states, through an MLP, are the co-embedding."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__()
        self.input_emb = nn.Linear(input_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = nn.Sequential(
            nn.Linear(hidden_size * 2, hidden_size),
            nn.LayerNorm(hidden_size),
            nn.LeakyReLU(0.2),
            nn.Linear(hidden_size, output_size),
        )
        self.hidden = nn.Parameter(torch.zeros(2, 1, hidden_size))

    def forward(self, inputs: Tensor, lengths: Tensor) -> Tensor:
        packed = nn.utils.rnn.pack_padded_sequence(
            self.input_emb(inputs), lengths.cpu(), batch_first=True, enforce_sorted=False
        )
        _, last = self.gru(packed, self.hidden.repeat(1, inputs.shape[0], 1))
        return self.output_net(torch.cat([last[0], last[1]], dim=-1))


class TextEncoderBiGRUCo(MotionEncoderBiGRUCo):
    """The text side: GloVe vectors plus an embedded part-of-speech one-hot, then the same BiGRU head."""

    def __init__(self, word_size: int, pos_size: int, hidden_size: int, output_size: int) -> None:
        super().__init__(word_size, hidden_size, output_size)
        self.pos_emb = nn.Linear(pos_size, word_size)

    def forward_text(self, words: Tensor, pos_one_hot: Tensor, lengths: Tensor) -> Tensor:
        return self.forward(words + self.pos_emb(pos_one_hot), lengths)


def _shape(state: Mapping[str, Tensor], key: str, source: Path) -> tuple[int, ...]:
    tensor = state.get(key)
    if not isinstance(tensor, Tensor):
        raise GuoEvaluatorError(f"{source}: no tensor {key!r}; is this text_mot_match's finest.tar?")
    return tuple(tensor.shape)


def _load_networks(path: Path) -> tuple[MovementConvEncoder, MotionEncoderBiGRUCo, TextEncoderBiGRUCo]:
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError as error:
        raise GuoEvaluatorError(f"{path}: no such file") from error
    except Exception as error:  # the safe loader refuses any object it would have to construct
        raise GuoEvaluatorError(f"{path}: not a checkpoint torch can read safely ({type(error).__name__})") from error
    parts = {}
    for key in ("movement_encoder", "motion_encoder", "text_encoder"):
        state = checkpoint.get(key) if isinstance(checkpoint, dict) else None
        if not isinstance(state, dict):
            raise GuoEvaluatorError(f"{path}: no {key!r} state dict; is this text_mot_match's finest.tar?")
        parts[key] = state
    hidden, movement_input, _ = _shape(parts["movement_encoder"], "main.0.weight", path)
    movement_output = _shape(parts["movement_encoder"], "main.3.weight", path)[0]
    motion_hidden, motion_input = _shape(parts["motion_encoder"], "input_emb.weight", path)
    motion_output = _shape(parts["motion_encoder"], "output_net.3.weight", path)[0]
    embedding, text_hidden = _shape(parts["text_encoder"], "output_net.3.weight", path)
    word_size, pos_size = _shape(parts["text_encoder"], "pos_emb.weight", path)
    if movement_input != HUMANML3D_VECTOR_DIM - 4 or pos_size != len(POS_INDEX) or motion_input != movement_output:
        raise GuoEvaluatorError(
            f"{path}: sized for {movement_input + 4}-d motion and {pos_size} POS classes, not HumanML3D's "
            f"{HUMANML3D_VECTOR_DIM} and {len(POS_INDEX)}"
        )
    networks = (
        MovementConvEncoder(movement_input, hidden, movement_output),
        MotionEncoderBiGRUCo(motion_input, motion_hidden, motion_output),
        TextEncoderBiGRUCo(word_size, pos_size, text_hidden, embedding),
    )
    for network, key in zip(networks, parts, strict=True):
        try:
            network.load_state_dict(parts[key])
        except RuntimeError as error:
            raise GuoEvaluatorError(f"{path}: {key} does not fit its network: {error}") from error
        network.eval()
    return networks


def _load_vocabulary(glove: Path) -> dict[str, np.ndarray]:
    try:
        vectors = np.load(glove / "our_vab_data.npy", allow_pickle=False)
        words = load_pickle(glove / "our_vab_words.pkl")
        index = load_pickle(glove / "our_vab_idx.pkl")
    except (OSError, ValueError, pickle.UnpicklingError) as error:
        raise GuoEvaluatorError(f"{glove}: unreadable GloVe vocabulary ({error})") from error
    if vectors.ndim != 2 or not isinstance(words, list) or not isinstance(index, dict):
        raise GuoEvaluatorError(f"{glove}: expected an (N, D) array, a word list and a word → row dict")
    try:
        vocabulary = {word: vectors[index[word]].astype(np.float32) for word in words}
    except (KeyError, IndexError, TypeError) as error:
        raise GuoEvaluatorError(f"{glove}: words and their rows disagree ({error!r})") from error
    if "unk" not in vocabulary:
        raise GuoEvaluatorError(f"{glove}: the vocabulary has no 'unk' vector")
    return vocabulary


def _load_array(path: Path, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.load(path, allow_pickle=False).astype(np.float64)
    except (OSError, ValueError) as error:
        raise GuoEvaluatorError(f"{path}: unreadable ({error})") from error
    if array.shape[1:] != shape[1:] or (shape[0] > 0 and array.shape[0] != shape[0]) or not np.isfinite(array).all():
        raise GuoEvaluatorError(f"{path}: expected finite values of shape {shape}, got {array.shape}")
    return array


def caption_tokens(humanml3d: Path) -> dict[str, list[str]]:
    """Each HumanML3D caption's spaCy tokens, from texts/*.txt (the first seen wins for a repeated caption)."""
    tokens: dict[str, list[str]] = {}
    for path in sorted((Path(humanml3d) / "texts").glob("*.txt")):
        for caption in read_captions(path):
            tokens.setdefault(caption.text, caption.tokens)
    return tokens


def plain_tokens(caption: str) -> list[str]:
    """The fallback tagging for a caption HumanML3D does not list: lower-case words, all OTHER."""
    return [f"{word}/OTHER" for word in re.findall(r"[a-z]+", caption.lower())]


@dataclass(frozen=True)
class GuoTextMotion:
    """Guo et al.'s evaluator as a `TextMotionEmbedder`: captions and clips into its 512-d space."""

    movement_encoder: MovementConvEncoder
    motion_encoder: MotionEncoderBiGRUCo
    text_encoder: TextEncoderBiGRUCo
    vocabulary: Mapping[str, np.ndarray]
    mean: np.ndarray
    std: np.ndarray
    target_offsets: np.ndarray
    tokens: Mapping[str, Sequence[str]]
    skeleton: ReferenceSkeleton

    @classmethod
    def from_release(cls, release: Path, *, humanml3d: Path, skeleton: ReferenceSkeleton) -> GuoTextMotion:
        release, humanml3d = Path(release), Path(humanml3d)
        networks = _load_networks(release / "checkpoints/t2m/text_mot_match/model/finest.tar")
        meta = release / "checkpoints/t2m/Comp_v6_KLD01/meta"
        std = _load_array(meta / "std.npy", (HUMANML3D_VECTOR_DIM,))
        if (std <= 0).any():
            raise GuoEvaluatorError(f"{meta / 'std.npy'}: standard deviations must be positive")
        reference = _load_array(humanml3d / "new_joints/000021.npy", (0, 22, 3))
        if len(reference) == 0:
            raise GuoEvaluatorError(f"{humanml3d / 'new_joints/000021.npy'}: no frames")
        return cls(
            *networks,
            vocabulary=_load_vocabulary(release / "glove"),
            mean=_load_array(meta / "mean.npy", (HUMANML3D_VECTOR_DIM,)),
            std=std,
            target_offsets=skeleton_offsets(reference[0]),
            tokens=caption_tokens(humanml3d),
            skeleton=skeleton,
        )

    def _token_features(self, token: str) -> tuple[np.ndarray, np.ndarray]:
        word, _, pos = token.partition("/")
        one_hot = np.zeros(len(POS_INDEX), dtype=np.float32)
        if word in self.vocabulary:
            vector = self.vocabulary[word]
            one_hot[POS_INDEX.get(_VIP_CLASS.get(word, pos), POS_INDEX["OTHER"])] = 1.0
        else:
            vector = self.vocabulary["unk"]
            one_hot[POS_INDEX["OTHER"]] = 1.0
        return vector, one_hot

    @torch.no_grad()
    def embed_texts(self, captions: Sequence[str]) -> np.ndarray:
        words, parts_of_speech, lengths = [], [], []
        for caption in captions:
            tokens = list(self.tokens.get(caption) or plain_tokens(caption))[:MAX_TEXT_TOKENS]
            tokens = ["sos/OTHER", *tokens, "eos/OTHER"]
            lengths.append(len(tokens))
            tokens += ["unk/OTHER"] * (MAX_TEXT_TOKENS + 2 - len(tokens))
            vectors, one_hots = zip(*(self._token_features(token) for token in tokens), strict=True)
            words.append(np.stack(vectors))
            parts_of_speech.append(np.stack(one_hots))
        embedded = self.text_encoder.forward_text(
            torch.from_numpy(np.stack(words)), torch.from_numpy(np.stack(parts_of_speech)), torch.tensor(lengths)
        )
        return embedded.numpy()

    @torch.no_grad()
    def embed_clips(self, clips: Sequence[MotionClip]) -> np.ndarray:
        normalised, steps = [], []
        for clip in clips:
            joints = clip_joints(clip, self.skeleton.bodies[clip.shape.gender]).numpy()[:, :22]
            vectors = humanml3d_vectors(joints, self.target_offsets)
            frames = min(len(vectors), MAX_MOTION_FRAMES) // UNIT_LENGTH * UNIT_LENGTH
            if frames == 0:
                raise ValueError(f"a clip of {clip.num_frames} frames is too short for the evaluator (>= 5)")
            normalised.append(((vectors[:frames] - self.mean) / self.std).astype(np.float32))
            steps.append(frames // UNIT_LENGTH)
        batch = np.zeros((len(normalised), MAX_MOTION_FRAMES, HUMANML3D_VECTOR_DIM), dtype=np.float32)
        for row, motion in zip(batch, normalised, strict=True):
            row[: len(motion)] = motion
        movements = self.movement_encoder(torch.from_numpy(batch)[..., :-4])
        return self.motion_encoder(movements, torch.tensor(steps)).numpy()
