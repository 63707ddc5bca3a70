"""The body's fixed numbers: file names, sizes, the landmark list and the meshing scales."""

from __future__ import annotations

import numpy as np

from odoriko_core.skeleton import SMPL_JOINT_NAMES

BODY_MODEL_ID = "odoriko-procedural-v1"
GENDER_FILES = {"male": "SMPL_MALE.npz", "female": "SMPL_FEMALE.npz", "neutral": "SMPL_NEUTRAL.npz"}
NUM_JOINTS = len(SMPL_JOINT_NAMES)
NUM_BETAS = 10
NUM_POSE_BASIS = (NUM_JOINTS - 1) * 9
ROOT_PARENT = 4294967295  # SMPL stores the root's parent as 2**32 - 1
LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "reye", "leye", "rear", "lear",
    "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
    "lthumb", "lindex", "lmiddle", "lring", "lpinky", "rthumb", "rindex", "rmiddle", "rring", "rpinky",
)  # fmt: skip

BLEND = 0.010  # smooth-union radius (m): the fillet where primitives meet
TUBE_BLEND = 0.003  # much tighter union of a limb's chained cones: no bulge where they join
DEFORM_TEMPERATURE = 0.010  # softness of the primitive ownership that carries vertices along
LABEL_TEMPERATURE = 0.006  # sharper ownership that picks a vertex's skinning rule
GRID_STEP = 0.0095  # marching-cubes voxel (m); the decimation then coarsens to each part's edge length
EDGE_SCALE = 1.22  # scales every part's target edge length: sets the vertex count (~8k)
MIRROR = np.array([-1.0, 1.0, 1.0])
CROTCH_DROP = 0.075  # the torso's bottom plane (the crotch) below the hip joints, before scaling
