"""Procedural human body: anthropometric dimensions and posture -> COCO-17 joints in 3D.

A posture is a handful of interpretable controls (pelvis offset, trunk lean, hand and foot
targets); joints follow by forward kinematics for the trunk and head and by two-link
inverse kinematics for the arms and legs. Every motion the simulator and the training-data
generators make (walking, gestures, harvesting, loading) is a function of time to a
:class:`Posture`, so a new motion only has to say where the hands and feet go.

Frames: the *body frame* has its origin on the ground below the pelvis centre, x forward,
y to the person's left, z up, in metres. :func:`body_to_world` places it in the world's
east-north-up frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from agribot.core.skeleton import NUM_JOINTS, Joint

# Segment lengths as fractions of body height H (Drillis & Contini, tabulated by Winter).
SHOULDER_HEIGHT = 0.818
HIP_HEIGHT = 0.530
KNEE_HEIGHT = 0.285
ANKLE_HEIGHT = 0.039
EYE_HEIGHT = 0.936
SHOULDER_WIDTH = 0.259
HIP_WIDTH = 0.191
UPPER_ARM = 0.186
FOREARM = 0.146
THIGH = 0.245
SHANK = 0.246


@dataclass(frozen=True)
class BodyDims:
    """Segment lengths of one person [m], from body height and per-subject ratio jitter."""

    height: float
    shoulder_height: float
    hip_height: float
    ankle_height: float
    eye_height: float
    shoulder_width: float
    hip_width: float
    upper_arm: float
    forearm: float
    thigh: float
    shank: float

    @classmethod
    def from_height(
        cls, height: float, build: float = 1.0, rng: np.random.Generator | None = None,
        jitter: float = 0.03,
    ) -> BodyDims:
        """Dimensions for body height ``height`` [m].

        ``build`` scales the widths (1.0 average, 1.15 broad). With ``rng`` every ratio is
        varied by a relative ``jitter`` (a few per cent, as between real subjects).
        """
        if not 0.5 < height < 2.5:
            raise ValueError(f"body height {height} m is outside 0.5-2.5 m")

        def r(x: float) -> float:
            return x * (1.0 + (rng.normal(0.0, jitter) if rng is not None else 0.0))

        thigh, shank = r(THIGH) * height, r(SHANK) * height
        ankle = ANKLE_HEIGHT * height
        return cls(
            height=height,
            shoulder_height=r(SHOULDER_HEIGHT) * height,
            hip_height=ankle + thigh + shank,
            ankle_height=ankle,
            eye_height=r(EYE_HEIGHT) * height,
            shoulder_width=r(SHOULDER_WIDTH) * height * build,
            hip_width=r(HIP_WIDTH) * height * build,
            upper_arm=r(UPPER_ARM) * height,
            forearm=r(FOREARM) * height,
            thigh=thigh,
            shank=shank,
        )

    @property
    def arm_length(self) -> float:
        """Shoulder to wrist when straight [m]."""
        return self.upper_arm + self.forearm

    @property
    def trunk_length(self) -> float:
        """Pelvis centre to shoulder centre [m]."""
        return self.shoulder_height - self.hip_height


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Posture:
    """One instant of a body's configuration.

    Hand targets are offsets [m] from the corresponding shoulder in the *trunk* frame
    (x forward, y left, z up along the trunk); ``None`` lets the arm hang, swung forward by
    ``arm_swing`` [m] (positive: left hand forward). Foot targets are ankle positions in the
    body frame; ``None`` puts the ankle below its hip. ``elbow_pole_*`` hints where each
    elbow points (trunk frame), for IK.
    """

    pelvis: Vec3 = (0.0, 0.0, 0.0)  # offset of the pelvis centre from standing [m]
    trunk_pitch: float = 0.0  # forward lean [rad]
    trunk_roll: float = 0.0  # lean to the person's right [rad]
    trunk_yaw: float = 0.0  # twist of the shoulders to the left [rad]
    head_pitch: float = 0.0  # looking down [rad]
    left_hand: Vec3 | None = None
    right_hand: Vec3 | None = None
    arm_swing: float = 0.0
    elbow_pole_left: Vec3 = (-0.6, 0.5, -1.0)
    elbow_pole_right: Vec3 = (-0.6, -0.5, -1.0)
    left_foot: Vec3 | None = None
    right_foot: Vec3 | None = None

    def with_(self, **changes: object) -> Posture:
        """A copy with some fields changed."""
        return replace(self, **changes)  # type: ignore[arg-type]


STANDING = Posture()


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def two_link_ik(
    root: np.ndarray, target: np.ndarray, l1: float, l2: float, pole: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Middle and end joint of a two-link chain reaching for ``target``.

    The reach is clamped to what the links allow; the middle joint bends towards ``pole``
    (a direction). Returns ``(middle, end)``, each shape (3,) [m]. Written on plain floats:
    it runs four times per person per tick, where numpy's per-call overhead dominates.
    """
    rx, ry, rz = float(root[0]), float(root[1]), float(root[2])
    dx, dy, dz = float(target[0]) - rx, float(target[1]) - ry, float(target[2]) - rz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    lo, hi = abs(l1 - l2) + 1e-4, (l1 + l2) * 0.999
    if dist < 1e-9:
        dx, dy, dz, dist = 0.0, 0.0, -1.0, 1.0
    ux, uy, uz = dx / dist, dy / dist, dz / dist
    d = min(max(dist, lo), hi)
    a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d)
    h = math.sqrt(max(l1 * l1 - a * a, 0.0))
    px, py, pz = float(pole[0]), float(pole[1]), float(pole[2])
    dot = px * ux + py * uy + pz * uz
    qx, qy, qz = px - dot * ux, py - dot * uy, pz - dot * uz
    n = math.sqrt(qx * qx + qy * qy + qz * qz)
    if n < 1e-9:  # pole parallel to the reach: any perpendicular (u x y-axis)
        qx, qy, qz = -uz, 0.0, ux
        n = math.sqrt(qx * qx + qz * qz) or 1.0
    k = h / n
    middle = np.array([rx + a * ux + k * qx, ry + a * uy + k * qy, rz + a * uz + k * qz])
    end = np.array([rx + d * ux, ry + d * uy, rz + d * uz])
    return middle, end


