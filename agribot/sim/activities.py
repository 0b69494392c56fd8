"""Procedural harvest, transition and loading postures (seed 000 §III-A classes).

Activity labels (:mod:`agribot.core.vocabulary`) are the classes the harvest/loading recogniser
reports; seed 000 Eq 15 maps them to the far (harvesting) or near (transition, loading) following distance.
Each function returns a :class:`Posture` for time ``t`` [s] within the activity; ``side``
is +1 when the crop is on the worker's left, -1 on the right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agribot.core.body import BodyDims, Posture
from agribot.core.vocabulary import ACTIVITY_LABELS, HARVEST_POSTURES, NEAR_ACTIVITIES

# The labels are the vocabulary's (agribot.core.vocabulary); re-exported here for existing imports.
__all__ = ["ACTIVITY_LABELS", "HARVEST_POSTURES", "NEAR_ACTIVITIES", "ActivityStyle"]


@dataclass(frozen=True)
class ActivityStyle:
    """Per-episode variation: picking tempo [Hz], reach scale, crop height offset [m]."""

    tempo: float = 0.8
    reach: float = 1.0
    crop_height: float = 0.0
    phase: float = 0.0


def harvest_posture(
    posture: str, side: float, t: float, dims: BodyDims, style: ActivityStyle
) -> Posture:
    """Picking at crop height on one side: trunk turned and bent, hands cycling in and out."""
    a, h = dims.arm_length, dims.height
    cyc = 0.5 * (1.0 + math.sin(2.0 * math.pi * style.tempo * t + style.phase))  # 0..1
    cyc2 = 0.5 * (1.0 + math.sin(2.0 * math.pi * style.tempo * t + style.phase + 1.9))
    if posture == "standing":
        drop, pitch, hand_z = 0.0, 0.15, -0.25 * a
    elif posture == "semi_squat":
        drop, pitch, hand_z = -0.12 * h, 0.75, -0.55 * a
    elif posture == "crouch":
        drop, pitch, hand_z = -0.30 * h, 0.45, -0.75 * a
    else:
        raise ValueError(f"unknown harvest posture {posture!r}; known: {HARVEST_POSTURES}")
    hand_z += style.crop_height
    reach = (0.45 + 0.25 * cyc) * a * style.reach
    lateral = side * 0.25 * a
    knee_forward = -drop * 0.35
    feet_y = dims.hip_width / 2.0 + (0.06 if posture == "crouch" else 0.02)
    return Posture(
        pelvis=(-knee_forward * 0.5, 0.0, drop),
        trunk_pitch=pitch,
        trunk_yaw=side * 0.6,
        head_pitch=0.3,
        left_hand=(reach, lateral + 0.05 * a, hand_z + 0.08 * a * cyc2),
        right_hand=(reach * 0.9, lateral - 0.05 * a, hand_z + 0.08 * a * (1 - cyc2)),
        elbow_pole_left=(-0.3, 0.8, -1.0),
        elbow_pole_right=(-0.3, -0.8, -1.0),
        left_foot=(0.0, feet_y, dims.ankle_height),
        right_foot=(0.0, -feet_y, dims.ankle_height),
    )


def carry_posture(dims: BodyDims) -> Posture:
    """Standing upright holding the crop in front of the chest."""
    a = dims.arm_length
    return Posture(
        left_hand=(0.45 * a, -0.15 * a, -0.55 * a),
        right_hand=(0.45 * a, 0.15 * a, -0.55 * a),
        elbow_pole_left=(-0.5, 0.8, -1.0),
        elbow_pole_right=(-0.5, -0.8, -1.0),
    )


def loading_posture(t: float, dims: BodyDims, style: ActivityStyle) -> Posture:
    """Reaching forward to the robot's crate and placing, then drawing back, cyclically."""
    a = dims.arm_length
    cyc = 0.5 * (1.0 - math.cos(2.0 * math.pi * 0.5 * style.tempo * t + style.phase))
    reach = (0.45 + 0.45 * cyc * style.reach) * a
    z = (-0.55 - 0.25 * cyc) * a
    return Posture(
        trunk_pitch=0.1 + 0.45 * cyc,
        head_pitch=0.35,
        left_hand=(reach, -0.15 * a, z),
        right_hand=(reach, 0.15 * a, z),
        elbow_pole_left=(-0.5, 0.8, -1.0),
        elbow_pole_right=(-0.5, -0.8, -1.0),
    )


def blend_postures(p0: Posture, p1: Posture, w: float, dims: BodyDims) -> Posture:
    """Linear blend of two postures; ``w`` = 0 gives ``p0``, 1 gives ``p1``.

    A hand or foot left free (None) is blended from its relaxed position.
    """
    w = min(max(w, 0.0), 1.0)
    hang = (0.0, 0.0, -0.97 * dims.arm_length)

    def lerp(x: float, y: float) -> float:
        return x + w * (y - x)

    def vec(u: tuple[float, float, float], v: tuple[float, float, float]) -> tuple[float, ...]:
        return tuple(lerp(x, y) for x, y in zip(u, v, strict=True))

    def limb(u, v, rest):  # type: ignore[no-untyped-def]
        if u is None and v is None:
            return None
        return vec(u if u is not None else rest, v if v is not None else rest)

    foot_l = (0.0, dims.hip_width / 2.0, dims.ankle_height)
    foot_r = (0.0, -dims.hip_width / 2.0, dims.ankle_height)
    return Posture(
        pelvis=vec(p0.pelvis, p1.pelvis),  # type: ignore[arg-type]
        trunk_pitch=lerp(p0.trunk_pitch, p1.trunk_pitch),
        trunk_roll=lerp(p0.trunk_roll, p1.trunk_roll),
        trunk_yaw=lerp(p0.trunk_yaw, p1.trunk_yaw),
        head_pitch=lerp(p0.head_pitch, p1.head_pitch),
        left_hand=limb(p0.left_hand, p1.left_hand, hang),
        right_hand=limb(p0.right_hand, p1.right_hand, hang),
        arm_swing=lerp(p0.arm_swing, p1.arm_swing),
        elbow_pole_left=vec(p0.elbow_pole_left, p1.elbow_pole_left),  # type: ignore[arg-type]
        elbow_pole_right=vec(p0.elbow_pole_right, p1.elbow_pole_right),  # type: ignore[arg-type]
        left_foot=limb(p0.left_foot, p1.left_foot, foot_l),
        right_foot=limb(p0.right_foot, p1.right_foot, foot_r),
    )
