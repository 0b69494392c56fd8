"""The COCO-17 body skeleton: joint indices, bones, body-part sets and the Kinect-20 map.

Contract (shared/design.md): one skeleton frame is a float array of shape ``(17, 4)`` holding
``x, y, z, confidence`` per joint in a named frame (camera or robot). A missing joint has
confidence 0 and NaN coordinates, never a silent zero.

Skeleton frame convention (the one place it is written down; the recognisers' docstrings
point here):

- **Robot frame** (what every recogniser takes): origin on the ground below the robot's
  reference point, **x forward**, **y left**, **z up** from the ground, metres, right-handed.
  A person 3 m in front of the robot has a pelvis near (3, 0, 0.9); her *left* shoulder (COCO
  joint 5, the person's own left, whatever way she faces) is at y < 0 when she faces the robot.
- **Camera frame** (pose estimators, before deprojection): OpenCV optical frame, x right,
  y down, z along the optical axis, metres; :mod:`agribot.perception` turns it into the robot
  frame with the camera's mounting (height, pitch, offset).
- **Kinect camera frame** (the real recordings in ``shared/data``): x lateral, y up, z away
  from the sensor; :func:`models.realdata.kinect_camera_to_robot` maps it (X = z, Y = x,
  Z = y + sensor height).
- Confidence in [0, 1]; joints below 0.5 count as missing for the gesture features.
- Times are seconds; the recognisers sample windows at the 10 Hz tick.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Joint(IntEnum):
    """COCO-17 joint order (design.md; seed 000 Eq 14 uses 11 and 12)."""

    NOSE = 0
    LEFT_EYE = 1
    RIGHT_EYE = 2
    LEFT_EAR = 3
    RIGHT_EAR = 4
    LEFT_SHOULDER = 5
    RIGHT_SHOULDER = 6
    LEFT_ELBOW = 7
    RIGHT_ELBOW = 8
    LEFT_WRIST = 9
    RIGHT_WRIST = 10
    LEFT_HIP = 11
    RIGHT_HIP = 12
    LEFT_KNEE = 13
    RIGHT_KNEE = 14
    LEFT_ANKLE = 15
    RIGHT_ANKLE = 16


NUM_JOINTS = 17
JOINT_NAMES: tuple[str, ...] = tuple(j.name.lower() for j in Joint)

#: Bones of the COCO-17 graph (undirected), as used by the ST-GCN adjacency.
EDGES: tuple[tuple[int, int], ...] = (
    (Joint.NOSE, Joint.LEFT_EYE),
    (Joint.NOSE, Joint.RIGHT_EYE),
    (Joint.LEFT_EYE, Joint.LEFT_EAR),
    (Joint.RIGHT_EYE, Joint.RIGHT_EAR),
    (Joint.NOSE, Joint.LEFT_SHOULDER),
    (Joint.NOSE, Joint.RIGHT_SHOULDER),
    (Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER),
    (Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW),
    (Joint.LEFT_ELBOW, Joint.LEFT_WRIST),
    (Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW),
    (Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST),
    (Joint.LEFT_SHOULDER, Joint.LEFT_HIP),
    (Joint.RIGHT_SHOULDER, Joint.RIGHT_HIP),
    (Joint.LEFT_HIP, Joint.RIGHT_HIP),
    (Joint.LEFT_HIP, Joint.LEFT_KNEE),
    (Joint.LEFT_KNEE, Joint.LEFT_ANKLE),
    (Joint.RIGHT_HIP, Joint.RIGHT_KNEE),
    (Joint.RIGHT_KNEE, Joint.RIGHT_ANKLE),
)

#: Arm nodes for seed 000's arm-body partitions (Eq 10-11): shoulders, elbows, wrists.
ARM_JOINTS: frozenset[int] = frozenset(
    {
        Joint.LEFT_SHOULDER,
        Joint.RIGHT_SHOULDER,
        Joint.LEFT_ELBOW,
        Joint.RIGHT_ELBOW,
        Joint.LEFT_WRIST,
        Joint.RIGHT_WRIST,
    }
)
BODY_JOINTS: frozenset[int] = frozenset(range(NUM_JOINTS)) - ARM_JOINTS

#: The six lower-limb joints of seed 001 (both hips, knees, ankles), in this order.
LOWER_LIMB_JOINTS: tuple[int, ...] = (
    Joint.LEFT_HIP,
    Joint.RIGHT_HIP,
    Joint.LEFT_KNEE,
    Joint.RIGHT_KNEE,
    Joint.LEFT_ANKLE,
    Joint.RIGHT_ANKLE,
)
HIP_JOINTS: tuple[int, int] = (Joint.LEFT_HIP, Joint.RIGHT_HIP)
KNEE_JOINTS: tuple[int, int] = (Joint.LEFT_KNEE, Joint.RIGHT_KNEE)

#: Kinect SDK v1 joint order (UTKinect-Action3D files).
KINECT_SDK_ORDER: tuple[str, ...] = (
    "hip_center", "spine", "shoulder_center", "head",
    "shoulder_left", "elbow_left", "wrist_left", "hand_left",
    "shoulder_right", "elbow_right", "wrist_right", "hand_right",
    "hip_left", "knee_left", "ankle_left", "foot_left",
    "hip_right", "knee_right", "ankle_right", "foot_right",
)  # fmt: skip

#: UTD-MHAD joint order (Skeleton_joint_order.txt).
UTD_MHAD_ORDER: tuple[str, ...] = (
    "head", "shoulder_center", "spine", "hip_center",
    "shoulder_left", "elbow_left", "wrist_left", "hand_left",
    "shoulder_right", "elbow_right", "wrist_right", "hand_right",
    "hip_left", "knee_left", "ankle_left", "foot_left",
    "hip_right", "knee_right", "ankle_right", "foot_right",
)  # fmt: skip

#: COCO joint -> Kinect joint name. The head stands in for the nose; eyes/ears are absent.
COCO_FROM_KINECT: dict[int, str] = {
    Joint.NOSE: "head",
    Joint.LEFT_SHOULDER: "shoulder_left",
    Joint.RIGHT_SHOULDER: "shoulder_right",
    Joint.LEFT_ELBOW: "elbow_left",
    Joint.RIGHT_ELBOW: "elbow_right",
    Joint.LEFT_WRIST: "wrist_left",
    Joint.RIGHT_WRIST: "wrist_right",
    Joint.LEFT_HIP: "hip_left",
    Joint.RIGHT_HIP: "hip_right",
    Joint.LEFT_KNEE: "knee_left",
    Joint.RIGHT_KNEE: "knee_right",
    Joint.LEFT_ANKLE: "ankle_left",
    Joint.RIGHT_ANKLE: "ankle_right",
}


def kinect_to_coco(joints: np.ndarray, order: tuple[str, ...] = KINECT_SDK_ORDER) -> np.ndarray:
    """Map Kinect-20 joints to COCO-17 skeleton frames.

    Kinect's camera frame is x lateral (left of the sensor positive), y up, z away from the
    sensor; the result keeps that frame and those units [m].

    Shape: ``joints`` (T, 20, 3) -> (T, 17, 4) with confidence 1 for mapped joints and
    confidence 0 + NaN for the eyes and ears, which Kinect v1 does not track.
    """
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (20, 3):
        raise ValueError(f"expected Kinect joints of shape (T, 20, 3), got {joints.shape}")
    index = {name: i for i, name in enumerate(order)}
    out = np.full((joints.shape[0], NUM_JOINTS, 4), np.nan)
    out[..., 3] = 0.0
    for coco, name in COCO_FROM_KINECT.items():
        out[:, coco, :3] = joints[:, index[name]]
        out[:, coco, 3] = 1.0
    return out


def empty_frame() -> np.ndarray:
    """A skeleton frame with every joint missing: shape (17, 4), NaN xyz, confidence 0."""
    frame = np.full((NUM_JOINTS, 4), np.nan)
    frame[:, 3] = 0.0
    return frame


def validate_frame(frame: np.ndarray) -> np.ndarray:
    """Check a skeleton frame's shape and normalise missing joints.

    Joints with non-finite coordinates get confidence 0 and NaN coordinates, so that
    downstream code never sees an infinite or half-missing joint.

    Raises ``ValueError`` for anything that is not shaped (17, 4).
    """
    frame = np.asarray(frame, dtype=np.float64)
    if frame.shape != (NUM_JOINTS, 4):
        raise ValueError(f"skeleton frame must have shape (17, 4), got {frame.shape}")
    bad = ~np.isfinite(frame[:, :3]).all(axis=1) | ~np.isfinite(frame[:, 3])
    if bad.any():
        frame = frame.copy()
        frame[bad, :3] = np.nan
        frame[bad, 3] = 0.0
    return frame
