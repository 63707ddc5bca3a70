"""Skinning weights from per-part bone rules, smoothed and pruned."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.sparse

from odoriko_core.body.build.constants import CROTCH_DROP, LABEL_TEMPERATURE, NUM_JOINTS
from odoriko_core.body.build.dims import NEUTRAL_DIMS, Controls
from odoriko_core.body.build.joints import design_joints
from odoriko_core.body.build.mesh import SymmetricMesh, adjacency, ownership
from odoriko_core.body.build.parts import body_parts
from odoriko_core.body.build.primitives import ramp
from odoriko_core.skeleton import LEFT_RIGHT_PAIRS

LEG_BONES = {1: (1, 4, 7, 10), -1: (2, 5, 8, 11)}
ARM_BONES = {1: (13, 16, 18, 20, 22), -1: (14, 17, 19, 21, 23)}
SIDE_BONES = {1: LEG_BONES[1] + ARM_BONES[1], -1: LEG_BONES[-1] + ARM_BONES[-1]}
SWAP = np.arange(NUM_JOINTS)
for _left, _right in LEFT_RIGHT_PAIRS:
    SWAP[_left], SWAP[_right] = _right, _left


def thigh_fraction(p: np.ndarray, j: np.ndarray) -> np.ndarray:
    """How much a point belongs to a thigh rather than the pelvis: by height below the hip joints,
    fading to the pelvis towards the crotch midline so the crotch stretches over a few cm, not one
    edge (and neither thigh reaches the midline)."""
    below_hip = ramp(j[1, 1] - p[:, 1], -0.03, 0.10)
    medial = 1.0 - ramp(np.abs(p[:, 0]), 0.0, 0.05)
    near_crotch = 1.0 - ramp(j[1, 1] - CROTCH_DROP - p[:, 1], 0.025, 0.085)
    return below_hip * (1.0 - medial * near_crotch)


def leg_rule(p: np.ndarray, j: np.ndarray, side: int) -> np.ndarray:
    """Pelvis -> thigh -> shin -> foot -> toes, by horizontal planes at hip, knee and ankle and a
    vertical plane at the ball of the foot."""
    hip, knee, ankle, foot = LEG_BONES[side]
    below_hip = thigh_fraction(p, j)
    below_knee = ramp(j[knee, 1] - p[:, 1], -0.045, 0.045)
    below_ankle = ramp(j[ankle, 1] - p[:, 1], -0.02, 0.03)
    past_ball = ramp(p[:, 2] - j[foot, 2], -0.02, 0.02)
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 0] = 1.0 - below_hip
    w[:, hip] = below_hip * (1.0 - below_knee)
    w[:, knee] = below_hip * below_knee * (1.0 - below_ankle)
    w[:, ankle] = below_hip * below_knee * below_ankle * (1.0 - past_ball)
    w[:, foot] = below_hip * below_knee * below_ankle * past_ball
    return w


def arm_rule(p: np.ndarray, j: np.ndarray, side: int, fingers: bool = True) -> np.ndarray:
    """Collar -> upper arm -> forearm -> hand -> fingers, by planes across the arm (x) at each joint.
    The thumb (`fingers=False`) stays with the wrist."""
    collar, shoulder, elbow, wrist, hand = ARM_BONES[side]
    x = side * p[:, 0]
    past_shoulder = ramp(x - side * j[shoulder, 0], -0.05, 0.025)
    past_elbow = ramp(x - side * j[elbow, 0], -0.035, 0.035)
    past_wrist = ramp(x - side * j[wrist, 0], -0.02, 0.02)
    past_hand = ramp(x - side * j[hand, 0], -0.012, 0.02) if fingers else np.zeros(len(p))
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, collar] = 1.0 - past_shoulder
    w[:, shoulder] = past_shoulder * (1.0 - past_elbow)
    w[:, elbow] = past_shoulder * past_elbow * (1.0 - past_wrist)
    w[:, wrist] = past_shoulder * past_elbow * past_wrist * (1.0 - past_hand)
    w[:, hand] = past_shoulder * past_elbow * past_wrist * past_hand
    return w


def _move(w: np.ndarray, source: int, target: np.ndarray, fraction: np.ndarray) -> None:
    """Hand a fraction of one bone's weight to a per-vertex target bone (in place)."""
    moved = fraction * w[:, source]
    w[:, source] -= moved
    np.add.at(w, (np.arange(len(w)), target), moved)


