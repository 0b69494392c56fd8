"""Global planning on the occupancy grid: minimum-cost route, then a pruned polyline.

The search is scikit-image's minimum-cost-path (``skimage.graph.MCP_Geometric``, Dijkstra on
the 8-connected grid with diagonal steps weighted by √2) over the inflated cost field of
:mod:`agribot.navigation.occupancy`. The cell route is then string-pulled into a polyline
for :class:`agribot.control.path.PathTracker`: from each kept vertex the next one is the
farthest route cell whose straight segment crosses no cell costlier than the worst cell
of the route it replaces (so a shortcut never passes closer to a row than the route
did). Headland turns between rows come out of the search itself: the only way from one
alley to the next is round a row end, and the clearance term keeps that turn wide.

Large maps are searched coarse-to-fine: the cost field max-pooled 2 x 2 (a coarse cell is as
costly as its worst fine cell, so coarse free space is fine free space) gives a route whose
``corridor``-wide neighbourhood bounds the fine search. If the coarse search or the
corridor finds nothing, the full fine grid is searched, so "no path" is always the fine
grid's answer.

People (and any other moving obstacle) are passed per call as ``avoid`` discs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from skimage.graph import MCP_Geometric

from agribot.config.robot import Navigation, Robot, Safety, World
from agribot.core.world import boxes_from_world

if TYPE_CHECKING:
    from agribot.mission import Mission
from agribot.navigation.gnss import gnss_model
from agribot.navigation.occupancy import InflationConfig, OccupancyGrid

XY = tuple[float, float]


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings [m]."""

    person_radius: float = 1.3  # robot-centre keep-out round a person: R + min_gap + 0.1
    goal_snap: float = 0.3  # a goal inside the keep-out moves to the nearest free cell this close
    start_escape: float = 3.0  # a start inside the keep-out leaves by the nearest free cell this close
    prune_slack: float = 0.02  # relative cost slack a shortcut may add over the route's worst cell
    corridor: float = 3.0  # half width [m] of the fine search round the coarse route
    coarse_above: int = 40_000  # search coarse-to-fine on grids with more cells than this


@dataclass(frozen=True)
class Plan:
    """One planning result: world polyline ``path`` (N, 2) [m] or None with ``reason``."""

    path: np.ndarray | None
    cells: np.ndarray | None  # the grid route (M, 2) as (iy, ix)
    reason: str = ""
    plan_ms: float = 0.0

    @property
    def length(self) -> float:
        """Polyline length [m] (inf without a path)."""
        return path_length(self.path) if self.path is not None else math.inf


def path_length(path: np.ndarray) -> float:
    """Length [m] of a polyline (N, 2)."""
    return float(np.linalg.norm(np.diff(np.asarray(path, dtype=float), axis=0), axis=1).sum())


