"""The navigation map: an occupancy grid of the mission world and its clearance/cost fields.

Grid convention: cell ``[iy, ix]`` covers east ``[ix·r, (ix+1)·r)`` and north
``[iy·r, (iy+1)·r)`` [m] of the mission's local frame, ``r`` the resolution [m]; the grid
spans ``world.size``. Static obstacles are the solid boxes of the world (crop rows and
obstacles; foliage zones hide people but do not block). Moving people are added per plan
as discs (:meth:`OccupancyGrid.with_discs`).

Inflation by the robot's footprint (half width ``b``, circumscribed radius ``R``, the
safety envelope's ``obstacle_margin`` ``m``) and the localisation error the filter cannot
remove (``e`` = k σ_bias of the GNSS receiver: centimetres with RTK, metres with standard
GPS), with ``d`` the distance [m] from a cell centre to the nearest obstacle cell:

    cost(d) = inf                                     if d < b + m + e   (lethal)
    cost(d) = 1 + w · exp(-(d - (b + m + e)) / λ)     otherwise

so a path keeps at least ``m`` between the robot's side and a row when it is aligned with
it (even ``e`` off its estimated pose), and prefers the middle of the alley and wide turns
round row ends (the ``w``/``λ`` term, ``clearance_weight``/``clearance_decay``). With
standard GPS the alleys of an orchard close: the planner then refuses rather than drives
the robot into a row on a metre-level fix.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from agribot.core.world import Box


@dataclass(frozen=True)
class InflationConfig:
    """How obstacles are grown for planning [m]; see the module docstring."""

    half_width: float = 0.35  # b: robot half width [m]
    circumscribed: float = 0.69  # R: robot circumscribed radius [m]
    margin: float = 0.3  # m: the safety envelope's obstacle margin [m]
    clearance_weight: float = 2.0  # w: extra cost at the lethal boundary (x free-space cost)
    clearance_decay: float = 0.4  # λ [m]
    localisation: float = 0.0  # e: localisation error allowance [m]

    @property
    def lethal(self) -> float:
        """Centre-to-obstacle distance [m] below which a cell is impassable."""
        return self.half_width + self.margin + self.localisation


class OccupancyGrid:
    """Static occupancy, distance-to-obstacle and planning cost of one world.

    Shapes: ``occupied``, ``distance``, ``cost`` are (ny, nx); ``distance`` in [m].
    """

    def __init__(self, occupied: np.ndarray, resolution: float, inflation: InflationConfig) -> None:
        self.occupied = np.asarray(occupied, dtype=bool)
        self.resolution = float(resolution)
        self.inflation = inflation
        self.shape = self.occupied.shape
        if self.occupied.any():
            self.distance = ndimage.distance_transform_edt(~self.occupied) * self.resolution
        else:
            self.distance = np.full(self.shape, np.inf)
        self.cost = cost_from_distance(self.distance, inflation)

    @classmethod
    def from_boxes(cls, boxes: Sequence[Box], size: tuple[float, float], resolution: float,
                   inflation: InflationConfig) -> OccupancyGrid:  # fmt: skip
        """Rasterise the solid ``boxes`` over a ``size`` (east, north) [m] world.

        A cell is occupied when its centre lies within half a cell of a box, so boxes thinner
        than a cell still block.
        """
        nx = max(math.ceil(size[0] / resolution), 1)
        ny = max(math.ceil(size[1] / resolution), 1)
        occ = np.zeros((ny, nx), dtype=bool)
        for b in boxes:
            if not b.solid:
                continue
            c, s = abs(math.cos(b.yaw)), abs(math.sin(b.yaw))
            ex = (c * b.length + s * b.width) / 2.0 + resolution  # axis-aligned half extents [m]
            ey = (s * b.length + c * b.width) / 2.0 + resolution
            ix0, ix1 = _span(b.cx - ex, b.cx + ex, resolution, nx)
            iy0, iy1 = _span(b.cy - ey, b.cy + ey, resolution, ny)
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            xs = (np.arange(ix0, ix1) + 0.5) * resolution
            ys = (np.arange(iy0, iy1) + 0.5) * resolution
            gx, gy = np.meshgrid(xs, ys)
            sd = b.signed_distance(np.stack([gx, gy], axis=-1))
            occ[iy0:iy1, ix0:ix1] |= sd <= resolution / 2.0
        return cls(occ, resolution, inflation)

    # ------------------------------------------------------------------ coordinates
    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) [m] -> integer cells (..., 2) as (iy, ix), clipped to the grid."""
        xy = np.asarray(xy, dtype=float)
        ix = np.clip(np.floor(xy[..., 0] / self.resolution), 0, self.shape[1] - 1).astype(int)
        iy = np.clip(np.floor(xy[..., 1] / self.resolution), 0, self.shape[0] - 1).astype(int)
        return np.stack([iy, ix], axis=-1)

    def to_xy(self, cells: np.ndarray) -> np.ndarray:
        """Cells (..., 2) as (iy, ix) -> their centres (..., 2) [m]."""
        cells = np.asarray(cells, dtype=float)
        return np.stack([(cells[..., 1] + 0.5) * self.resolution, (cells[..., 0] + 0.5) * self.resolution], -1)

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """Whether world points (..., 2) lie on the grid."""
        xy = np.asarray(xy, dtype=float)
        w, h = self.shape[1] * self.resolution, self.shape[0] * self.resolution
        return (xy[..., 0] >= 0) & (xy[..., 0] < w) & (xy[..., 1] >= 0) & (xy[..., 1] < h)

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance [m] from world points (..., 2) to the nearest static obstacle.

        Bilinear in the distance field between cell centres; a lower bound of the true
        distance to within a few centimetres (occupied cells reach half a cell past a box).
        """
        xy = np.asarray(xy, dtype=float)
        r = self.resolution
        fx = np.clip(xy[..., 0] / r - 0.5, 0.0, self.shape[1] - 1.0)
        fy = np.clip(xy[..., 1] / r - 0.5, 0.0, self.shape[0] - 1.0)
        x0 = np.minimum(fx.astype(int), self.shape[1] - 2) if self.shape[1] > 1 else np.zeros_like(fx, int)
        y0 = np.minimum(fy.astype(int), self.shape[0] - 2) if self.shape[0] > 1 else np.zeros_like(fy, int)
        x1, y1 = np.minimum(x0 + 1, self.shape[1] - 1), np.minimum(y0 + 1, self.shape[0] - 1)
        tx, ty = fx - x0, fy - y0
        d = self.distance
        if not np.isfinite(d).all():
            return np.full(fx.shape, np.inf)
        return ((1 - ty) * ((1 - tx) * d[y0, x0] + tx * d[y0, x1])
                + ty * ((1 - tx) * d[y1, x0] + tx * d[y1, x1]))  # fmt: skip

    # ------------------------------------------------------------------ people
    def with_discs(self, centres: Sequence[tuple[float, float]], radius: float) -> np.ndarray:
        """A copy of the cost field with discs of ``radius`` [m] round ``centres`` made lethal.

        Used for people (and any other moving obstacle) at planning time; the static map is
        left untouched.
        """
        cost = self.cost.copy()
        r = self.resolution
        for cx, cy in centres:
            ix0, ix1 = _span(cx - radius, cx + radius, r, self.shape[1])
            iy0, iy1 = _span(cy - radius, cy + radius, r, self.shape[0])
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            xs = (np.arange(ix0, ix1) + 0.5) * r - cx
            ys = (np.arange(iy0, iy1) + 0.5) * r - cy
            inside = xs[None, :] ** 2 + ys[:, None] ** 2 < radius**2
            cost[iy0:iy1, ix0:ix1][inside] = np.inf
        return cost


def cost_from_distance(distance: np.ndarray, inflation: InflationConfig) -> np.ndarray:
    """The planning cost per cell (module docstring) from obstacle distance [m]; inf = lethal."""
    excess = distance - inflation.lethal
    with np.errstate(over="ignore"):
        cost = 1.0 + inflation.clearance_weight * np.exp(-np.maximum(excess, 0.0) / inflation.clearance_decay)
    cost[excess < 0.0] = np.inf
    return cost


def _span(lo: float, hi: float, resolution: float, n: int) -> tuple[int, int]:
    """Cell index range [i0, i1) covering world interval [lo, hi] [m], clipped to 0..n."""
    return max(math.floor(lo / resolution), 0), min(math.ceil(hi / resolution), n)
