"""Camera geometry: deprojection (seed 000 Eq 12), camera pitch (Eq 13), robot frame, Eq 14.

Frames:
- *camera*: x right, y down, z along the optical axis [m] (OpenCV convention).
- *level*: the camera frame rotated by the mount pitch so that z is horizontal forward and
  y points straight down (seed 000 Eq 13).
- *robot*: x forward, y left, z up from the ground [m], origin on the ground below the
  camera, which sits at the robot's centre (design.md).
"""

from __future__ import annotations

import math

import numpy as np

from agribot.config.robot import Camera
from agribot.core import frames
from agribot.core.frames import camera_to_level, level_to_robot
from agribot.perception.depth import fuse_person_depth


def deproject(u: np.ndarray, v: np.ndarray, d: np.ndarray, cam: Camera) -> np.ndarray:
    """Pixels (u, v) [px] with depth d [m] -> camera-frame points (seed 000 Eq 12).

    x = (u - cx) d / fx, y = (v - cy) d / fy, z = d. Shapes: (N,) each -> (N, 3).
    """
    return np.stack([(u - cam.cx) * d / cam.fx, (v - cam.cy) * d / cam.fy, d], axis=-1)


#: Undo the camera's downward pitch (seed 000 Eq 13): :func:`agribot.core.frames.camera_to_level`.
level = camera_to_level


def robot_to_camera(points: np.ndarray, cam: Camera) -> np.ndarray:
    """Robot-frame points (N, 3) -> camera frame (N, 3): the inverse of Eq 12-13's chain."""
    return frames.robot_to_camera(points, cam.height, math.radians(cam.pitch_deg))


def keypoints_to_robot(
    keypoints: np.ndarray, depth: np.ndarray, cam: Camera, min_confidence: float = 0.0
) -> np.ndarray:
    """One detection -> a (17, 4) robot-frame skeleton frame (x, y, z, confidence).

    ``keypoints`` (17, 3) holds u, v [px] and confidence; ``depth`` (17,) [m]. Joints without
    a usable depth (NaN, <= 0) or with confidence <= ``min_confidence`` come out missing:
    NaN coordinates and confidence 0. The depths are first fused with the body's
    (:func:`agribot.perception.depth.fuse_person_depth`, the camera's ``depth_noise``).
    """
    u, v, conf = keypoints[:, 0], keypoints[:, 1], keypoints[:, 2]
    depth = fuse_person_depth(depth, conf, cam.depth_noise)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite inputs are masked below
        xyz = level_to_robot(level(deproject(u, v, depth, cam), math.radians(cam.pitch_deg)), cam.height)
    out = np.empty((keypoints.shape[0], 4))
    out[:, :3] = xyz
    out[:, 3] = conf
    bad = ~np.isfinite(xyz).all(axis=1) | ~(depth > 0) | ~(conf > min_confidence)
    out[bad, :3] = np.nan
    out[bad, 3] = 0.0
    return out


def following_point(frame: np.ndarray, method: str, min_confidence: float = 0.3) -> np.ndarray | None:
    """The point the robot follows, from a robot-frame skeleton (17, 4). Returns (3,) or None.

    ``"hips"``: seed 000 Eq 14, (X, Y, Z) = (min hip X, mean hip Y, mean hip Z); with one hip
    visible it alone is used; with none there is no point (the robot must stop).
    ``"hips_knees"``: seed 001, the midpoint of both hips and both knees (those visible).
    """
    if method == "hips":
        idx = [11, 12]
    elif method == "hips_knees":
        idx = [11, 12, 13, 14]
    else:
        raise ValueError(f"unknown following point {method!r}; use 'hips' or 'hips_knees'")
    joints = frame[idx]
    ok = (joints[:, 3] >= min_confidence) & np.isfinite(joints[:, :3]).all(axis=1)
    if not ok.any():
        return None
    vis = joints[ok, :3]
    if method == "hips":
        return np.array([vis[:, 0].min(), vis[:, 1].mean(), vis[:, 2].mean()])
    return vis.mean(axis=0)