class GridPlanner:
    """``planner(start_xy, goal_xy, avoid=()) -> path | None`` on one world's occupancy grid.

    After a failed call ``last_failure`` says why (for the event log).
    """

    def __init__(self, grid: OccupancyGrid, config: PlannerConfig = PlannerConfig()) -> None:
        self.grid, self.config = grid, config
        self.last_failure = ""
        self.last_plan: Plan | None = None

    @classmethod
    def from_mission(cls, mission: Mission, resolution: float | None = None) -> GridPlanner:
        """The planner for a mission's map and robot (:meth:`from_config`)."""
        return cls.from_config(mission.world, mission.robot, mission.safety, mission.navigation, resolution)

    @classmethod
    def from_config(cls, world: World, robot: Robot, safety: Safety, nav: Navigation,
                    resolution: float | None = None) -> GridPlanner:  # fmt: skip
        """The planner for a map: its solid boxes, the robot's footprint, the safety margin and the
        GNSS receiver's bias (``navigation.keep_out_sigmas`` σ of it widen the keep-out)."""
        r = robot
        inflation = InflationConfig(
            half_width=r.width / 2.0, circumscribed=math.hypot(r.length, r.width) / 2.0,
            margin=safety.obstacle_margin, clearance_weight=nav.clearance_weight,
            clearance_decay=nav.clearance_decay, localisation=nav.keep_out_sigmas * gnss_model(nav).bias_sigma,
        )  # fmt: skip
        grid = OccupancyGrid.from_boxes(boxes_from_world(world), world.size,
                                        resolution or nav.grid_resolution, inflation)  # fmt: skip
        keep_out = inflation.circumscribed + safety.min_gap + 0.1
        return cls(grid, PlannerConfig(person_radius=keep_out, goal_snap=nav.arrival_tolerance))

    # ------------------------------------------------------------------ API
    def __call__(self, start: XY, goal: XY, avoid: Sequence[XY] = ()) -> np.ndarray | None:
        plan = self.plan(start, goal, avoid)
        self.last_failure = plan.reason
        self.last_plan = plan
        return plan.path

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance [m] from world points (N, 2) to the nearest static obstacle."""
        return self.grid.clearance(np.asarray(xy, dtype=float).reshape(-1, 2))

    def plan(self, start: XY, goal: XY, avoid: Sequence[XY] = ()) -> Plan:
        """Plan from ``start`` to ``goal`` [m] round the map and the ``avoid`` discs."""
        t0 = time.perf_counter()
        g, cfg = self.grid, self.config
        s_xy, g_xy = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        if not g.inside(g_xy):
            return Plan(None, None, f"the goal ({g_xy[0]:.1f}, {g_xy[1]:.1f}) m lies off the map")
        # A person standing on the start or the goal would make it unreachable; the safety
        # governor keeps the gap to them instead.
        discs = [p for p in avoid
                 if math.dist(p, start) > cfg.person_radius and math.dist(p, goal) > cfg.person_radius]  # fmt: skip
        cost = g.with_discs(discs, cfg.person_radius) if discs else g.cost
        s_cell = self._free_near(cost, g.to_cell(s_xy), cfg.start_escape)
        if s_cell is None:
            return Plan(None, None, "the robot is boxed in: no free cell within "
                                    f"{cfg.start_escape:.0f} m of it")  # fmt: skip
        g_cell = self._free_near(cost, g.to_cell(g_xy), cfg.goal_snap)
        if g_cell is None:
            what = "a person" if np.isfinite(g.cost[tuple(g.to_cell(g_xy))]) else "an obstacle"
            return Plan(None, None, f"the goal ({g_xy[0]:.1f}, {g_xy[1]:.1f}) m lies within the "
                                    f"robot's keep-out of {what}")  # fmt: skip
        cells = self._route(cost, s_cell, g_cell)
        if cells is None:
            why = (
                "people block every way"
                if discs and self._reachable(s_cell, g_cell)
                else ("it is enclosed by obstacles: no collision-free route on the map")
            )
            return Plan(None, None, f"no path to ({g_xy[0]:.1f}, {g_xy[1]:.1f}) m: {why}",
                        (time.perf_counter() - t0) * 1e3)  # fmt: skip
        path = prune_route(g.to_xy(cells), cost[cells[:, 0], cells[:, 1]], cost, g, cfg.prune_slack)
        # Exact end points: the robot's own position and the site, when they are free.
        if tuple(s_cell) == tuple(g.to_cell(s_xy)):
            path[0] = s_xy
        if tuple(g_cell) == tuple(g.to_cell(g_xy)):
            path[-1] = g_xy
        if len(path) == 1:
            path = np.stack([path[0], path[0]])
        return Plan(path, cells, "", (time.perf_counter() - t0) * 1e3)

    def shortest_length(self, start: XY, goal: XY) -> float:
        """Length [m] of the shortest collision-free polyline (no clearance preference).

        The reference for "path length against the shortest path": unit cost on every
        non-lethal cell, pruned against lethal cells only.
        """
        g = self.grid
        unit = np.where(np.isfinite(g.cost), 1.0, np.inf)
        s_cell = self._free_near(unit, g.to_cell(np.asarray(start)), self.config.start_escape)
        g_cell = self._free_near(unit, g.to_cell(np.asarray(goal)), self.config.goal_snap)
        if s_cell is None or g_cell is None:
            return math.inf
        mcp = MCP_Geometric(unit, fully_connected=True)
        costs, _ = mcp.find_costs([tuple(s_cell)], [tuple(g_cell)])
        if not np.isfinite(costs[tuple(g_cell)]):
            return math.inf
        cells = np.asarray(mcp.traceback(tuple(g_cell)), dtype=int)
        path = prune_route(g.to_xy(cells), np.ones(len(cells)), unit, g, 0.0)
        path[0], path[-1] = start, goal
        return path_length(path)

    # ------------------------------------------------------------------ helpers
    def _route(self, cost: np.ndarray, s_cell: np.ndarray, g_cell: np.ndarray) -> np.ndarray | None:
        """Minimum-cost cell route (M, 2) from ``s_cell`` to ``g_cell``, or None."""
        if cost.size > self.config.coarse_above:
            corridor = self._corridor(cost, s_cell, g_cell)
            if corridor is not None:
                rows, cols = np.nonzero(corridor.any(axis=1))[0], np.nonzero(corridor.any(axis=0))[0]
                y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1  # search its bounding box only
                window = np.where(corridor[y0:y1, x0:x1], cost[y0:y1, x0:x1], np.inf)
                offset = np.array([y0, x0])
                cells = _search(window, s_cell - offset, g_cell - offset)
                if cells is not None:
                    return cells + offset
        return _search(cost, s_cell, g_cell)

    def _corridor(self, cost: np.ndarray, s_cell: np.ndarray, g_cell: np.ndarray) -> np.ndarray | None:
        """Fine-grid mask (ny, nx) within ``corridor`` of the coarse (2 x 2) route, or None."""
        ny, nx = cost.shape
        pad = np.pad(cost, ((0, ny % 2), (0, nx % 2)), constant_values=np.inf)
        coarse = pad.reshape(pad.shape[0] // 2, 2, pad.shape[1] // 2, 2).max(axis=(1, 3))
        route = _search(coarse, s_cell // 2, g_cell // 2)
        if route is None:
            return None
        band = np.zeros(coarse.shape, dtype=bool)
        band[route[:, 0], route[:, 1]] = True
        k = max(round(self.config.corridor / (2.0 * self.grid.resolution)), 1)
        band = ndimage.binary_dilation(band, structure=np.ones((3, 3), bool), iterations=k)
        fine = np.repeat(np.repeat(band, 2, axis=0), 2, axis=1)[:ny, :nx]
        fine[tuple(s_cell)] = fine[tuple(g_cell)] = True
        return fine

    def _free_near(self, cost: np.ndarray, cell: np.ndarray, radius: float) -> np.ndarray | None:
        """``cell`` if passable, else the nearest passable cell within ``radius`` [m], else None."""
        iy, ix = int(cell[0]), int(cell[1])
        if np.isfinite(cost[iy, ix]):
            return np.array([iy, ix])
        k = math.ceil(radius / self.grid.resolution)
        y0, y1 = max(iy - k, 0), min(iy + k + 1, cost.shape[0])
        x0, x1 = max(ix - k, 0), min(ix + k + 1, cost.shape[1])
        free = np.argwhere(np.isfinite(cost[y0:y1, x0:x1]))
        if len(free) == 0:
            return None
        free += (y0, x0)
        d = np.hypot(free[:, 0] - iy, free[:, 1] - ix)
        best = int(np.argmin(d))
        return free[best] if d[best] <= k else None

    def _reachable(self, s_cell: np.ndarray, g_cell: np.ndarray) -> bool:
        """Whether the goal is reachable on the static map alone (people ignored)."""
        mcp = MCP_Geometric(self.grid.cost, fully_connected=True)
        costs, _ = mcp.find_costs([tuple(s_cell)], [tuple(g_cell)])
        return bool(np.isfinite(costs[tuple(g_cell)]))


def _search(cost: np.ndarray, s_cell: np.ndarray, g_cell: np.ndarray) -> np.ndarray | None:
    """scikit-image MCP_Geometric (8-connected Dijkstra) route (M, 2), or None if unreachable."""
    mcp = MCP_Geometric(cost, fully_connected=True)
    costs, _ = mcp.find_costs([tuple(s_cell)], [tuple(g_cell)])
    if not np.isfinite(costs[tuple(g_cell)]):
        return None
    return np.asarray(mcp.traceback(tuple(g_cell)), dtype=int)


def prune_route(points: np.ndarray, route_cost: np.ndarray, cost: np.ndarray, grid: OccupancyGrid,
                slack: float) -> np.ndarray:  # fmt: skip
    """String-pull a cell route (M, 2) [m] into a polyline (K, 2), K <= M.

    From vertex ``i`` the next vertex is a far route point ``j`` whose segment ``i -> j``
    crosses no cell costlier than ``(1 + slack)`` times the worst route cell between ``i``
    and ``j`` (and no lethal cell); segments are sampled every half cell. ``j`` is found by
    galloping (i+2, i+4, i+8, ...) to the first failure, then bisecting between the last
    success and it: O(log M) segment tests per vertex. Visibility along a route is not
    strictly monotone, so this may keep a vertex the exhaustive scan would drop, but every
    kept segment has passed the test.
    """
    m = len(points)
    if m <= 2:
        return points.copy()
    step = grid.resolution / 2.0

    def visible(i: int, j: int, worst: float) -> bool:
        seg = points[j] - points[i]
        n = math.ceil(float(np.hypot(seg[0], seg[1])) / step) + 1
        samples = points[i] + seg[None, :] * np.linspace(0.0, 1.0, n)[:, None]
        cells = grid.to_cell(samples)
        c = cost[cells[:, 0], cells[:, 1]]
        return bool(np.isfinite(c).all() and c.max() <= worst * (1.0 + slack) + 1e-9)

    keep = [0]
    i = 0
    while i < m - 1:
        worst = np.maximum.accumulate(route_cost[i:])  # worst route cell from i to each j
        good, k = i + 1, 2
        bad = m
        while True:
            j = min(i + k, m - 1)
            if visible(i, j, float(worst[j - i])):
                good = j
                if j == m - 1:
                    break
                k *= 2
            else:
                bad = j
                break
        while bad - good > 1:
            mid = (good + bad) // 2
            if visible(i, mid, float(worst[mid - i])):
                good = mid
            else:
                bad = mid
        keep.append(good)
        i = good
    return points[keep].copy()
