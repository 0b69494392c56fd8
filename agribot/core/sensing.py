"""What one sensor frame carries into the robot stack (:class:`agribot.stack.RobotStack`).

A frame is the robot's view at one instant, from whatever produced it (the simulator, a
recording, a live robot): people either already detected (:class:`Detection`, keypoints with
per-keypoint depth) or as a camera image with optional aligned depth (:class:`CameraImage`)
for the stack's pose backend; wheel odometry with the IMU heading (:class:`Odometry`) or an
externally estimated pose; an optional GNSS fix; the safety ring's returns. No ground truth
crosses here except :attr:`Detection.person`, which only the simulator fills (scoring).

Frames: *world* is the local east-north plane [m] anchored at the map's geodetic origin,
*robot* is X forward, Y left [m] from the robot's centre, *image* is u right, v down [px].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from agribot.core.world import Box

#: Horizontal field of view assumed for plain video without camera intrinsics [deg]: a
#: typical webcam or phone main camera (60-70 deg); the intrinsics follow from the width.
DEFAULT_HFOV_DEG = 65.0


class PinholeCamera(Protocol):
    """Anything with pinhole intrinsics [px] and an image size (w, h) [px] (a mission's ``camera:``)."""

    fx: float
    fy: float
    cx: float
    cy: float
    size: tuple[int, int]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of the colour image: focal lengths and principal point [px], size [px]."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float = DEFAULT_HFOV_DEG) -> Intrinsics:
        """Square pixels, centred principal point, fx = (W / 2) / tan(hfov / 2)."""
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(f, f, width / 2.0, height / 2.0, int(width), int(height))

    @classmethod
    def of_camera(cls, cam: PinholeCamera) -> Intrinsics:
        """The intrinsics of a camera block (a mission's ``robot.camera``)."""
        return cls(cam.fx, cam.fy, cam.cx, cam.cy, int(cam.size[0]), int(cam.size[1]))

    def scaled_to(self, width: int, height: int) -> Intrinsics:
        """The same camera at another image size (a resized stream)."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, int(width), int(height))


@dataclass(frozen=True)
class Detection:
    """One person as a pose estimator with a depth camera reports them.

    ``keypoints`` (17, 3): u, v [px], confidence; NaN u, v for joints not in the image.
    ``depth`` (17,) [m] along the optical axis at each keypoint (NaN without a return).
    ``person`` is ground truth (the simulator's index of who this is, for scoring only; -1
    elsewhere): the stack never decides anything from it. ``appearance`` (6,): clothing
    chromaticity of the torso and legs (:mod:`agribot.perception.identity`), NaN for a part
    not seen; None if not measured.
    """

    keypoints: np.ndarray
    depth: np.ndarray
    person: int = -1
    appearance: np.ndarray | None = None


@dataclass(frozen=True)
class CameraImage:
    """A camera image for the stack's pose backend: ``color`` (H, W, 3) uint8 BGR, ``depth``
    (H, W) float32 [m] aligned to it pixel for pixel (0 or NaN: no return) or None, and the
    colour camera's ``intrinsics`` (None: unknown; the stack's camera block or a default field
    of view is used)."""

    color: np.ndarray
    depth: np.ndarray | None = None
    intrinsics: Intrinsics | None = None


@dataclass(frozen=True)
class Odometry:
    """Dead-reckoning input: forward speed ``v`` [m/s] measured by the wheels over the last
    ``dt`` [s] and the IMU's world ``heading`` [rad] (yaw, counter-clockwise from east)."""

    v: float
    heading: float
    dt: float


@dataclass(frozen=True)
class SensorFrame:
    """Everything the robot senses at time ``t`` [s] (the robot's clock, monotonic).

    People: ``detections`` (already found, simulator or an upstream detector) or ``image``
    (the stack runs its pose backend and samples or estimates depth) -- one of the two, or
    neither while the camera gave nothing new (``camera_fresh`` False: a stalled camera says
    nothing, not "nobody is there"). Pose: ``odometry`` feeds the stack's localiser, corrected
    by a ``gnss`` fix (local x, y [m]) when one arrived; ``pose`` (x, y [m], yaw [rad], world)
    instead hands in a pose estimated elsewhere (a live robot's own localisation); with
    neither, the pose is held (a static camera). ``proximity``: robot-frame (x, y) [m] of the
    360-degree safety ring's returns. ``obstacles``: solid boxes the robot's range sensors see,
    in the robot frame (:func:`agribot.core.world.boxes_in_robot_frame`); the safety governor
    checks them instead of the map at the *estimated* pose, so a localisation error cannot
    drive the robot into a wall (None: no range sensing, the map is used). ``operator_reset``:
    the deliberate emergency-stop reset was pressed. ``dt`` [s]: the control period the
    command will act for (None: the time since the previous frame, the nominal tick on the first).
    """

    t: float
    detections: tuple[Detection, ...] | None = None
    image: CameraImage | None = None
    odometry: Odometry | None = None
    gnss: tuple[float, float] | None = None
    pose: tuple[float, float, float] | None = None
    proximity: tuple[tuple[float, float], ...] = ()
    obstacles: tuple[Box, ...] | None = None
    camera_fresh: bool = True
    operator_reset: bool = False
    dt: float | None = None

    def __post_init__(self) -> None:
        if self.detections is not None and self.image is not None:
            raise ValueError("a sensor frame carries detections or an image, not both")
