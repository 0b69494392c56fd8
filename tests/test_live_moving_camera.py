"""A moving camera: the recording runner tracks people in the odometry frame when frames carry the
robot's pose, and a ROS 2 bag with /odom gives its frames that pose.

The simulator drives the robot forward while it sways left and right; its camera sees a worker
standing still. With the robot's pose on each frame her track stays where she stands; taken as a
static camera she seems to walk towards the robot (the check that the test can fail).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from replay_fakes import FAKE, H, W, depth_image, indexed_frame, register_fake

from agribot.mission import Mission
from agribot.pose.base import build_backend
from agribot.replay.runner import ReplayRunner
from agribot.sim.simulator import Simulator
from agribot.sources.base import Frame, Intrinsics

STANDS_AT = (6.0, 0.4)  # [m] the worker, world frame


def driving_mission() -> Mission:
    return Mission.model_validate({
        "name": "moving_camera", "seed": 3, "duration": 6.0,
        "robot": {"pose": [0.0, 0.0, 0.0], "camera": {"pitch_deg": 10, "fx": 615.0, "fy": 615.0}},
        "workers": [{"id": "ana", "height": 1.7, "pose": [*STANDS_AT, 3.14159], "script": [{"stand": 10}]}],
        "perception": {"pixel_sigma": 0.0, "depth_sigma": 0.0, "joint_dropout": 0.0},
    })  # fmt: skip


def drive(mission: Mission) -> list[tuple[list[np.ndarray], list[np.ndarray], tuple[float, float, float]]]:
    """Per 0.1 s: the detections' keypoints, depths and the robot's pose (0.5 m/s, swaying ±0.25 rad/s)."""
    sim = Simulator(mission)
    out = []
    while sim.t < mission.duration - 1e-9:
        dets = sim.sense().detections
        s = sim.robot.state
        out.append(([d.keypoints.copy() for d in dets], [d.depth.copy() for d in dets], (s.x, s.y, s.heading)))
        sim.step(0.5, 0.25 * math.sin(1.5 * sim.t), mission.tick)
    return out


@pytest.fixture(scope="module")
def drove() -> list:
    return drive(driving_mission())


def _track_positions(drove: list, with_pose: bool) -> tuple[np.ndarray, float]:
    register_fake([kp for kp, _, _ in drove])
    runner = ReplayRunner(driving_mission(), None, build_backend(FAKE))  # type: ignore[arg-type]
    intr = Intrinsics(615.0, 615.0, W / 2, H / 2, W, H)
    positions = []
    for i, (kp, d, pose) in enumerate(drove):
        frame = Frame(t=i * 0.1, index=i, color=indexed_frame(i), depth=depth_image(kp, d), intrinsics=intr,
                      pose=pose if with_pose else None)  # fmt: skip
        runner.tick(frame)
        tracks = runner.tracker.confirmed()
        if tracks and i > 10:
            positions.append(tracks[0].position.copy())
    heading = drove[-1][2][2]
    return np.array(positions), heading


def test_a_standing_worker_stays_put_in_the_odometry_frame_while_the_robot_drives(drove: list) -> None:
    assert drove[-1][2][0] > 2.0  # the robot drove more than 2 m
    positions, _ = _track_positions(drove, with_pose=True)
    assert len(positions) > 30
    err = np.hypot(positions[:, 0] - STANDS_AT[0], positions[:, 1] - STANDS_AT[1])
    assert err.max() < 0.25, f"her track wandered {err.max():.2f} m"
    static, _ = _track_positions(drove, with_pose=False)
    # as a static camera she would have come 2+ m closer to where the robot started
    assert static[-1][0] < STANDS_AT[0] - 1.5


def test_a_ros2_bag_with_odometry_gives_each_frame_the_robots_pose(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer

    from agribot.live.messages import image_msg, odometry_msg, serialize
    from agribot.sources.odometry import PlanarPose
    from agribot.sources.rosbag import RosBagSource

    t0 = 1_700_000_000 * 10**9
    with Writer(tmp_path / "bag", version=9) as w:
        from agribot.live.messages import typestore

        ts = typestore()
        c = w.add_connection("/camera/color/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        o = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for i in range(41):  # odometry at 40 Hz over 1 s: x = 0.5 t, heading = 0.2 t
            st = t0 + i * 25_000_000
            w.write(o, st, serialize(odometry_msg(st, PlanarPose(0.5 * i * 0.025, 0.0, 0.2 * i * 0.025))))
            if i % 4 == 1:  # colour at 10 Hz, between odometry stamps
                img = np.full((8, 8, 3), i, np.uint8)
                w.write(c, st + 5_000_000, serialize(image_msg(st + 5_000_000, img, "bgr8")))
    src = RosBagSource(tmp_path / "bag")
    frames = list(src)
    src.close()
    assert src.has_odometry and len(frames) == 10
    for f in frames:
        t_abs = f.t + 0.030  # [s] since the first odometry: the first image is 30 ms after it
        assert f.pose is not None
        assert math.isclose(f.pose[0], 0.5 * t_abs, abs_tol=1e-6)  # interpolated between odometry stamps
        assert math.isclose(f.pose[2], 0.2 * t_abs, abs_tol=1e-6)


def _still_frames(n: int, pose_of: Any) -> list[Frame]:
    return [Frame(t=i * 0.1, index=i, color=indexed_frame(i), pose=pose_of(i)) for i in range(n)]


def test_gnss_fixes_correct_the_odometry_pose_when_fusion_is_on() -> None:
    from agribot.core.geodesy import LocalFrame
    from agribot.live.brain import StackBrain
    from agribot.live.messages import Fix

    mission = driving_mission()
    origin = mission.world.origin
    lat, lon = LocalFrame(origin.lat, origin.lon).to_geodetic(2.0, 1.0)  # the receiver says (2, 1) m east-north
    fix = Fix(0, lat, lon, 0.0, True)
    odometry_only = StackBrain(mission)
    fused = StackBrain(mission, localisation="odometry_gnss")
    for f in _still_frames(15, lambda i: (0.0, 0.0, 0.0)):  # odometry: standing at its origin
        a = odometry_only.step(f, [], False, fix)
        b = fused.step(f, [], False, fix)
    assert a.pose == (0.0, 0.0, 0.0)  # fixes are not used without fusion
    assert math.hypot(b.pose[0] - 2.0, b.pose[1] - 1.0) < 0.1  # the filter took the receiver's position


def test_fused_odometry_turns_the_odom_frame_into_east_north() -> None:
    from agribot.live.brain import StackBrain

    brain = StackBrain(driving_mission(), localisation="odometry_gnss", odom_heading_deg=90.0)  # odom x = north
    for f in _still_frames(11, lambda i: (0.05 * i, 0.0, 0.0)):  # 0.5 m/s along odom x for 1 s
        out = brain.step(f, [], False)
    assert abs(out.pose[0]) < 0.02 and abs(out.pose[1] - 0.5) < 0.02 and abs(out.pose[2] - math.pi / 2) < 1e-6
