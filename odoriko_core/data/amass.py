"""AMASS motions with HumanML3D's captions: the paper's text-to-motion data (Sec. 4.1).

The paper skips HumanML3D's retargeting and trains on AMASS's own SMPL+H parameters, which keep each
subject's gender and β. This loader therefore reproduces HumanML3D's *indexing* on the AMASS files:

- index.csv rows (source_path, start_frame, end_frame, new_name) name `./pose_data/<dataset>/.../<x>.npy`,
  which HumanML3D's raw_pose_processing made from AMASS `<dataset>/.../<x>.npz` by keeping every
  int(fps / 20)-th frame ("stride"). It then dropped the first seconds of five datasets (`_TRIM_FRAMES`)
  and sliced [start_frame:end_frame] (clamped to the file, as Python slicing is). HumanML3D frame k of a
  row is therefore source time (trim + start_frame + k) · stride / fps; the clip is resampled from the
  source at 20 fps over that span, which gives exactly HumanML3D's frames when fps is a multiple of 20.
- texts/<name>.txt lines are "caption#tokens#start#end". Captions with start = end = 0 describe the whole
  clip and share one sample; any other caption describes frames int(start·20):int(end·20) of the clip and
  is a sample of its own (HumanML3D's loader).
- A clip is kept when HumanML3D's loader keeps it. That loader bounds its feature vectors, one frame
  shorter than the poses (they hold velocities), to [40, 200); on pose frames that is [41, 200], the
  default min_frames and max_frames. A row whose whole clip is out of bounds is dropped with its
  sub-range captions, as there. HumanAct12 rows are excluded: the paper drops them (no SMPL shape).
- HumanML3D doubles the data with mirrored copies ("M" + name, texts with left/right swapped). With
  `mirror=True` (the default) each row also yields its mirror, made by mirroring the SMPL parameters.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from odoriko_core.body.shape import NUM_BETAS, Shape
from odoriko_core.data.resample import TimeGrid
from odoriko_core.data.sample import (
    SKIPPABLE_ERRORS,
    DatasetFileError,
    DatasetLoader,
    DatasetSample,
    load_npz,
    parse_gender,
    require_array,
    require_scalar,
)
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.skeleton import LEFT_RIGHT_PAIRS, NUM_BODY_JOINTS

INDEX_COLUMNS = ("source_path", "start_frame", "end_frame", "new_name")
POSE_DATA_PREFIX = "pose_data/"
HUMANML3D_FPS = 20

# raw_pose_processing drops these leading seconds (data[3*fps:] etc., counted in 20-fps frames) before
# slicing [start_frame:end_frame]; the index's frame numbers only line up with the trim applied.
_TRIM_FRAMES = {
    "Eyes_Japan_Dataset": 3 * HUMANML3D_FPS,
    "MPI_HDM05": 3 * HUMANML3D_FPS,
    "TotalCapture": 1 * HUMANML3D_FPS,
    "MPI_Limits": 1 * HUMANML3D_FPS,
    "Transitions_mocap": int(0.5 * HUMANML3D_FPS),
}

# HumanML3D asks for AMASS's folders under these names; current AMASS downloads unpack some of them under
# the name on the right, which is tried when the HumanML3D name is absent.
_AMASS_DOWNLOAD_NAMES = {
    "BioMotionLab_NTroje": "BMLrub",
    "DFaust_67": "DFaust",
    "MPI_HDM05": "HDM05",
    "MPI_Limits": "PosePrior",
    "MPI_mosh": "Mosh",
    "SSM_synced": "SSM",
    "TCD_handMocap": "TCDHands",
    "Transitions_mocap": "Transitions",
}

_POSE_COLUMNS = (156, 72)  # SMPL+H (AMASS's release) or SMPL: root, 21 body joints, then hands


def _mirror_permutation() -> list[int]:
    order = list(range(NUM_BODY_JOINTS))
    for left, right in LEFT_RIGHT_PAIRS:
        if right <= NUM_BODY_JOINTS:
            order[left - 1], order[right - 1] = right - 1, left - 1
    return order


_MIRROR_ORDER = _mirror_permutation()
_MIRROR_ROTATION = np.array([1.0, -1.0, -1.0])


def mirror_clip(clip: MotionClip) -> MotionClip:
    """The clip reflected through the world's x = 0 plane, with left and right swapped.

    Reflecting by M = diag(−1, 1, 1) in the world and in every joint frame turns each rotation R into
    M·R·M, which for axis-angle negates the y and z components; left and right joints trade places.
    The pelvis goes to M·pelvis up to 2·J0ₓ(β), the rest pelvis's (millimetre) x offset, as transl
    cannot be mirrored exactly without the body model. β is kept: SMPL's shape space is nearly symmetric.
    """
    return MotionClip(
        global_orient=clip.global_orient * _MIRROR_ROTATION,
        body_pose=clip.body_pose[:, _MIRROR_ORDER] * _MIRROR_ROTATION,
        transl=clip.transl * np.array([-1.0, 1.0, 1.0]),
        shape=clip.shape,
        fps=clip.fps,
        metadata=clip.metadata,
    )


@dataclass(frozen=True)
class _AmassFile:
    path: Path
    poses: np.ndarray  # (T, 22, 3): root and body joints
    trans: np.ndarray  # (T, 3)
    fps: float
    shape: Shape


@dataclass(frozen=True)
class _IndexRow:
    number: int  # line in index.csv
    source_path: str
    start: int
    end: int
    name: str


def read_amass_file(path: Path) -> _AmassFile:
    """One AMASS .npz, validated (SMPL+H or SMPL poses, trans, betas, gender, mocap_framerate)."""
    data = load_npz(path, ("poses", "trans", "betas", "gender", "mocap_framerate"))
    poses = require_array(data, "poses", (None, None), path=path)
    if poses.shape[1] not in _POSE_COLUMNS or poses.shape[0] < 1:
        raise DatasetFileError(f"{path}: 'poses' must be (T, 156) SMPL+H or (T, 72) SMPL, got {poses.shape}")
    trans = require_array(data, "trans", (poses.shape[0], 3), path=path)
    betas = require_array(data, "betas", (None,), path=path)
    if betas.shape[0] < NUM_BETAS:
        raise DatasetFileError(f"{path}: 'betas' has {betas.shape[0]} values, need >= {NUM_BETAS}")
    if "gender" not in data:
        raise DatasetFileError(f"{path}: missing 'gender'")
    gender = parse_gender(data["gender"], path=path)
    fps = require_scalar(data, "mocap_framerate", path=path, low=HUMANML3D_FPS, high=1000.0)
    body = poses[:, : 3 * (NUM_BODY_JOINTS + 1)].reshape(-1, NUM_BODY_JOINTS + 1, 3)
    return _AmassFile(path=path, poses=body, trans=trans, fps=fps, shape=Shape(gender=gender, betas=betas[:NUM_BETAS]))


class Caption(NamedTuple):
    """One line of a HumanML3D text file; `tokens` are its spaCy "word/POS" tags (what Guo et al.'s text
    evaluator reads)."""

    text: str
    tokens: list[str]
    start: float
    end: float


def read_captions(path: Path) -> list[Caption]:
    """Every caption of a HumanML3D text file; NaN times read as 0, as HumanML3D does."""
    captions = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.strip().split("#")
        try:
            if len(fields) < 4 or not fields[0].strip():
                raise ValueError("too few fields or an empty caption")
            start, end = (0.0 if math.isnan(value) else value for value in map(float, fields[2:4]))
            if start < 0 or end < 0:
                raise ValueError("negative time")
        except ValueError as error:
            raise DatasetFileError(
                f"{path}:{number}: expected 'caption#tokens#start#end', got {line!r} ({error})"
            ) from error
        captions.append(Caption(fields[0].strip(), fields[1].split(), start, end))
    if not captions:
        raise DatasetFileError(f"{path}: no captions")
    return captions


class AmassHumanML3D(DatasetLoader):
    """Text-to-motion samples: AMASS SMPL+H motions cut and captioned as HumanML3D cuts them.

    `root` is the AMASS folder (its datasets as subfolders); `humanml3d` is HumanML3D's dataset folder
    (texts/, train.txt, ...). index.csv is read from `index_csv`, else `humanml3d`, else its parent (the
    HumanML3D repository keeps it at its top level). `split` ("train", "val", "test", "train_val", "all")
    keeps the names HumanML3D lists in <split>.txt.
    """

    name = "amass"

    def __init__(
        self,
        root: Path,
        *,
        humanml3d: Path,
        index_csv: Path | None = None,
        split: str | None = None,
        mirror: bool = True,
        min_frames: int = 41,
        max_frames: int | None = 200,
    ) -> None:
        super().__init__()
        self.root, self.humanml3d = Path(root), Path(humanml3d)
        for folder, what in ((self.root, "AMASS"), (self.humanml3d / "texts", "HumanML3D texts")):
            if not folder.is_dir():
                raise FileNotFoundError(f"{what} folder not found: {folder}")
        candidates = (
            [Path(index_csv)] if index_csv else [self.humanml3d / "index.csv", self.humanml3d.parent / "index.csv"]
        )
        found = [path for path in candidates if path.is_file()]
        if not found:
            raise FileNotFoundError(f"HumanML3D index.csv not found (looked for {', '.join(map(str, candidates))})")
        self.index_csv = found[0]
        self.split_names: set[str] | None = None
        if split is not None:
            split_file = self.humanml3d / f"{split}.txt"
            if not split_file.is_file():
                raise FileNotFoundError(f"HumanML3D split file not found: {split_file}")
            self.split_names = {line.strip() for line in split_file.read_text().splitlines() if line.strip()}
        self.mirror, self.min_frames, self.max_frames = mirror, min_frames, max_frames

    def _samples(self) -> Iterator[DatasetSample]:
        rows_by_file: dict[str, list[_IndexRow]] = {}
        for row in self._read_index():
            if "humanact12" in row.source_path.lower():
                self._exclude(Path(row.source_path), f"{row.name}: HumanAct12 has no SMPL shape (the paper drops it)")
                continue
            rows_by_file.setdefault(row.source_path, []).append(row)
        for source_path, rows in rows_by_file.items():
            try:
                candidates = self._candidates(source_path)
            except DatasetFileError as error:
                self._skip(self.index_csv, error)
                continue
            path = next((candidate for candidate in candidates if candidate.is_file()), None)
            if path is None:
                self._skip(candidates[0], f"AMASS file not found (looked for {' and '.join(map(str, candidates))})")
                continue
            try:
                amass = read_amass_file(path)
            except SKIPPABLE_ERRORS as error:
                self._skip(path, error)
                continue
            if amass.fps < HUMANML3D_FPS:  # HumanML3D keeps every int(fps / 20)-th frame: none below 20 fps
                self._skip(path, DatasetFileError(f"{amass.fps:g} fps, below HumanML3D's {HUMANML3D_FPS:g}"))
                continue
            for row in rows:
                yield from self._row_samples(amass, row)

    def _read_index(self) -> Iterator[_IndexRow]:
        with self.index_csv.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if reader.fieldnames is None or not set(INDEX_COLUMNS) <= set(reader.fieldnames):
                raise DatasetFileError(f"{self.index_csv}: expected columns {', '.join(INDEX_COLUMNS)}")
            for number, record in enumerate(reader, start=2):
                try:
                    start, end = int(record["start_frame"]), int(record["end_frame"])
                except (TypeError, ValueError):
                    self._skip(self.index_csv, f"line {number}: start_frame/end_frame are not integers: {record}")
                    continue
                name = (record["new_name"] or "").strip().removesuffix(".npy")
                yield _IndexRow(number, (record["source_path"] or "").strip(), start, end, name)

    def _candidates(self, source_path: str) -> list[Path]:
        """`./pose_data/KIT/3/x_poses.npy` → `<root>/KIT/3/x_poses.npz`, then under the dataset's download name."""
        relative = source_path.removeprefix("./")
        if not relative.startswith(POSE_DATA_PREFIX):
            raise DatasetFileError(f"source path {source_path!r} is not under ./{POSE_DATA_PREFIX}")
        parts = Path(relative.removeprefix(POSE_DATA_PREFIX)).with_suffix(".npz").parts
        candidates = [self.root.joinpath(*parts)]
        if parts[0] in _AMASS_DOWNLOAD_NAMES:
            candidates.append(self.root.joinpath(_AMASS_DOWNLOAD_NAMES[parts[0]], *parts[1:]))
        return candidates

    def _row_samples(self, amass: _AmassFile, row: _IndexRow) -> Iterator[DatasetSample]:
        dataset = Path(row.source_path.removeprefix("./").removeprefix(POSE_DATA_PREFIX)).parts[0]
        trim = _TRIM_FRAMES.get(dataset, 0)
        stride = int(amass.fps / HUMANML3D_FPS)
        available = (amass.poses.shape[0] - 1) // stride + 1 - trim  # HumanML3D frames after the trim
        length = min(row.end, available) - row.start
        if row.start < 0 or length <= 0:
            self._skip(
                amass.path,
                f"index.csv line {row.number} ({row.name}): frames [{row.start}, {row.end}) "
                f"are outside the file's {max(available, 0)} HumanML3D frames",
            )
            return
        if not self._length_ok(length):  # HumanML3D drops the whole entry, sub-range captions included
            self._exclude(amass.path, f"{row.name}: {length} frames outside [{self.min_frames}, {self.max_frames}]")
            return
        variants = [(row.name, False)] + ([("M" + row.name, True)] if self.mirror else [])
        for name, mirrored in variants:
            if self.split_names is not None and name not in self.split_names:
                continue
            text_path = self.humanml3d / "texts" / f"{name}.txt"
            try:
                captions = read_captions(text_path)
            except SKIPPABLE_ERRORS as error:
                self._skip(text_path, error)
                continue
            whole = [caption.text for caption in captions if caption.start == caption.end == 0.0]
            segments = [(whole, 0, length)] if whole else []
            for caption, _, start, end in captions:
                if not start == end == 0.0:
                    first, stop = min(int(start * HUMANML3D_FPS), length), min(int(end * HUMANML3D_FPS), length)
                    if self._length_ok(stop - first):
                        segments.append(([caption], first, stop))
                    else:
                        self._exclude(text_path, f"{caption!r} [{first}:{stop}]: {stop - first} frames out of bounds")
            for texts, first, stop in segments:
                yield self._sample(amass, row, trim, stride, name, mirrored, texts, first, stop)

    def _length_ok(self, frames: int) -> bool:
        return frames >= self.min_frames and (self.max_frames is None or frames <= self.max_frames)

    def _sample(
        self,
        amass: _AmassFile,
        row: _IndexRow,
        trim: int,
        stride: int,
        name: str,
        mirrored: bool,
        captions: list[str],
        first: int,
        stop: int,
    ) -> DatasetSample:
        def source_time(frame: int) -> float:
            return (trim + row.start + frame) * stride / amass.fps

        grid = TimeGrid.between(
            num_frames=amass.poses.shape[0], source_fps=amass.fps, start_s=source_time(first), stop_s=source_time(stop)
        )
        rotations = grid.axis_angle(amass.poses)
        clip = MotionClip(
            global_orient=rotations[:, 0],
            body_pose=rotations[:, 1:],
            transl=grid.linear(amass.trans),
            shape=amass.shape,
            fps=MOTION_FPS,
            metadata={"dataset": self.name, "name": name, "source_fps": f"{amass.fps:g}", "mirrored": str(mirrored)},
        )
        begin, end = grid.source_range()
        return DatasetSample(
            clip=mirror_clip(clip) if mirrored else clip,
            task="t2m",
            source=f"{amass.path}[{begin}:{end}]",
            shape_known=amass.shape.gender != "neutral",
            captions=captions,
        )
