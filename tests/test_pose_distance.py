"""Depth from metric landmarks (weak perspective) and the deprojection that follows it."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.core.body import Body, BodyDims, Posture
from agribot.core.skeleton import Joint
from agribot.mission import Camera
from agribot.perception.depth import depth_from_metric, estimate_depth
from agribot.perception.geometry import keypoints_to_robot
from agribot.pose import PoseDetection
from agribot.sources.base import Intrinsics


def person_in_camera(distance: float, lateral: float, cam: Camera) -> tuple[np.ndarray, np.ndarray]:
    """A 1.75 m person facing a level camera: camera-frame joints (17, 3) [m] and their hip-centred copy."""
    body = Body(BodyDims.from_height(1.75)).joints(Posture(arm_swing=0.3))  # x forward, y left, z up
    # Facing the camera: the person's left is the camera's right, up is -y, forward is towards the camera.
    xyz = np.stack([body[:, 1] + lateral, cam.height - body[:, 2], distance - body[:, 0]], axis=1)
    hips = xyz[[Joint.LEFT_HIP, Joint.RIGHT_HIP]].mean(axis=0)
    return xyz, xyz - hips


def project(xyz: np.ndarray, cam: Camera, conf: float = 0.9) -> np.ndarray:
    u = cam.fx * xyz[:, 0] / xyz[:, 2] + cam.cx
    v = cam.fy * xyz[:, 1] / xyz[:, 2] + cam.cy
    return np.stack([u, v, np.full(len(u), conf)], axis=1)


@pytest.mark.parametrize("distance", [2.0, 4.0, 8.0])
def test_depth_of_a_projected_person_is_recovered(distance: float) -> None:
    cam = Camera(pitch_deg=0.0)
    xyz, metric = person_in_camera(distance, lateral=0.6, cam=cam)
    det = PoseDetection(keypoints=project(xyz, cam), score=0.9, metric=metric)
    depth = depth_from_metric(det.keypoints, det.metric, Intrinsics.of_camera(cam))
    assert depth is not None
    # Weak perspective on a body about 0.3 m deep: a few per cent of the distance.
    np.testing.assert_allclose(depth, xyz[:, 2], rtol=0.03)


def test_deprojected_hips_land_where_the_person_stands() -> None:
    cam = Camera(pitch_deg=0.0)
    xyz, metric = person_in_camera(5.0, lateral=-1.0, cam=cam)
    det = PoseDetection(keypoints=project(xyz, cam), score=0.9, metric=metric)
    depth, how = estimate_depth(det.keypoints, Intrinsics.of_camera(cam), det.metric)
    assert how == "metric"
    robot = keypoints_to_robot(det.keypoints, depth, cam)
    hips = robot[[Joint.LEFT_HIP, Joint.RIGHT_HIP], :3].mean(axis=0)
    # Robot frame: x forward, y left, z up. Camera x = -1 m (left of the axis) is robot y = +1 m.
    assert hips == pytest.approx([5.0, 1.0, 1.75 * 0.53], abs=0.2)


def test_too_few_joints_give_no_metric_depth() -> None:
    cam = Camera()
    xyz, metric = person_in_camera(4.0, 0.0, cam)
    kp = project(xyz, cam)
    kp[2:, 2] = 0.1  # only two confident joints
    assert depth_from_metric(kp, metric, Intrinsics.of_camera(cam)) is None
