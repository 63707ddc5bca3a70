"""From a segment's joint rotations to a placed, grounded clip: the passes that make the body stand.

1. Heading: integrate the heading rate; the root orientation is heading · SMPL-rest-to-world · pelvis.
2. Foot flattening: where a segment asks for it, the ankle turns the foot flat on the floor (keeping its
   yaw) and the toes straighten — the closed-chain correction a planted foot needs.
3. Head stabilisation: neck and head counter-rotate towards a level gaze along the heading.
4. Root: the pelvis height puts the feet the segment plants on the floor (leg geometry gives the bob
   of walking); its ground-plane motion keeps the sole vertices that touch the floor where they are
   (the stance foot is planted, so the pelvis moves over it). In flight the pelvis follows a ballistic
   arc, z = z₀ + (z₁ − z₀)·τ/D + g·τ·(D − τ)/2, and keeps its take-off velocity.
5. Planting: leg IK removes what the shared root cannot — in double support each planted foot is held
   exactly where it landed and on the floor; a lifted foot's correction fades out during its swing.
6. Canonical placement: first frame at the origin facing +y, lowest sole vertex of the clip at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from odoriko_core.data.corpus.anatomy import J, axis_rotation
from odoriko_core.data.corpus.blend import slerp, yaw_of
from odoriko_core.data.corpus.ik import solve_limb
from odoriko_core.data.corpus.rig import REST_TO_WORLD, Pose, Rig
from odoriko_core.data.corpus.segment import Segment

GRAVITY = 9.81
_CONTACT_SCALE = 0.005  # m: sole vertices this far above the floor count e⁻¹ as much as touching ones
_GAZE_PITCH = np.radians(6.0)  # the stabilised head looks slightly down, at the floor a few metres ahead
_RELEASE_FRAMES = 6  # a lifted foot's pinning offset fades out over this many frames
_PLANT_TOLERANCE = 5e-4  # m: smaller corrections are left alone
_PLANT_REACH = 0.06  # m: the largest correction the planting IK makes
_FEET = ((J["left_knee"], J["left_ankle"], J["left_foot"]), (J["right_knee"], J["right_ankle"], J["right_foot"]))


@dataclass(frozen=True)
class SolvedMotion:
    global_orient: np.ndarray  # (T, 3) axis-angle
    body_pose: np.ndarray  # (T, 21, 3)
    transl: np.ndarray  # (T, 3) SMPL translation (pelvis − rest pelvis)
    pose: Pose  # world joints and rotations
    sole: np.ndarray  # (T, K, 3) world sole vertices


def _flatten_feet(local: np.ndarray, weights: np.ndarray, rig: Rig) -> np.ndarray:
    if not np.any(weights > 0):
        return local
    rotations = rig.forward(local, np.zeros((local.shape[0], 3))).rotations
    local = local.copy()
    for side, (knee, ankle, toe) in enumerate(_FEET):
        weight = weights[:, side]
        flat = np.einsum("tij,jk->tik", axis_rotation("z", yaw_of(rotations[:, ankle])), REST_TO_WORLD)
        target = slerp(rotations[:, ankle], flat, weight)
        local[:, ankle] = np.einsum("tji,tjk->tik", rotations[:, knee], target)
        local[:, toe] = slerp(local[:, toe], np.broadcast_to(np.eye(3), local[:, toe].shape), weight)
    return local


def _stabilise_head(local: np.ndarray, heading: np.ndarray, weight: np.ndarray, rig: Rig) -> np.ndarray:
    rotations = rig.forward(local, np.zeros((local.shape[0], 3))).rotations
    neck, head, chest = J["neck"], J["head"], J["spine3"]
    target = axis_rotation("z", heading) @ REST_TO_WORLD @ axis_rotation("x", _GAZE_PITCH)
    correction = np.einsum("tij,tkj->tik", target, rotations[:, head])
    identity = np.broadcast_to(np.eye(3), correction.shape)
    applied = slerp(identity, correction, weight)
    half = slerp(identity, applied, 0.5)
    neck_world = half @ rotations[:, neck]
    local = local.copy()
    local[:, neck] = np.einsum("tji,tjk->tik", rotations[:, chest], neck_world)
    local[:, head] = np.einsum("tji,tjk->tik", neck_world, applied @ rotations[:, head])
    return local


def _foot_lowest(relative_z: np.ndarray, sides: np.ndarray) -> np.ndarray:
    """(T, 2) lowest sole vertex of each foot (left, right)."""
    return np.stack([relative_z[:, sides == k].min(axis=1) for k in (0, 1)], axis=1)


def _pelvis_height(relative_z: np.ndarray, sides: np.ndarray, segment: Segment, fps: float) -> np.ndarray:
    """Pelvis height: the highest planted foot touches the floor (the plant pass brings the others down
    to it); with no foot planted, the lowest foot does; flight frames follow the ballistic arc."""
    lowest = _foot_lowest(relative_z, sides)
    planted = np.where(segment.contact, lowest, -np.inf).max(axis=1)
    supported = -np.where(segment.contact.any(axis=1), planted, lowest.min(axis=1))
    smooth = supported.copy()
    smooth[1:-1] = 0.25 * supported[:-2] + 0.5 * supported[1:-1] + 0.25 * supported[2:]
    grounded = ~segment.flight
    grounded[1:-1] &= ~(segment.flight[:-2] | segment.flight[2:])
    height = np.where(grounded, smooth, supported)
    floor_limit = -lowest.min(axis=1)  # no vertex below the floor
    frames = len(height)
    t = 0
    while t < frames:
        if not segment.flight[t]:
            t += 1
            continue
        end = t
        while end < frames and segment.flight[end]:
            end += 1
        before, after = t - 1, min(end, frames - 1)
        duration = (after - before) / fps
        tau = (np.arange(t, end) - before) / fps
        arc = height[before] + (height[after] - height[before]) * tau / duration
        height[t:end] = np.maximum(arc + 0.5 * GRAVITY * tau * (duration - tau), floor_limit[t:end])
        t = end
    return height


def _touch_weights(z: np.ndarray) -> np.ndarray:
    """Per-vertex weights of floor contact from heights above the floor (…, K)."""
    return np.exp(-np.clip(z, 0.0, None) / _CONTACT_SCALE)


def _pelvis_planar(
    relative: np.ndarray, height: np.ndarray, sides: np.ndarray, segment: Segment, heading: np.ndarray
) -> np.ndarray:
    frames = relative.shape[0]
    touch = _touch_weights(relative[..., 2] + height[:, None])
    planted = segment.contact[:, sides]  # (T, K): the vertex's foot is meant to be down
    steps = np.zeros((frames - 1, 2))
    momentum = np.zeros(2)
    recent: list[np.ndarray] = []
    for t in range(frames - 1):
        in_flight = segment.flight[t] or segment.flight[t + 1]
        weight = np.sqrt(touch[t] * touch[t + 1]) * (planted[t] & planted[t + 1])
        if in_flight or weight.sum() < 1e-3:
            hint = segment.flight_velocity[t]
            if np.all(np.isfinite(hint)):
                cos, sin = np.cos(heading[t]), np.sin(heading[t])
                steps[t] = (cos * hint[0] - sin * hint[1], sin * hint[0] + cos * hint[1])
            else:
                steps[t] = momentum
            continue
        weight = weight / weight.sum()
        steps[t] = -np.einsum("k,kc->c", weight, relative[t + 1, :, :2] - relative[t, :, :2])
        recent = (recent + [steps[t]])[-3:]
        momentum = np.mean(recent, axis=0)
    return np.concatenate((np.zeros((1, 2)), np.cumsum(steps, axis=0)), axis=0)


def _foot_offsets(sole: np.ndarray, sides: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """(T, 2, 3) translations that pin each planted foot: the floor-touching part of its sole does not
    slide and its lowest vertex sits on the floor; between plants the offset eases back to zero and
    only lifts a foot that would dip below the floor."""
    frames = sole.shape[0]
    offsets = np.zeros((frames, 2, 3))
    for k in (0, 1):
        vertices = sole[:, sides == k]
        lowest = vertices[..., 2].min(axis=1)
        touch = _touch_weights(vertices[..., 2] - lowest[:, None])
        touch /= touch.sum(axis=1, keepdims=True)
        down = contact[:, k]
        drift = np.zeros(2)
        lift_frame, lift_drift = -1, np.zeros(2)
        for t in range(frames):
            if down[t]:
                if t > 0 and down[t - 1]:
                    drift = drift - touch[t - 1] @ (vertices[t, :, :2] - vertices[t - 1, :, :2])
                offsets[t, k, :2] = drift
                offsets[t, k, 2] = -lowest[t]
                lift_frame = -1
                continue
            if lift_frame < 0:
                lift_frame, lift_drift = t, drift
            ease = min(_RELEASE_FRAMES, max(1, int(np.sum(~down[t:]))))
            fade = 1.0 - _smooth((t - lift_frame + 1) / ease)
            drift = lift_drift * fade
            offsets[t, k, :2] = drift
            offsets[t, k, 2] = max(0.0, -lowest[t])
    return offsets


def _smooth(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _plant_feet(local: np.ndarray, pelvis: np.ndarray, segment: Segment, rig: Rig) -> np.ndarray:
    """Leg IK towards the pinned foot positions, keeping each foot's world orientation."""
    pose = rig.forward(local, pelvis)
    sole = rig.skin(pose, rig.sole)
    offsets = _foot_offsets(sole, rig.sole_side, segment.contact)
    for k, (side, (knee, ankle, _)) in enumerate(zip(("left", "right"), _FEET, strict=True)):
        # A foot the angles put far from its plant is left alone: bending the leg that far would
        # distort it more than the slide it removes.
        offsets[:, k] *= np.minimum(1.0, _PLANT_REACH / np.maximum(np.linalg.norm(offsets[:, k], axis=1), 1e-9))[
            :, None
        ]
        needed = np.linalg.norm(offsets[:, k], axis=1) > _PLANT_TOLERANCE
        if not needed.any():
            continue
        hip = rig.parents[knee]
        positions = pose.positions
        # The knee points where the thigh's rest forward axis points (positions would mislead: the rest
        # skeleton's knee sits medial of the hip-ankle line).
        pole = np.einsum("tij,j->ti", pose.rotations[:, hip], np.array([0.0, 0.0, 1.0]))
        solved = solve_limb(
            rig, local, pelvis, side=side, limb="leg", target=positions[:, ankle] + offsets[:, k], pole=pole
        )
        after = rig.forward(solved, pelvis)
        solved[:, ankle] = np.einsum("tji,tjk->tik", after.rotations[:, knee], pose.rotations[:, ankle])
        local = np.where(needed[:, None, None, None], solved, local)
    return local


