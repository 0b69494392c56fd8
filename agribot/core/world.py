"""The map: crop rows, obstacles and foliage as oriented boxes, with ray and distance tests,
and the robot's rectangular outline.

World frame: x east, y north, z up [m], anchored at the map's geodetic origin. The simulator
renders with it, the planner and the safety governor plan and check against it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class _RowSpec(Protocol):
    start: tuple[float, float]
    to: tuple[float, float]
    width: float
    height: float


class _ObstacleSpec(Protocol):
    center: tuple[float, float]
    size: tuple[float, float]
    height: float
    yaw_deg: float


class _ZoneSpec(Protocol):
    center: tuple[float, float]
    size: tuple[float, float]
    height: float


class WorldSpec(Protocol):
    """What the map is built from (a mission's ``world:`` block): rows, obstacles, foliage zones."""

    @property
    def rows(self) -> Sequence[_RowSpec]: ...
    @property
    def obstacles(self) -> Sequence[_ObstacleSpec]: ...
    @property
    def occlusion_zones(self) -> Sequence[_ZoneSpec]: ...


@dataclass(frozen=True)
class Box:
    """An oriented box on the ground: centre (cx, cy) [m], ``length`` along its own x axis,
    ``width`` along its y, ``height`` [m], ``yaw`` [rad]. ``solid`` boxes block the robot and
    people; non-solid ones (foliage) only hide what is behind them.
    """

    cx: float
    cy: float
    length: float
    width: float
    height: float
    yaw: float = 0.0
    solid: bool = True

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        """World (N, 2) points -> the box's frame (N, 2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(xy, dtype=float) - (self.cx, self.cy)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def signed_distance(self, xy: np.ndarray) -> np.ndarray:
        """2D signed distance [m] from points (N, 2) to the footprint (negative inside)."""
        local = np.abs(self.to_local(xy)) - (self.length / 2.0, self.width / 2.0)
        outside = np.linalg.norm(np.maximum(local, 0.0), axis=-1)
        inside = np.minimum(np.max(local, axis=-1), 0.0)
        return outside + inside


def boxes_from_world(world: WorldSpec) -> list[Box]:
    """Every crop row, obstacle and occlusion zone of a map as a :class:`Box`."""
    boxes: list[Box] = []
    for row in world.rows:
        (x0, y0), (x1, y1) = row.start, row.to
        boxes.append(
            Box((x0 + x1) / 2, (y0 + y1) / 2, math.hypot(x1 - x0, y1 - y0),
                row.width, row.height, math.atan2(y1 - y0, x1 - x0))
        )  # fmt: skip
    for ob in world.obstacles:
        boxes.append(Box(ob.center[0], ob.center[1], ob.size[0], ob.size[1], ob.height,
                         math.radians(ob.yaw_deg)))  # fmt: skip
    for zone in world.occlusion_zones:
        boxes.append(Box(zone.center[0], zone.center[1], zone.size[0], zone.size[1],
                         zone.height, 0.0, solid=False))  # fmt: skip
    return boxes


def boxes_in_robot_frame(boxes: Sequence[Box], pose: tuple[float, float, float],
                         reach: float) -> tuple[Box, ...]:  # fmt: skip
    """The solid ``boxes`` whose nearest side is within ``reach`` [m] of a robot at ``pose``
    (world x, y [m], heading [rad]), re-expressed in that robot's frame (x forward, y left): what
    a range sensor on the robot (lidar, bumper ring, depth camera) reports, whatever the
    robot's localisation believes."""
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    here = np.array([[x, y]])
    out = []
    for b in boxes:
        if not b.solid or float(b.signed_distance(here)[0]) > reach:
            continue
        dx, dy = b.cx - x, b.cy - y
        out.append(Box(c * dx + s * dy, -s * dx + c * dy, b.length, b.width, b.height, b.yaw - h, solid=True))
    return tuple(out)


class Occluders:
    """Ray tests of camera -> joint sight lines against a set of boxes (vectorised)."""

    def __init__(self, boxes: Sequence[Box]) -> None:
        self.boxes = tuple(boxes)
        n = len(self.boxes)
        self._centre = np.array([(b.cx, b.cy) for b in self.boxes]).reshape(n, 2)
        self._cos = np.array([math.cos(b.yaw) for b in self.boxes])
        self._sin = np.array([math.sin(b.yaw) for b in self.boxes])
        self._half = np.array([(b.length / 2, b.width / 2) for b in self.boxes]).reshape(n, 2)
        self._height = np.array([b.height for b in self.boxes])
        self._solid = np.array([b.solid for b in self.boxes], dtype=bool)

    def first_hit(self, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Fraction along each ray origin -> point where the first box is entered.

        ``origin`` (3,), ``points`` (N, 3) world [m]. Returns (N,) in [0, 1) for a ray that a
        box cuts before it reaches its point, and ``inf`` for a clear line of sight.
        """
        points = np.asarray(points, dtype=float)
        if not self.boxes or len(points) == 0:
            return np.full(len(points), np.inf)
        o = origin[None, :2] - self._centre  # (B, 2)
        d = points[None, :, :2] - origin[None, None, :2]  # (1, N, 2)
        c, s = self._cos[:, None], self._sin[:, None]
        nb, npt = len(self.boxes), len(points)
        # Slab test on all three axes at once: arrays shaped (3, B, N).
        o3 = np.empty((3, nb, 1))
        o3[0] = c * o[:, 0:1] + s * o[:, 1:2]
        o3[1] = -s * o[:, 0:1] + c * o[:, 1:2]
        o3[2] = origin[2]
        d3 = np.empty((3, nb, npt))
        d3[0] = c * d[..., 0] + s * d[..., 1]
        d3[1] = -s * d[..., 0] + c * d[..., 1]
        d3[2] = points[None, :, 2] - origin[2]
        lo3 = np.stack([-self._half[:, 0:1], -self._half[:, 1:2], np.zeros((nb, 1))])
        hi3 = np.stack([self._half[:, 0:1], self._half[:, 1:2], self._height[:, None]])
        parallel = np.abs(d3) < 1e-12
        safe = np.where(parallel, 1.0, d3)
        t1, t2 = (lo3 - o3) / safe, (hi3 - o3) / safe
        inside = (o3 >= lo3) & (o3 <= hi3)
        t_lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
        t_hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
        enter = np.maximum(t_lo.max(axis=0), 0.0)
        leave = np.minimum(t_hi.min(axis=0), 1.0)
        hit = (enter < leave) & (enter < 0.999)
        frac = np.where(hit, enter, np.inf)
        return frac.min(axis=0)

    def clearance(self, xy: np.ndarray, solid_only: bool = True) -> float:
        """Smallest signed distance [m] from points (N, 2) to any (solid) box; inf if none.

        Vectorised over boxes and points: one pass of array operations whatever their count.
        """
        sel = self._solid if solid_only else np.ones(len(self.boxes), dtype=bool)
        if not sel.any():
            return math.inf
        xy = np.asarray(xy, dtype=float)
        d = xy[None, :, :] - self._centre[sel, None, :]  # (B, N, 2)
        c, s = self._cos[sel, None], self._sin[sel, None]
        lx = np.abs(c * d[..., 0] + s * d[..., 1]) - self._half[sel, 0:1]
        ly = np.abs(-s * d[..., 0] + c * d[..., 1]) - self._half[sel, 1:2]
        outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        inside = np.minimum(np.maximum(lx, ly), 0.0)
        return float((outside + inside).min())


def outline_points(length: float, width: float, samples: int = 3) -> np.ndarray:
    """Points on a ``length`` x ``width`` [m] rectangle centred at the origin (x forward): the
    robot's outline in its own frame, shape (2 (samples + 2) + 2 samples, 2)."""
    half_l, half_w = length / 2.0, width / 2.0
    xs = np.linspace(-half_l, half_l, samples + 2)
    ys = np.linspace(-half_w, half_w, samples)
    return np.concatenate([
        np.stack([xs, np.full_like(xs, half_w)], 1),
        np.stack([xs, np.full_like(xs, -half_w)], 1),
        np.stack([np.full_like(ys, half_l), ys], 1),
        np.stack([np.full_like(ys, -half_l), ys], 1),
    ])  # fmt: skip
