"""Walking and idle standing as postures (design.md "Facts for believable synthetic people").

Walking: cadence about 1.7-2 steps/s, so a stride (two steps) at ``cadence / 2`` Hz; the
stride length follows from speed. Feet swing forward with a small lift, arms swing opposite
to the legs, the pelvis bobs twice per stride.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agribot.core.body import BodyDims, Posture


@dataclass(frozen=True)
class GaitStyle:
    """Per-person gait: cadence [steps/s], arm swing scale, foot lift [m]."""

    cadence: float = 1.85
    arm_swing: float = 1.0
    lift: float = 0.07


def walking_posture(
    phase: float, speed: float, dims: BodyDims, style: GaitStyle = GaitStyle()
) -> Posture:
    """Posture at gait ``phase`` [rad] while walking at ``speed`` [m/s].

    ``phase`` advances by ``2 pi cadence / 2`` per second; the caller integrates it so that
    speed changes do not make the legs jump.
    """
    stride = speed / max(style.cadence / 2.0, 1e-3)  # [m] per gait cycle
    step = 0.5 * min(stride, 1.1 * dims.thigh * 2.0)
    half_hip = dims.hip_width / 2.0
    s, c = math.sin(phase), math.cos(phase)
    left_x = 0.5 * step * s
    left_z = dims.ankle_height + style.lift * max(c, 0.0) * min(speed / 0.8, 1.0)
    right_x = -left_x
    right_z = dims.ankle_height + style.lift * max(-c, 0.0) * min(speed / 0.8, 1.0)
    bob = -0.012 * min(speed, 1.5) * abs(c)
    swing = -0.22 * dims.arm_length * style.arm_swing * s * min(speed / 1.0, 1.3)
    return Posture(
        pelvis=(0.0, 0.0, bob),
        trunk_pitch=0.04 * speed,
        trunk_yaw=0.05 * s,
        arm_swing=swing,
        left_foot=(left_x, half_hip, left_z),
        right_foot=(right_x, -half_hip, right_z),
    )


def gait_phase_rate(style: GaitStyle, speed: float) -> float:
    """d(phase)/dt [rad/s] for walking at ``speed``; zero when standing."""
    if speed <= 1e-3:
        return 0.0
    return 2.0 * math.pi * style.cadence / 2.0


def idle_posture(t: float, dims: BodyDims, sway: float = 1.0) -> Posture:
    """Standing still with a slow postural sway and breathing (about 0.25 Hz)."""
    w = 2.0 * math.pi * 0.25 * t
    return Posture(
        pelvis=(0.008 * sway * math.sin(w), 0.01 * sway * math.sin(0.7 * w), 0.0),
        trunk_pitch=0.01 * math.sin(0.5 * w),
        arm_swing=0.01 * math.sin(w) * dims.arm_length,
    )
