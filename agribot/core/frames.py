"""Every frame change of the robot, in one place.

Frames (all right-handed, metres and radians):

- *world*: the local east-north plane (x east, y north, z up) anchored at the map's origin;
- *robot*: X forward, Y left, Z up from the robot's centre on the ground; a pose
  ``(x, y, heading)`` places it in the world (heading counter-clockwise from east);
- *camera*: x right, y down, z along the optical axis (seed 000 Eq 12), mounted at the
  robot's centre ``height`` up and pitched down by ``pitch``; *level* is the camera frame with
  the pitch undone (seed 000 Eq 13).

The 2-D functions take scalars or numpy arrays of any (equal) shape and return the same; the
expressions are written once here so every caller gets the same floating-point result.
"""

from __future__ import annotations

import math

import numpy as np

#: (x [m], y [m], heading [rad]) of the robot in the world
Pose2D = tuple[float, float, float]


def wrap_angle(a: float) -> float:
    """``a`` [rad] wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def rotate(x, y, angle: float):  # type: ignore[no-untyped-def]
    """(x, y) turned counter-clockwise by ``angle`` [rad]: (c x - s y, s x + c y)."""
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def unrotate(x, y, angle: float):  # type: ignore[no-untyped-def]
    """(x, y) turned clockwise by ``angle`` [rad] (the inverse of :func:`rotate`): a world
    vector seen in a frame of heading ``angle``, (c x + s y, -s x + c y)."""
    c, s = math.cos(angle), math.sin(angle)
    return c * x + s * y, -s * x + c * y


def robot_to_world(x, y, pose: Pose2D):  # type: ignore[no-untyped-def]
    """Robot-frame (X forward, Y left) [m] -> world (x, y) [m] under ``pose``."""
    px, py, h = pose
    c, s = math.cos(h), math.sin(h)
    return px + c * x - s * y, py + s * x + c * y


def world_to_robot(x, y, pose: Pose2D):  # type: ignore[no-untyped-def]
    """World (x, y) [m] -> robot frame (X forward, Y left) [m] under ``pose``."""
    px, py, h = pose
    c, s = math.cos(h), math.sin(h)
    dx, dy = x - px, y - py
    return c * dx + s * dy, -s * dx + c * dy


def robot_to_world_xy(points: np.ndarray, pose: Pose2D) -> np.ndarray:
    """Robot-frame points (..., k), k >= 2 (x, y first, e.g. a (17, 4) skeleton) -> world (..., 2)."""
    return np.stack(robot_to_world(points[..., 0], points[..., 1], pose), axis=-1)


def world_to_robot_xy(points: np.ndarray, pose: Pose2D) -> np.ndarray:
    """World points (..., k), k >= 2 -> robot frame (..., 2)."""
    return np.stack(world_to_robot(points[..., 0], points[..., 1], pose), axis=-1)


def heading_aligned(skel: np.ndarray, heading: float) -> np.ndarray:
    """A robot-frame skeleton (17, 4) [m] rotated about z by the robot's ``heading`` [rad]:
    robot-centred, axes parallel to the world's, so a robot turning in place does not make a
    standing person seem to sweep across the view (at 5 m, turning at 0.5 rad/s looks like
    walking at 2.5 m/s to the gesture features' body speed). Every gesture feature is
    unchanged by one constant rotation about z, so a robot that does not turn sees exactly
    what it saw before; translation is not removed (the camera's own motion along the line
    of sight still shows as the person's)."""
    out = skel.copy()
    out[:, :2] = robot_to_world_xy(skel, (0.0, 0.0, heading))  # rotation only
    return out


def camera_to_level(xyz: np.ndarray, pitch_down: float) -> np.ndarray:
    """Undo the camera's downward pitch (seed 000 Eq 13). Shape (N, 3) -> (N, 3).

    Eq 13 reads x' = x, y' = y cos θ - z sin θ, z' = y sin θ + z cos θ with θ the rotation
    about the camera x axis; for a camera pitched *down* by ``pitch_down`` [rad], θ = -pitch_down.
    """
    theta = -pitch_down
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    return np.stack([x, y * c - z * s, y * s + z * c], axis=-1)


def level_to_robot(xyz_level: np.ndarray, camera_height: float) -> np.ndarray:
    """Level camera frame -> robot frame: X = z', Y = -x', Z = height - y' [m]."""
    return np.stack(
        [xyz_level[..., 2], -xyz_level[..., 0], camera_height - xyz_level[..., 1]], axis=-1
    )


def robot_to_camera(points: np.ndarray, camera_height: float, pitch_down: float) -> np.ndarray:
    """Robot-frame points (N, 3) -> camera frame (N, 3): the inverse of Eq 13 and :func:`level_to_robot`."""
    c, s = math.cos(pitch_down), math.sin(pitch_down)
    fwd, left, up = points[..., 0], points[..., 1], points[..., 2] - camera_height
    return np.stack([-left, -fwd * s - up * c, fwd * c - up * s], axis=-1)
