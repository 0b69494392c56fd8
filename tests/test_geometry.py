"""Seed 000 Eq 12-14 against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agribot.core.skeleton import empty_frame, kinect_to_coco, validate_frame
from agribot.mission import Camera
from agribot.perception.geometry import (
    deproject,
    following_point,
    keypoints_to_robot,
    level,
    level_to_robot,
    robot_to_camera,
)


def test_deproject_matches_eq12() -> None:
    cam = Camera(fx=600, fy=500, cx=320, cy=240)
    xyz = deproject(np.array([420.0]), np.array([140.0]), np.array([3.0]), cam)
    assert xyz[0] == pytest.approx([(420 - 320) * 3 / 600, (140 - 240) * 3 / 500, 3.0])


def test_level_undoes_a_downward_pitch() -> None:
    # A point 4 m ahead on the camera's level, seen by a camera pitched down by 30 deg:
    p = math.radians(30)
    cam_xyz = np.array([[0.0, -4 * math.sin(p), 4 * math.cos(p)]])
    assert level(cam_xyz, p)[0] == pytest.approx([0.0, 0.0, 4.0], abs=1e-12)


def test_robot_frame_round_trip() -> None:
    cam = Camera(pitch_deg=20, height=1.7)
    pts = np.array([[3.0, 0.5, 0.9], [1.2, -0.3, 1.6]])
    back = level_to_robot(level(robot_to_camera(pts, cam), math.radians(20)), 1.7)
    assert back == pytest.approx(pts)


def test_keypoints_to_robot_marks_missing_joints() -> None:
    cam = Camera()
    kp = np.tile([320.0, 240.0, 0.9], (17, 1))
    depth = np.full(17, 2.0)
    depth[3] = np.nan
    kp[4, 2] = 0.0
    frame = keypoints_to_robot(kp, depth, cam)
    assert np.isnan(frame[3, :3]).all() and frame[3, 3] == 0.0
    assert np.isnan(frame[4, :3]).all() and frame[4, 3] == 0.0
    # The principal point at 2 m lies on the optical axis: pitched down 20 deg.
    p = math.radians(20)
    assert frame[0, :3] == pytest.approx([2 * math.cos(p), 0.0, 1.7 - 2 * math.sin(p)])


def _frame_with_hips(left: tuple[float, float, float] | None, right: tuple[float, float, float] | None):
    f = empty_frame()
    for j, p in ((11, left), (12, right)):
        if p is not None:
            f[j] = [*p, 0.9]
    return f


def test_eq14_uses_nearest_depth_and_mean_lateral() -> None:
    f = _frame_with_hips((2.0, 0.2, 0.9), (2.2, -0.1, 0.8))
    assert following_point(f, "hips") == pytest.approx([2.0, 0.05, 0.85])


def test_eq14_one_hip_and_none() -> None:
    assert following_point(_frame_with_hips(None, (2.2, -0.1, 0.8)), "hips") == pytest.approx([2.2, -0.1, 0.8])
    assert following_point(_frame_with_hips(None, None), "hips") is None


def test_seed001_point_is_hip_knee_midpoint() -> None:
    f = _frame_with_hips((2.0, 0.2, 0.9), (2.2, -0.1, 0.9))
    f[13] = [2.1, 0.2, 0.5, 0.9]
    f[14] = [2.1, -0.1, 0.5, 0.9]
    assert following_point(f, "hips_knees") == pytest.approx([2.1, 0.05, 0.7])


def test_validate_frame_rejects_bad_shapes_and_cleans_infinities() -> None:
    with pytest.raises(ValueError, match=r"\(17, 4\)"):
        validate_frame(np.zeros((17, 3)))
    f = np.ones((17, 4))
    f[2, 0] = np.inf
    out = validate_frame(f)
    assert np.isnan(out[2, :3]).all() and out[2, 3] == 0


def test_kinect_mapping_puts_head_on_nose_and_drops_eyes() -> None:
    joints = np.arange(20 * 3, dtype=float).reshape(1, 20, 3)
    coco = kinect_to_coco(joints)
    assert coco[0, 0, :3] == pytest.approx(joints[0, 3])  # head -> nose
    assert coco[0, 11, :3] == pytest.approx(joints[0, 12])  # hip_left
    assert coco[0, 1, 3] == 0 and np.isnan(coco[0, 1, 0])


def test_nan_and_infinite_depths_become_missing_joints() -> None:
    cam = Camera()
    kp = np.tile([320.0, 240.0, 0.9], (17, 1))
    depth = np.full(17, np.inf)
    depth[0] = -1.0
    frame = keypoints_to_robot(kp, depth, cam)
    assert np.isnan(frame[:, :3]).all() and (frame[:, 3] == 0).all()
    assert following_point(frame, "hips") is None
    assert following_point(frame, "hips_knees") is None
