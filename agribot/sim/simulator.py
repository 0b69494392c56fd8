"""The simulator: field, robot, workers and sensors, stepped on the mission clock.

Deterministic for a mission seed: every random stream is spawned from one
``numpy.random.SeedSequence``. The simulator never sleeps.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from agribot.core.geodesy import LocalFrame
from agribot.core.world import Box, Occluders, boxes_from_world, boxes_in_robot_frame
from agribot.mission import Mission
from agribot.navigation.gnss import gnss_model
from agribot.perception.identity import chromaticity, part_polygons
from agribot.sim.camera import Detection, RGBDCamera
from agribot.sim.gnss import GnssReceiver
from agribot.sim.robot import RobotState, SimRobot
from agribot.sim.worker import WorkerActor, WorkerTruth

IMU_SIGMA = 0.003  # [rad]


@dataclass(frozen=True)
class Readings:
    """What the simulated sensors report at one tick (the runner turns it into the stack's
    :class:`agribot.core.sensing.SensorFrame`; no ground truth in here but each detection's person)."""

    t: float
    detections: list[Detection]
    odometry_v: float  # measured forward speed [m/s]
    imu_heading: float  # [rad]
    gnss: tuple[float, float] | None  # local (x, y) fix [m], None between fixes
    camera_fresh: bool = True  # False while the camera stalls (no new frame this tick)
    proximity: tuple[tuple[float, float], ...] = ()  # robot-frame (x, y) [m] of legs in the safety ring
    obstacles: tuple[Box, ...] = ()  # solid boxes within OBSTACLE_RANGE, robot frame (range sensing)


@dataclass(frozen=True)
class Truth:
    """Ground truth at one tick, for the recorder, the oracle and the safety monitor."""

    t: float
    robot: RobotState
    workers: list[WorkerTruth]


#: Range of the robot's obstacle sensing (lidar / depth) [m]: solid boxes within it reach the
#: governor in the robot frame, measured from where the robot really is.
OBSTACLE_RANGE = 6.0
APPEARANCE_SIGMA = 0.012  # per-frame noise of each chromaticity component


class Simulator:
    """Holds the world and advances it by ticks."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        seq = np.random.SeedSequence(mission.seed)
        s_cam, s_sensor, s_rec, *s_workers = seq.spawn(3 + len(mission.workers))
        self.rng_camera = np.random.default_rng(s_cam)
        self.rng_sensor = np.random.default_rng(s_sensor)
        self.gnss = GnssReceiver(gnss_model(mission.navigation), np.random.default_rng(s_sensor.spawn(1)[0]),
                                 self.rng_sensor)
        self.rng_recognisers = np.random.default_rng(s_rec)
        self.boxes: list[Box] = boxes_from_world(mission.world)
        self.occluders = Occluders(self.boxes)
        self.solid = Occluders([b for b in self.boxes if b.solid])
        self.robot = SimRobot(mission.robot)
        self.camera = RGBDCamera(mission.robot.camera, mission.perception)
        self.frame = LocalFrame(mission.world.origin.lat, mission.world.origin.lon)
        self.sites: dict[str, tuple[float, float]] = {
            name: self.frame.to_local(p.lat, p.lon) for name, p in mission.world.sites.items()
        }
        self.workers = [
            WorkerActor(w, np.random.default_rng(s), self._robot_xy)
            for w, s in zip(mission.workers, s_workers, strict=True)
        ]
        self.t = 0.0
        self._stall_until = -1.0
        self.rng_ring = np.random.default_rng([mission.seed, 0x41A6])  # own stream: others stay as they were
        # Clothing (top, bottom) RGB per worker and the appearance noise: streams of their own.
        self.clothing = np.random.default_rng([mission.seed, 0xC107]).uniform(0.08, 0.92, (len(self.workers), 2, 3))
        self.rng_appearance = np.random.default_rng([mission.seed, 0xA99E])
        self.truth = self._truth()

    def _robot_xy(self) -> tuple[float, float]:
        return self.robot.state.x, self.robot.state.y

    def _truth(self) -> Truth:
        return Truth(self.t, self.robot.state, [w.step(self.t) for w in self.workers])

    def sense(self) -> Readings:
        """Sensor readings at the current time."""
        s = self.robot.state
        per = self.mission.perception
        r = self.rng_sensor
        if per.stall_rate > 0.0 and self.t >= self._stall_until and float(r.random()) < per.stall_rate:
            self._stall_until = self.t + per.stall_duration
        fresh = self.t >= self._stall_until
        people = [w.joints for w in self.truth.workers]
        detections = (
            self.camera.observe(people, (s.x, s.y, s.heading), self.rng_camera, self.occluders) if fresh else []
        )
        detections = [dataclasses.replace(d, appearance=self._appearance(d)) for d in detections]
        nav = self.mission.navigation
        v_meas = s.v * (1.0 + nav.odometry_sigma * float(r.normal()))
        heading = s.heading + IMU_SIGMA * float(r.normal())
        gnss = self.gnss.fix(self.t, s.x, s.y)
        obstacles = boxes_in_robot_frame(self.solid.boxes, (s.x, s.y, s.heading), OBSTACLE_RANGE)
        return Readings(self.t, detections, v_meas, math.atan2(math.sin(heading), math.cos(heading)), gnss,
                        fresh, self._proximity(s, self.rng_ring), obstacles)  # fmt: skip

    def _appearance(self, d: Detection) -> np.ndarray:
        """The clothing descriptor (6,) a detection's image would give: chromaticity of the worker's
        top and bottom where :func:`part_polygons` finds them in her keypoints (the rule a recording's
        :func:`crop_appearance` uses), with per-frame noise of ``APPEARANCE_SIGMA`` (lighting, folds,
        the crop's edges)."""
        parts = [poly is not None for poly in part_polygons(d.keypoints)]
        noise = self.rng_appearance.normal(0.0, APPEARANCE_SIGMA, (2, 3))
        out = chromaticity(self.clothing[d.person]) + noise
        out[~np.asarray(parts)] = np.nan
        return out.reshape(-1)

    def _proximity(self, s: RobotState, r: np.random.Generator) -> tuple[tuple[float, float], ...]:
        """The safety ring: every person whose legs are within ``proximity_range`` of the robot
        centre, in the robot frame with 2 cm noise. It sees all around, unlike the camera."""
        reach = self.mission.robot.proximity_range
        if reach <= 0.0:
            return ()
        c, sn = math.cos(s.heading), math.sin(s.heading)
        out = []
        for w in self.truth.workers:
            hx, hy = (w.joints[11, :2] + w.joints[12, :2]) / 2.0
            dx, dy = hx - s.x, hy - s.y
            if dx * dx + dy * dy <= reach * reach:
                out.append((c * dx + sn * dy + 0.02 * float(r.normal()), -sn * dx + c * dy + 0.02 * float(r.normal())))
        return tuple(out)

    def step(self, v_cmd: float, w_cmd: float, dt: float) -> Truth:
        """Apply the robot command for ``dt`` [s] and advance every worker."""
        self.robot.step(v_cmd, w_cmd, dt)
        self.t = round(self.t + dt, 9)
        self.truth = self._truth()
        return self.truth

    def robot_clearance(self) -> float:
        """Smallest distance [m] from the robot's outline to any solid box (negative: collision)."""
        return self.solid.clearance(self.robot.footprint())