@dataclass(frozen=True)
class Body:
    """A person's dimensions plus the derived constants used every frame."""

    dims: BodyDims
    _head_offsets: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        h = self.dims.height
        head_up = self.dims.eye_height - self.dims.shoulder_height
        offsets = np.array(
            [
                [0.085 * h / 1.7, 0.0, head_up - 0.03],  # nose
                [0.075 * h / 1.7, 0.032, head_up],  # left eye
                [0.075 * h / 1.7, -0.032, head_up],  # right eye
                [0.0, 0.075, head_up - 0.01],  # left ear
                [0.0, -0.075, head_up - 0.01],  # right ear
            ]
        )
        object.__setattr__(self, "_head_offsets", offsets)

    def joints(self, posture: Posture) -> np.ndarray:
        """COCO-17 joint positions in the body frame for ``posture``. Shape (17, 3) [m]."""
        d = self.dims
        out = np.empty((NUM_JOINTS, 3))
        pelvis = np.array([0.0, 0.0, d.hip_height]) + np.asarray(posture.pelvis)
        # Pelvis yaw follows a fraction of the trunk twist; trunk leans about the hips.
        r_pelvis = _rot_z(0.3 * posture.trunk_yaw)
        r_trunk = _rot_z(posture.trunk_yaw) @ _rot_y(posture.trunk_pitch) @ _rot_x(
            posture.trunk_roll
        )
        half_hip = r_pelvis @ np.array([0.0, d.hip_width / 2.0, 0.0])
        hip_l, hip_r = pelvis + half_hip, pelvis - half_hip
        neck = pelvis + r_trunk @ np.array([0.0, 0.0, d.trunk_length])
        half_sh = r_trunk @ np.array([0.0, d.shoulder_width / 2.0, 0.0])
        sh_l, sh_r = neck + half_sh, neck - half_sh
        out[Joint.LEFT_SHOULDER], out[Joint.RIGHT_SHOULDER] = sh_l, sh_r
        out[Joint.LEFT_HIP], out[Joint.RIGHT_HIP] = hip_l, hip_r

        r_head = r_trunk @ _rot_y(posture.head_pitch - 0.6 * posture.trunk_pitch)
        out[0:5] = neck + self._head_offsets @ r_head.T

        arm_drop = -0.97 * d.arm_length
        for hand, shoulder, pole, elbow_j, wrist_j, swing in (
            (posture.left_hand, sh_l, posture.elbow_pole_left, Joint.LEFT_ELBOW,
             Joint.LEFT_WRIST, posture.arm_swing),
            (posture.right_hand, sh_r, posture.elbow_pole_right, Joint.RIGHT_ELBOW,
             Joint.RIGHT_WRIST, -posture.arm_swing),
        ):  # fmt: skip
            local = np.array(hand) if hand is not None else np.array([swing, 0.0, arm_drop])
            target = shoulder + r_trunk @ local
            elbow, wrist = two_link_ik(
                shoulder, target, d.upper_arm, d.forearm, r_trunk @ np.asarray(pole)
            )
            out[elbow_j], out[wrist_j] = elbow, wrist

        forward = r_pelvis @ np.array([1.0, 0.0, 0.0])
        for foot, hip, knee_j, ankle_j, side in (
            (posture.left_foot, hip_l, Joint.LEFT_KNEE, Joint.LEFT_ANKLE, 1.0),
            (posture.right_foot, hip_r, Joint.RIGHT_KNEE, Joint.RIGHT_ANKLE, -1.0),
        ):
            if foot is None:
                ankle_target = np.array(
                    [0.0, side * d.hip_width / 2.0, d.ankle_height]
                )
            else:
                ankle_target = np.asarray(foot)
            knee, ankle = two_link_ik(hip, ankle_target, d.thigh, d.shank, forward)
            out[knee_j], out[ankle_j] = knee, ankle
        return out


def body_to_world(joints: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
    """Place body-frame joints (N, 3) at ground position (x, y) [m] facing ``heading`` [rad].

    Returns world east-north-up positions, shape (N, 3).
    """
    c, s = math.cos(heading), math.sin(heading)
    out = np.empty_like(joints)
    out[:, 0] = x + c * joints[:, 0] - s * joints[:, 1]
    out[:, 1] = y + s * joints[:, 0] + c * joints[:, 1]
    out[:, 2] = joints[:, 2]
    return out
