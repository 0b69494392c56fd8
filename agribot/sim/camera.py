"""A simulated RGB-D camera with a pose estimator's imperfections.

It emits what a 2D pose estimator plus an aligned depth image would: per detected person,
17 keypoints (u, v, confidence) and the depth sampled at each keypoint -- never ground
truth. Joints outside the image or beyond the sensing range are missing (confidence 0);
joints whose sight line a crop row, obstacle or foliage box cuts get a low confidence, a
noisier pixel and the depth of whatever is in front; random dropouts mimic estimator misses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from agribot.config.robot import Camera, Perception
from agribot.core.sensing import Detection
from agribot.core.skeleton import NUM_JOINTS
from agribot.core.world import Occluders
from agribot.perception.geometry import keypoints_to_robot, robot_to_camera

VISIBLE_CONF = (0.93, 0.04)  # mean, sigma of a clearly visible joint's confidence
OCCLUDED_CONF = (0.05, 0.45)  # uniform range for a hidden joint
OCCLUDED_PIXEL_SIGMA = 6.0  # [px] an estimator's guess for a hidden joint


# Detection (keypoints, depth, person, appearance) is the robot stack's input type.


class RGBDCamera:
    """The robot's camera: mounted at the robot's centre, ``camera.height`` up, pitched down."""

    def __init__(self, camera: Camera, perception: Perception) -> None:
        self.camera = camera
        self.perception = perception

    def observe(
        self,
        people_world: Sequence[np.ndarray],
        robot_pose: tuple[float, float, float],
        rng: np.random.Generator,
        occluders: Occluders | None = None,
    ) -> list[Detection]:
        """Detect people whose joints (17, 3) in world coordinates are given.

        ``robot_pose`` is (x, y, heading) [m, m, rad] in the world frame.
        """
        if not people_world:
            return []
        cam, per = self.camera, self.perception
        pts = np.concatenate(people_world, axis=0)  # (P*17, 3)
        u, v, z, in_view = self._project(pts, robot_pose)
        w, h = cam.size

        n = len(pts)
        gauss = rng.standard_normal((4, n))  # depth, confidence, u, v
        unif = rng.random((2, n))  # dropout, weak-joint confidence
        depth = z + gauss[0] * per.depth_sigma * z * z
        conf = np.clip(VISIBLE_CONF[0] + VISIBLE_CONF[1] * gauss[1], 0.5, 1.0)
        weak = unif[0] < per.joint_dropout
        if occluders is not None and occluders.boxes:
            frac = self._first_hit(pts, robot_pose, occluders)
            hidden = np.isfinite(frac)
            depth = np.where(hidden, frac * z, depth)  # the occluder's depth along the ray
            weak |= hidden
        lo, hi = OCCLUDED_CONF
        conf = np.where(weak, lo + (hi - lo) * unif[1], conf)
        sigma = np.where(weak, OCCLUDED_PIXEL_SIGMA + per.pixel_sigma, per.pixel_sigma)
        u = u + gauss[2] * sigma
        v = v + gauss[3] * sigma
        u_ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        present = in_view & u_ok
        conf = np.where(present, conf, 0.0)
        u, v = np.where(present, u, np.nan), np.where(present, v, np.nan)
        depth = np.where(present & (depth > 0), depth, np.nan)

        detections = []
        for p in range(len(people_world)):
            sl = slice(p * NUM_JOINTS, (p + 1) * NUM_JOINTS)
            if int((conf[sl] >= 0.5).sum()) < per.detection_min_joints:
                continue
            kp = np.stack([u[sl], v[sl], conf[sl]], axis=-1)
            detections.append(Detection(keypoints=kp, depth=depth[sl].copy(), person=p))
        return detections

    def _project(self, pts: np.ndarray, robot_pose: tuple[float, float, float]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """World points (N, 3) [m] -> pixel u, v [px], camera depth z [m] and whether each lies in
        the image and the sensing range (no noise), all (N,)."""
        cam = self.camera
        x0, y0, yaw = robot_pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = pts[:, 0] - x0, pts[:, 1] - y0
        robot = np.stack([c * dx + s * dy, -s * dx + c * dy, pts[:, 2]], axis=-1)
        xyz = robot_to_camera(robot, cam)
        z = xyz[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = cam.fx * xyz[:, 0] / z + cam.cx
            v = cam.fy * xyz[:, 1] / z + cam.cy
        w, h = cam.size
        return u, v, z, (z > cam.min_range) & (z < cam.max_range) & (u >= 0) & (u < w) & (v >= 0) & (v < h)

    def in_image(self, joints_world: np.ndarray, robot_pose: tuple[float, float, float],
                 occluders: Occluders | None = None) -> np.ndarray:  # fmt: skip
        """Which of a person's true joints (17, 3) [m, world frame] the image holds from ``robot_pose``
        (x, y, heading) [m, m, rad]: the geometry alone, no estimator noise; with ``occluders``, a
        joint behind one of its boxes (a crop row, an obstacle) is not held, as :meth:`observe`
        hides it. (17,) bool."""
        pts = np.asarray(joints_world, dtype=float)
        held = self._project(pts, robot_pose)[3]
        if occluders is not None and occluders.boxes:
            held &= ~np.isfinite(self._first_hit(pts, robot_pose, occluders))
        return held

    def _first_hit(self, pts: np.ndarray, robot_pose: tuple[float, float, float], occluders: Occluders) -> np.ndarray:
        """Where along the ray from the camera to each point (N, 3) [m, world] an occluder box is
        first hit, as a share of the ray (N,); inf where nothing hides the point."""
        x0, y0, _ = robot_pose
        return occluders.first_hit(np.array([x0, y0, self.camera.height]), pts)


def view_through_camera(
    joints_robot_frame: np.ndarray,
    camera: Camera | None = None,
    perception: Perception | None = None,
    rng: np.random.Generator | None = None,
    occluders: Occluders | None = None,
) -> np.ndarray:
    """A clip as a robot standing at the world origin, facing +x, perceives it.

    ``joints_robot_frame`` (T, 17, 3) are true joint positions in the robot frame (x forward,
    y left, z up) [m]. Returns (T, 17, 4) robot-frame skeleton frames after the camera,
    the pose estimator's noise and deprojection; a frame where the person is not detected
    is all missing (NaN, confidence 0). Occluder boxes are given in that same frame.
    """
    camera = camera or Camera()
    perception = perception or Perception()
    rng = rng if rng is not None else np.random.default_rng(0)
    cam = RGBDCamera(camera, perception)
    joints_robot_frame = np.asarray(joints_robot_frame, dtype=float)
    if joints_robot_frame.ndim != 3 or joints_robot_frame.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"expected joints of shape (T, 17, 3), got {joints_robot_frame.shape}")
    out = np.full((len(joints_robot_frame), NUM_JOINTS, 4), np.nan)
    out[..., 3] = 0.0
    for t, joints in enumerate(joints_robot_frame):
        dets = cam.observe([joints], (0.0, 0.0, 0.0), rng, occluders)
        if dets:
            out[t] = keypoints_to_robot(dets[0].keypoints, dets[0].depth, camera)
    return out
