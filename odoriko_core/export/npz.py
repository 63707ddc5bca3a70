"""AMASS-style `.npz`: the layout AMASS ships (SMPL+H G), readable by AMASS and HumanML3D tooling.

Keys: `poses` (T, 156) = 3 root + 63 body (SMPL joints 1..21) + 90 hand values, which AMASS fills with
finger poses and this export with zeros (SMPL's own two hand joints are at rest in every clip);
`trans` (T, 3); `betas` (16,), the ten β padded with zeros as AMASS stores them; `gender`;
`mocap_framerate`; `dmpls` (T, 8) zeros, since AMASS loaders read them. Odoriko adds `body_model` (which
body the βs refer to) and the condition metadata as two string arrays, `metadata_keys` and
`metadata_values`. Every array is numeric or `np.str_`, so the file loads with `allow_pickle=False`.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import BinaryIO

import numpy as np

from odoriko_core.body.shape import NUM_BETAS, Shape
from odoriko_core.io import read_npz
from odoriko_core.motion.clip import MotionClip
from odoriko_core.skeleton import NUM_BODY_JOINTS

AMASS_POSE_DIM = 156  # SMPL+H: 52 joints x 3
AMASS_NUM_BETAS = 16
AMASS_NUM_DMPLS = 8
_BODY_END = 3 + 3 * NUM_BODY_JOINTS  # root and body joints 1..21: the part shared by SMPL, SMPL+H and SMPL-X


def npz_bytes(clip: MotionClip, *, body_model_id: str) -> bytes:
    """The clip as an AMASS-style archive, in memory."""
    frames = clip.num_frames
    poses = np.zeros((frames, AMASS_POSE_DIM))
    poses[:, :3] = clip.global_orient
    poses[:, 3:_BODY_END] = clip.body_pose.reshape(frames, -1)
    betas = np.zeros(AMASS_NUM_BETAS)
    betas[:NUM_BETAS] = clip.shape.betas_array()
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        poses=poses,
        trans=clip.transl,
        betas=betas,
        gender=np.str_(clip.shape.gender),
        mocap_framerate=np.float64(clip.fps),
        dmpls=np.zeros((frames, AMASS_NUM_DMPLS)),
        body_model=np.str_(body_model_id),
        metadata_keys=np.array(list(clip.metadata.keys()), dtype=np.str_),
        metadata_values=np.array(list(clip.metadata.values()), dtype=np.str_),
    )
    return buffer.getvalue()


def _text(value: np.ndarray) -> str:
    """AMASS writes gender as a str or, in older files, as bytes."""
    item = value.item()
    return item.decode("utf-8") if isinstance(item, bytes) else str(item)


def _texts(members: dict[str, np.ndarray], key: str, name: str) -> list[str]:
    """A metadata array as strings: one row of text, or nothing."""
    value = members.get(key, np.zeros(0, dtype=np.str_))
    if value.ndim != 1 or (value.size and value.dtype.kind not in "US"):
        raise ValueError(f"{name}: {key} must be one row of text, got {value.dtype} values of shape {value.shape}")
    return [_text(item) for item in value]


# The members a clip is read from (AMASS files hold more, such as dmpls, which are never unpacked).
_MEMBERS = ("poses", "trans", "betas", "gender", "mocap_framerate", "mocap_frame_rate", "metadata_keys",
            "metadata_values")  # fmt: skip


def load_npz(path: Path | str | BinaryIO) -> MotionClip:
    """Read an archive written here, or an AMASS file (SMPL, SMPL+H or SMPL-X poses), into a `MotionClip`.

    `path` may also be an open binary file, such as an upload. Anything else (a .npy array, a text file, a
    member holding pickled objects, which is never loaded, a clip over `MAX_CLIP_FRAMES`) is a `ValueError`
    naming the file, refused before the members are unpacked.

    Only the first ten βs are kept (fewer are padded with zeros); AMASS's extra βs, hand and face poses
    have no place in a clip.
    """
    name = str(getattr(path, "name", path))
    members = read_npz(
        path if hasattr(path, "read") else Path(path), name=name, keys=_MEMBERS, frames=("poses", "trans")
    )  # type: ignore[arg-type]
    missing = {"poses", "trans", "betas", "gender"} - set(members)
    if missing:
        raise ValueError(f"{name}: not an AMASS-style archive, missing {', '.join(sorted(missing))}")
    poses = members["poses"]
    if poses.ndim != 2 or poses.shape[1] < _BODY_END:
        raise ValueError(f"{name}: poses must be (T, >= {_BODY_END}), got {poses.shape}")
    rate_keys = [key for key in ("mocap_framerate", "mocap_frame_rate") if key in members]
    if not rate_keys:
        raise ValueError(f"{name}: no mocap_framerate")
    betas = np.zeros(NUM_BETAS)
    stored_betas = members["betas"].reshape(-1)[:NUM_BETAS]
    betas[: stored_betas.size] = stored_betas
    keys, values = (_texts(members, key, name) for key in ("metadata_keys", "metadata_values"))
    if len(keys) != len(values):
        raise ValueError(f"{name}: {len(keys)} metadata keys but {len(values)} values")
    try:
        fps = float(members[rate_keys[0]])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: mocap_framerate is not one number") from error
    return MotionClip(
        global_orient=poses[:, :3],
        body_pose=poses[:, 3:_BODY_END].reshape(-1, NUM_BODY_JOINTS, 3),
        transl=members["trans"],
        shape=Shape(gender=_text(members["gender"]), betas=betas),
        fps=fps,
        metadata=dict(zip(keys, values, strict=True)),
    )
