"""A clip at another frame rate: rotations interpolated on the sphere (slerp, joint by joint), the root's
translation linearly, so that an export at an editor's 24, 30 or 60 fps plays at the clip's own speed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from odoriko_core.motion.clip import MotionClip, check_fps


def resample(clip: MotionClip, fps: float) -> MotionClip:
    """`clip` at `fps`, as long (frames × interval, to the nearest frame), each frame read at its time from
    the two original frames around it; past the last original frame's time the last pose holds."""
    fps = check_fps("fps", fps)
    if clip.num_frames < 2 or fps == clip.fps:
        return replace(clip, fps=fps)
    source = np.arange(clip.num_frames) / clip.fps
    target = np.minimum(np.arange(max(round(clip.duration * fps), 1)) / fps, source[-1])
    poses = np.concatenate([clip.global_orient[:, None], clip.body_pose], axis=1)  # (T, 22, 3)
    resampled = np.stack(
        [Slerp(source, Rotation.from_rotvec(poses[:, joint]))(target).as_rotvec() for joint in range(poses.shape[1])],
        axis=1,
    )
    transl = np.stack([np.interp(target, source, clip.transl[:, axis]) for axis in range(3)], axis=1)
    return replace(clip, global_orient=resampled[:, 0], body_pose=resampled[:, 1:], transl=transl, fps=fps)
