"""AIST++ dances with their music: music-to-dance data that also carries the dancer's gender (Sec. 4.1).

A motion pickle (`motions/<sequence>.pkl`) holds smpl_poses (T, 72), smpl_trans (T, 3), smpl_scaling (1,)
and smpl_loss, at 60 fps in a y-up world. AIST++ fitted SMPL's male model with β = 0 and one global scale
(its run_estimate_smpl.py), so dividing the translation by smpl_scaling gives the motion of an unscaled
β = 0 body, as the AIST++ API and EDGE do; the loader does that, rotates the world to z-up
(`Y_UP_TO_Z_UP`) and resamples to 20 fps.

The sequence name gBR_sBM_cAll_d04_mBR0_ch01 reads genre, situation, camera, dancer d04, music mBR0 and
choreography; the music is `<music_dir>/mBR0.wav`. AIST++ publishes no body shape and no gender. The
paper supervises shape on AIST++ through the dancers' gender, so a dancer listed in `dancer_genders` gets
Shape(gender, β = 0) with shape_known=True (β = 0 being the body the motion was fitted with, though with
the male model); an unlisted dancer gets the placeholder token (shape_known=False).
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from odoriko_core.body.shape import Shape
from odoriko_core.data.resample import TimeGrid, y_up_to_z_up
from odoriko_core.data.safe_pickle import load_pickle
from odoriko_core.data.sample import (
    DatasetFileError,
    DatasetLoader,
    DatasetSample,
    music_duration,
    parse_gender,
    require_array,
    require_mapping,
    require_scalar,
)
from odoriko_core.io import read_json
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.skeleton import NUM_BODY_JOINTS

AISTPP_FPS = 60.0
SPLITS = ("train", "val", "test")
SEQUENCE_NAME = re.compile(
    r"^(?P<genre>g[A-Za-z]+)_(?P<situation>s[A-Za-z]+)_(?P<camera>c\w+?)_(?P<dancer>d\d+)_(?P<music>m\w+?)_(?P<choreo>ch\d+)$"
)


def read_dancer_genders(source: Mapping[str, str] | Path) -> dict[str, str]:
    """{"d04": "female", ...} from a mapping or a JSON file holding one."""
    if isinstance(source, Mapping):
        raw: object = dict(source)
    else:
        try:
            raw = read_json(Path(source))
        except (OSError, ValueError) as error:
            raise ValueError(f"{source}: not a readable JSON dancer → gender mapping ({error})") from error
    if not isinstance(raw, dict):
        raise ValueError(f"dancer genders must map dancer ids to genders, got {type(raw).__name__}")
    genders = {}
    for dancer, gender in raw.items():
        if not re.fullmatch(r"d\d+", str(dancer)):
            raise ValueError(f"dancer ids look like 'd04', got {dancer!r}")
        genders[str(dancer)] = parse_gender(gender, path=f"dancer {dancer}")
    return genders


class AistPP(DatasetLoader):
    """Music-to-dance samples from `aist_plusplus_final/` (motions/, splits/, ignore_list.txt).

    `music_dir` holds the AIST Dance DB music as <music id>.wav (default `<root>/wavs`, EDGE's layout).
    `split` keeps the sequences in splits/crossmodal_<split>.txt; the ignore list (AIST++'s sequences with
    bad fits, at the root or in splits/) is always excluded. A clip longer than its music is cut to it.
    """

    name = "aistpp"

    def __init__(
        self,
        root: Path,
        *,
        music_dir: Path | None = None,
        dancer_genders: Mapping[str, str] | Path | None = None,
        split: str | None = None,
        min_frames: int = 2,
    ) -> None:
        super().__init__()
        self.root = Path(root)
        self.motion_dir = self.root / "motions"
        if not self.motion_dir.is_dir():
            raise FileNotFoundError(f"AIST++ motions folder not found: {self.motion_dir}")
        self.music_dir = Path(music_dir) if music_dir is not None else self.root / "wavs"
        self.dancer_genders = read_dancer_genders(dancer_genders) if dancer_genders is not None else {}
        self.split_names: set[str] | None = None
        if split is not None:
            if split not in SPLITS:
                raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
            self.split_names = _read_names(self.root / "splits" / f"crossmodal_{split}.txt", required=True)
        self.ignored = _read_names(self.root / "ignore_list.txt") | _read_names(
            self.root / "splits" / "ignore_list.txt"
        )
        self.min_frames = min_frames

    def _samples(self) -> Iterator[DatasetSample]:
        for path in sorted(self.motion_dir.glob("*.pkl")):
            sequence = path.stem
            if self.split_names is not None and sequence not in self.split_names:
                continue
            if sequence in self.ignored:
                self._exclude(path, "in AIST++'s ignore list")
                continue
            sample = self._read_checked(path, self._read, min_frames=self.min_frames)
            if sample is not None:
                yield sample

    def _read(self, path: Path) -> DatasetSample:
        match = SEQUENCE_NAME.match(path.stem)
        if match is None:
            raise DatasetFileError(f"{path}: name is not an AIST++ sequence name like gBR_sBM_cAll_d04_mBR0_ch01")
        data = require_mapping(load_pickle(path), "an AIST++ motion pickle", path=path)
        layout = (None, 24, 3) if np.ndim(data.get("smpl_poses")) == 3 else (None, 72)
        poses = require_array(data, "smpl_poses", layout, path=path)
        frames = poses.shape[0]
        if frames < 1:
            raise DatasetFileError(f"{path}: 'smpl_poses' has no frames")
        poses = poses.reshape(frames, 24, 3)[:, : NUM_BODY_JOINTS + 1]
        trans = require_array(data, "smpl_trans", (frames, 3), path=path)
        scaling = require_scalar(data, "smpl_scaling", path=path, low=1e-3, high=1e3)
        music_path = self.music_dir / f"{match['music']}.wav"

        global_orient, transl = y_up_to_z_up(poses[:, 0], trans / scaling)
        grid = TimeGrid.between(num_frames=frames, source_fps=AISTPP_FPS, stop_s=music_duration(music_path))
        rotations = np.concatenate((global_orient[:, None], poses[:, 1:]), axis=1)
        rotations = grid.axis_angle(rotations)
        dancer = match["dancer"]
        gender = self.dancer_genders.get(dancer)
        clip = MotionClip(
            global_orient=rotations[:, 0],
            body_pose=rotations[:, 1:],
            transl=grid.linear(transl),
            shape=Shape(gender=gender) if gender else Shape(),
            fps=MOTION_FPS,
            metadata={
                "dataset": self.name,
                "name": path.stem,
                "dancer": dancer,
                "music": match["music"],
                "genre": match["genre"],
                "smpl_scaling": f"{scaling:g}",
                "source_fps": f"{AISTPP_FPS:g}",
            },
        )
        begin, end = grid.source_range()
        return DatasetSample(
            clip=clip,
            task="m2d",
            source=f"{path}[{begin}:{end}]",
            shape_known=gender in ("female", "male"),
            music_path=music_path,
            music_offset_s=0.0,
        )


def _read_names(path: Path, *, required: bool = False) -> set[str]:
    if not path.is_file():
        if required:
            raise FileNotFoundError(f"AIST++ split file not found: {path}")
        return set()
    return {line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()}