def trunk_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """Pelvis and spine by height; collars on the upper sides, shoulders on top of the shoulder, the
    hip bones on the buttocks (never on the crotch midline)."""
    y, ax = p[:, 1], np.abs(p[:, 0])
    left = p[:, 0] >= 0.0
    up = [
        ramp(y - j[3, 1], -0.04, 0.04),  # pelvis -> spine1
        ramp(y - j[6, 1], -0.035, 0.035),  # spine1 -> spine2
        ramp(y - j[9, 1], -0.03, 0.04),  # spine2 -> spine3
        ramp(y - j[12, 1], -0.03, 0.015),  # spine3 -> neck
    ]
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 0] = 1.0 - up[0]
    w[:, 3] = up[0] * (1.0 - up[1])
    w[:, 6] = up[0] * up[1] * (1.0 - up[2])
    w[:, 9] = up[0] * up[1] * up[2] * (1.0 - up[3])
    w[:, 12] = up[0] * up[1] * up[2] * up[3]
    collar = ramp(ax, 0.045, 0.10) * ramp(y - j[9, 1], 0.04, 0.11)
    _move(w, 9, np.where(left, 13, 14), collar)
    _move(w, 12, np.where(left, 13, 14), collar)
    for bone_side, collar_bone, shoulder_bone in ((True, 13, 16), (False, 14, 17)):
        mask = left == bone_side
        lateral = ramp(ax - abs(j[shoulder_bone, 0]), -0.05, 0.025)
        onto = lateral * ramp(y - (j[shoulder_bone, 1] - 0.10), 0.0, 0.06)
        _move(w, collar_bone, np.full(len(p), shoulder_bone), onto * mask)
    _move(w, 0, np.where(left, 1, 2), thigh_fraction(p, j))
    return w


def neck_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """The trunk's rule (spine3 -> neck), then neck -> head at the head joint."""
    w = trunk_rule(p, j)
    _move(w, 12, np.full(len(p), 15), ramp(p[:, 1] - j[15, 1], -0.03, 0.02))
    return w


def head_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """Everything of the skull, face and ears is the head bone's."""
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 15] = 1.0
    return w


RULES: dict[str, Callable[[np.ndarray, np.ndarray, int], np.ndarray]] = {
    "leg": leg_rule,
    "arm": arm_rule,
    "thumb": lambda p, j, side: arm_rule(p, j, side, fingers=False),
    "trunk": trunk_rule,
    "neck": neck_rule,
    "head": head_rule,
}


def prune_weights(w: np.ndarray, keep: int = 4, floor: float = 0.05) -> np.ndarray:
    """At most `keep` influences, each >= `floor` after renormalising.

    A soft shrink first (continuous), then repeated hard pruning; afterwards a weight above
    1 - floor can only be exactly 1, so such vertices move rigidly with their bone.
    """
    w = np.maximum(w, 0.0)
    order = np.argsort(-w, axis=1, kind="stable")
    w[np.arange(len(w))[:, None], order[:, keep:]] = 0.0
    w /= w.sum(axis=1, keepdims=True)
    w = np.maximum(w - 0.6 * floor, 0.0)
    w /= w.sum(axis=1, keepdims=True)
    while True:
        small = (w > 0.0) & (w < floor)
        if not small.any():
            return w
        w[small] = 0.0
        w /= w.sum(axis=1, keepdims=True)


def skinning_weights(mesh: SymmetricMesh, smoothing: int = 3) -> np.ndarray:
    """(V, 24) weights from the bone rules of the primitives owning each vertex, smoothed on the mesh,
    kept to their own side of the body, pruned and made exactly symmetric."""
    parts = body_parts(NEUTRAL_DIMS, Controls())
    joints = design_joints(NEUTRAL_DIMS, Controls())
    p = mesh.verts
    share = ownership(parts, p, LABEL_TEMPERATURE)
    w = np.zeros((len(p), NUM_JOINTS))
    groups: dict[tuple[str, int], np.ndarray] = {}
    for index, part in enumerate(parts):
        key = (part.rule, part.side)
        groups[key] = groups.get(key, 0.0) + share[:, index]
    for (rule, side), fraction in groups.items():
        w += fraction[:, None] * RULES[rule](p, joints, side)
    a = adjacency(mesh.faces, len(p))
    mean = scipy.sparse.diags(1.0 / np.asarray(a.sum(axis=1)).ravel()) @ a
    for _ in range(smoothing):
        w = 0.5 * w + 0.5 * (mean @ w)
    for side, bones in SIDE_BONES.items():
        wrong = -side * p[:, 0] >= 0.0  # the other side, and the midline for both
        w[np.ix_(wrong, bones)] = 0.0
    w = prune_weights(w)
    half = w[mesh.half]
    return mesh.complete(half, lambda right: right[:, SWAP])
