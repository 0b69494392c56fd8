"""The robot stack: one step function for the simulator, recordings and live robots.

Layers (design.md; ``lint-imports`` checks them): :mod:`agribot.core` (domain facts) <- the
stack (perception, recognisers, command gate, behaviours, control, safety; model inference
only) <- adapters that make frames and take commands (:mod:`agribot.runtime` the simulator,
:mod:`agribot.replay` recordings, ``agribot.live`` a live robot) <- reports and tools.

API for an adapter::

    from agribot.stack import RobotStack, SensorFrame, StackConfig, Detection, CameraImage, Odometry

    stack = RobotStack(load_stack_config("robot.yaml"))     # agribot.mission.load_stack_config: a
    # mission file's robot/stack sections, no workers/expect/duration; or mission.stack_config()
    # a recording / live camera: RobotStack(config, pose_backend=backend, start_pose=(0, 0, 0))
    out = stack.step(SensorFrame(
        t=12.3,                                  # [s] robot clock, monotonic
        detections=(Detection(kp, depth),),      # kp (17, 3) u, v [px], conf; depth (17,) [m]
        # or: image=CameraImage(color_bgr, depth_m or None, intrinsics or None)
        odometry=Odometry(v=0.4, heading=0.1, dt=0.1),  # [m/s], IMU yaw [rad], [s]
        # or: pose=(x, y, yaw)                   # a pose estimated elsewhere, world [m], [rad]
        gnss=(x_m, y_m),                         # optional local east-north fix [m]
        operator_reset=False,                    # the deliberate e-stop reset button
    ))
    send(out.v, out.w)                           # governed command [m/s], [rad/s]
    out.mode, out.goal, out.locked, out.commands, out.decisions, out.people, out.detections
    stack.events.records                         # events.jsonl records, written by the stack

:class:`StackConfig` is the robot/stack part of a mission (map, robot, camera, perception,
recognisers, command map, gate, authority, safety, following, smoothing, navigation): no
workers, no scripts, no expectations. :class:`StackOutput` holds the governed ``(v, w)``, the
governor's interventions, the mode, the goal, the lock before and after, the commands let
through and the decisions taken on them, the people the tree saw, per-detection views
(track, depth method, distance, labels) and, with ``profile=True``, the seconds of each stage.
Each stack owns its behaviour tree under a blackboard namespace of its own: two stacks in one
process never share a mode, a lock or an e-stop latch.
"""

from agribot.core.sensing import CameraImage, Detection, Intrinsics, Odometry, SensorFrame
from agribot.stack.config import StackConfig
from agribot.stack.events import EventLog
from agribot.stack.robot_stack import STAGES, DetectionView, GroundTruth, RobotStack, StackOutput

__all__ = ["STAGES", "CameraImage", "Detection", "DetectionView", "EventLog", "GroundTruth", "Intrinsics",
           "Odometry", "RobotStack", "SensorFrame", "StackConfig", "StackOutput"]
