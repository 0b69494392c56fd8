"""The pose navigation uses: wheel odometry + IMU heading, corrected by GNSS fixes.

A constant-position Kalman filter (filterpy) on (x, y) takes the odometry displacement as
its control input and each GNSS fix as a measurement; heading comes from the IMU. The
simulator's true pose is never read here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter


@dataclass(frozen=True)
class PoseEstimate:
    """Estimated pose: x, y [m] in the local frame, heading [rad], position sigma [m]."""

    x: float
    y: float
    heading: float
    sigma: float


class Localiser:
    """Fuses odometry (v [m/s], IMU heading [rad]) with GNSS fixes (x, y [m])."""

    def __init__(self, pose: tuple[float, float, float], gnss_sigma: float,
                 odometry_sigma: float) -> None:  # fmt: skip
        kf = KalmanFilter(dim_x=2, dim_z=2, dim_u=2)
        kf.x = np.array([pose[0], pose[1]], dtype=float)
        kf.F = np.eye(2)
        kf.B = np.eye(2)
        kf.H = np.eye(2)
        kf.P = np.eye(2) * max(gnss_sigma, 0.01) ** 2
        kf.R = np.eye(2) * max(gnss_sigma, 1e-3) ** 2
        self._kf = kf
        self._odo_sigma = odometry_sigma
        self.heading = pose[2]

    def predict(self, v: float, heading: float, dt: float) -> None:
        """Dead-reckon with measured speed ``v`` and IMU ``heading`` over ``dt`` [s]."""
        mid = math.atan2(math.sin(self.heading) + math.sin(heading),
                         math.cos(self.heading) + math.cos(heading))  # fmt: skip
        step = v * dt
        q = (self._odo_sigma * abs(step)) ** 2 + 1e-6
        self._kf.predict(u=np.array([step * math.cos(mid), step * math.sin(mid)]), Q=np.eye(2) * q)
        self.heading = heading

    def correct(self, fix: tuple[float, float]) -> None:
        """Fuse one GNSS fix (local x, y [m])."""
        self._kf.update(np.asarray(fix, dtype=float))

    @property
    def pose(self) -> PoseEstimate:
        x = self._kf.x
        return PoseEstimate(float(x[0]), float(x[1]), self.heading,
                            float(math.sqrt(max(self._kf.P[0, 0], 0.0))))  # fmt: skip
