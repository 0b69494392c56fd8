"""The occupancy map and the global planner: rows, enclosures, people, pruning, speed."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from agribot.core.world import Box, boxes_from_world
from agribot.mission import Mission, Obstacle, Row, World
from agribot.navbench import orchard_mission
from agribot.navigation.occupancy import InflationConfig, OccupancyGrid
from agribot.navigation.planner import GridPlanner, PlannerConfig, path_length
from agribot.navigation.route import distance_to_polyline


def _orchard(**world: object) -> Mission:
    rows = [Row.model_validate({"from": (6, y), "to": (34, y), "width": 0.8}) for y in (4, 8, 12, 16, 20)]
    return Mission(name="t", duration=1.0, world=World(size=(40, 24), rows=rows, **world))


def _sample(path: np.ndarray, step: float = 0.05) -> np.ndarray:
    pts = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(int(np.linalg.norm(b - a) / step), 1)
        pts += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.asarray(pts)


def _true_clearance(mission: Mission, pts: np.ndarray) -> float:
    return min(float(b.signed_distance(pts).min()) for b in boxes_from_world(mission.world) if b.solid)


def test_path_goes_round_the_row_ends_when_the_straight_line_crosses_rows() -> None:
    m = _orchard()
    planner = GridPlanner.from_mission(m)
    path = planner((20.0, 2.0), (14.0, 18.0))
    assert path is not None
    pts = _sample(path)
    lethal = m.robot.width / 2 + m.safety.obstacle_margin
    assert _true_clearance(m, pts) >= lethal - 0.1  # the keep-out holds, to the grid's accuracy
    assert pts[:, 0].min() < 6.0 or pts[:, 0].max() > 34.0  # through a headland
    assert np.allclose(path[0], (20.0, 2.0)) and np.allclose(path[-1], (14.0, 18.0))
    assert path_length(path) <= 1.12 * planner.shortest_length((20.0, 2.0), (14.0, 18.0))
    assert len(path) < 15  # pruned to a polyline, not a staircase of cells


def test_enclosed_site_has_no_path_and_says_why() -> None:
    walls = [Obstacle(center=c, size=s) for c, s in (((20, 12.25), (5, 0.5)), ((20, 7.75), (5, 0.5)),
                                                       ((17.75, 10), (0.5, 4)), ((22.25, 10), (0.5, 4)))]  # fmt: skip
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=walls))
    planner = GridPlanner.from_mission(m)
    assert planner((5.0, 10.0), (20.0, 10.0)) is None
    assert "enclosed" in planner.last_failure
    assert planner((5.0, 10.0), (27.0, 10.0)) is not None  # outside the pen it plans


def test_goal_inside_an_obstacle_is_refused_with_the_reason() -> None:
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=[Obstacle(center=(20, 10), size=(3, 3))]))
    planner = GridPlanner.from_mission(m)
    assert planner((5.0, 10.0), (20.0, 10.0)) is None
    assert "keep-out of an obstacle" in planner.last_failure


def test_people_are_avoided_by_their_keep_out() -> None:
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20)))
    planner = GridPlanner.from_mission(m)
    person = (15.0, 10.0)
    path = planner((3.0, 10.0), (27.0, 10.0), avoid=(person,))
    assert path is not None
    d = distance_to_polyline(np.array([person]), path)[0]
    assert d >= planner.config.person_radius - planner.grid.resolution
    assert len(planner((3.0, 10.0), (27.0, 10.0))) == 2  # without her: a straight segment


def test_start_inside_the_keep_out_leaves_by_the_nearest_free_cell() -> None:
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=[Obstacle(center=(10, 10), size=(2, 2))]))
    planner = GridPlanner.from_mission(m)
    path = planner((11.5, 10.0), (25.0, 10.0))  # 0.5 m from the box: inside the 0.65 m keep-out
    assert path is not None
    assert np.linalg.norm(path[0] - (11.5, 10.0)) < 0.6


def test_pruned_shortcuts_never_pass_closer_than_the_route() -> None:
    m = _orchard(obstacles=[Obstacle(center=(3.0, 10.0), size=(1.0, 1.0))])
    planner = GridPlanner.from_mission(m)
    plan = planner.plan((20.0, 2.0), (30.0, 18.0))
    assert plan.path is not None and plan.cells is not None
    route_clear = planner.grid.distance[plan.cells[:, 0], plan.cells[:, 1]].min()
    poly_clear = planner.clearance(_sample(plan.path)).min()
    assert poly_clear >= route_clear - planner.grid.resolution


def test_coarse_to_fine_search_matches_the_full_search() -> None:
    m = orchard_mission(size=60.0)
    fast = GridPlanner.from_mission(m)
    full = GridPlanner(fast.grid, PlannerConfig(person_radius=fast.config.person_radius, coarse_above=10**9))
    for start, goal in (((5.0, 5.0), (55.0, 55.0)), ((30.0, 12.0), (30.0, 48.0))):
        a, b = fast.plan(start, goal), full.plan(start, goal)
        assert a.path is not None and b.path is not None
        assert a.length == pytest.approx(b.length, rel=0.03)


def test_occupancy_marks_thin_and_rotated_boxes() -> None:
    boxes = [Box(5.0, 5.0, 4.0, 0.05, 1.0, yaw=math.radians(30))]  # thinner than a cell
    grid = OccupancyGrid.from_boxes(boxes, (10.0, 10.0), 0.2, InflationConfig())
    cells = grid.to_cell(np.array([[5.0, 5.0], [5.0 + 1.5 * math.cos(math.radians(30)),
                                                 5.0 + 1.5 * math.sin(math.radians(30))]]))  # fmt: skip
    assert grid.occupied[cells[:, 0], cells[:, 1]].all()
    assert not grid.occupied[grid.to_cell(np.array([5.0, 6.0]))[0], grid.to_cell(np.array([5.0, 6.0]))[1]]
    assert grid.clearance(np.array([[5.0, 7.0]]))[0] == pytest.approx(2.0 * math.cos(math.radians(30)), abs=0.2)


def test_plan_on_a_100_m_orchard_is_fast() -> None:
    """navbench holds the 100 ms target; here a loose bound that a shared CI core still meets."""
    planner = GridPlanner.from_mission(orchard_mission(), resolution=0.2)
    assert planner.grid.shape == (500, 500)
    t = time.perf_counter()
    plan = planner.plan((50.0, 12.0), (50.0, 88.0))
    assert (time.perf_counter() - t) < 0.4
    assert plan.path is not None and plan.length < 1.05 * planner.shortest_length((50.0, 12.0), (50.0, 88.0))