def solve(segment: Segment, rig: Rig, *, fps: float) -> SolvedMotion:
    frames = segment.num_frames
    heading = np.concatenate(([0.0], np.cumsum(segment.heading_rate[:-1])))
    local = segment.local.copy()
    local[:, 0] = axis_rotation("z", heading) @ REST_TO_WORLD @ segment.local[:, 0]
    local = _flatten_feet(local, segment.flat_feet, rig)
    local = _stabilise_head(local, heading, segment.gaze, rig)

    # Canonical facing: turn the whole clip so the first frame's root heading is exactly 0.
    start_yaw = float(yaw_of(local[0, 0]))
    local[:, 0] = axis_rotation("z", np.full(frames, -start_yaw)) @ local[:, 0]
    heading = heading - start_yaw

    relative_pose = rig.forward(local, np.zeros((frames, 3)))
    relative_sole = rig.skin(relative_pose, rig.sole)
    sides = rig.sole_side
    height = _pelvis_height(relative_sole[..., 2], sides, segment, fps)
    planar = _pelvis_planar(relative_sole, height, sides, segment, heading)
    pelvis = np.concatenate((planar - planar[0], height[:, None]), axis=1)
    local = _plant_feet(local, pelvis, segment, rig)
    final = rig.forward(local, pelvis)
    sole = rig.skin(final, rig.sole)
    floor = sole[..., 2].min()
    pelvis[:, 2] -= floor
    sole[..., 2] -= floor

    pose = Pose(rotations=final.rotations, positions=final.positions - np.array([0.0, 0.0, floor]), local=final.local)
    rotvec = Rotation.from_matrix(local[:, :22].reshape(-1, 3, 3)).as_rotvec().reshape(frames, 22, 3)
    return SolvedMotion(
        global_orient=rotvec[:, 0],
        body_pose=rotvec[:, 1:],
        transl=pelvis - rig.rest_pelvis,
        pose=pose,
        sole=sole,
    )
