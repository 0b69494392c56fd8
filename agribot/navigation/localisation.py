"""The pose navigation uses: wheel odometry + IMU heading, corrected by GNSS fixes.

A constant-position Kalman filter (filterpy) on (x, y) takes the odometry displacement as
its control input and each GNSS fix as a measurement; heading comes from the IMU. The
simulator's true pose is never read here.

Between fixes (and through GNSS outages) the pose is dead-reckoned and its covariance grows
with the distance driven: Q = (σ_odo · |Δs|)² I + 10⁻⁶ I per tick [m²]. A fix whose
innovation fails a χ² gate (2 dof, ``gate`` = 13.8, i.e. p < 0.001) is rejected as an
outlier (multipath), unless ``max_rejects`` have been rejected in a row -- then the filter
inflates its covariance and trusts the receiver again rather than dead-reckoning away from
it for ever.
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
                 odometry_sigma: float, gate: float = 13.8, max_rejects: int = 5) -> None:  # fmt: skip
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
        self.gate, self.max_rejects = gate, max_rejects
        self.rejects = 0  # consecutive fixes rejected by the gate
        self.fixes_used = 0
        self.fixes_rejected = 0

    def predict(self, v: float, heading: float, dt: float) -> None:
        """Dead-reckon with measured speed ``v`` and IMU ``heading`` over ``dt`` [s]."""
        mid = math.atan2(math.sin(self.heading) + math.sin(heading),
                         math.cos(self.heading) + math.cos(heading))  # fmt: skip
        step = v * dt
        q = (self._odo_sigma * abs(step)) ** 2 + 1e-6
        self._kf.predict(u=np.array([step * math.cos(mid), step * math.sin(mid)]), Q=np.eye(2) * q)
        self.heading = heading

    def correct(self, fix: tuple[float, float]) -> bool:
        """Fuse one GNSS fix (local x, y [m]); False when the χ² gate rejected it."""
        z = np.asarray(fix, dtype=float)
        kf = self._kf
        innovation = z - kf.H @ kf.x
        s = kf.H @ kf.P @ kf.H.T + kf.R
        d2 = float(innovation @ np.linalg.solve(s, innovation))
        if d2 > self.gate and self.rejects < self.max_rejects:
            self.rejects += 1
            self.fixes_rejected += 1
            return False
        if d2 > self.gate:  # the receiver has stayed away: the filter, not it, is wrong
            kf.P = kf.P + kf.R * 100.0
        self.rejects = 0
        self.fixes_used += 1
        kf.update(z)
        return True

    @property
    def pose(self) -> PoseEstimate:
        x = self._kf.x
        return PoseEstimate(float(x[0]), float(x[1]), self.heading,
                            float(math.sqrt(max(self._kf.P[0, 0], 0.0))))  # fmt: skip
