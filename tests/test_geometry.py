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


def test_person_depth_fusion_matches_the_posterior_weight() -> None:
    from agribot.perception.depth import BODY_DEPTH_SPREAD, fuse_person_depth

    depth = np.full(17, 7.0)
    depth[9] = 7.5  # a wrist read 0.5 m farther than the body
    depth[10] = np.nan
    conf = np.full(17, 0.9)
    conf[9] = 0.2  # not in the median, fused all the same
    out = fuse_person_depth(depth, conf, 0.005)
    sigma = 0.005 * 7.0**2  # 0.245 m
    w = BODY_DEPTH_SPREAD**2 / (BODY_DEPTH_SPREAD**2 + sigma**2)  # 0.0225 / 0.082525
    assert w == pytest.approx(0.27265, abs=1e-5)
    assert out[9] == pytest.approx(7.0 + 0.5 * w)
    assert np.isnan(out[10]) and out[0] == 7.0
    assert fuse_person_depth(depth, conf, 0.0)[9] == 7.5  # no noise model: as measured
    few = np.where(np.arange(17) < 2, 0.9, 0.1)
    assert fuse_person_depth(depth, few, 0.005)[9] == 7.5  # too few confident depths to fuse


def test_fused_depth_keeps_a_far_still_pose_still() -> None:
    """Per-keypoint depth noise k z² moves a far arm by tens of centimetres a frame; the fused
    depth keeps the pose's shape (joints about their mean: what a gesture is read from), and
    leaves a close person as measured."""
    rng = np.random.default_rng(3)
    raw, fused = Camera(pitch_deg=10, depth_noise=0.0), Camera(pitch_deg=10)  # k 0.01 assumed, 0.005 real
    pts = np.column_stack([np.full(17, 7.0), np.linspace(-0.3, 0.3, 17), np.linspace(0.1, 1.7, 17)])
    pts[9, 0] = 6.6  # a hand held forward
    cam_xyz = robot_to_camera(pts, raw)
    kp = np.column_stack([raw.fx * cam_xyz[:, 0] / cam_xyz[:, 2] + raw.cx,
                          raw.fy * cam_xyz[:, 1] / cam_xyz[:, 2] + raw.cy, np.full(17, 0.9)])  # fmt: skip
    err = {"raw": [], "fused": []}
    for _ in range(200):
        d = cam_xyz[:, 2] + rng.standard_normal(17) * 0.005 * cam_xyz[:, 2] ** 2
        for name, cam in (("raw", raw), ("fused", fused)):
            xyz = keypoints_to_robot(kp, d, cam)[:, :3]
            err[name].append(np.linalg.norm((xyz - xyz.mean(0)) - (pts - pts.mean(0)), axis=1))
    # w = 0.086 at 7 m: the noise all but goes, the forward hand is drawn 0.37 m in (its depth is
    # not measurable there: σ 0.25 m a frame)
    assert np.sqrt(np.mean(np.square(err["fused"]))) < 0.7 * np.sqrt(np.mean(np.square(err["raw"])))
    near = pts.copy()
    near[:, 0] -= 6.0  # the same pose 1 m away: σ 10 mm assumed, w 0.996 (the hand 2 mm out)
    cam_near = robot_to_camera(near, raw)
    kp_near = np.column_stack([raw.fx * cam_near[:, 0] / cam_near[:, 2] + raw.cx,
                               raw.fy * cam_near[:, 1] / cam_near[:, 2] + raw.cy, np.full(17, 0.9)])  # fmt: skip
    assert keypoints_to_robot(kp_near, cam_near[:, 2], fused)[:, :3] == pytest.approx(near, abs=3e-3)
