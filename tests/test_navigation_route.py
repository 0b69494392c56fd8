"""RouteKeeper (the logic behind NavigateTo) and the PathTracker's speed regulation."""

from __future__ import annotations

import math

import numpy as np

from agribot.control.path import PathTracker
from agribot.mission import Mission, Navigation, Obstacle, World
from agribot.navigation.localisation import PoseEstimate
from agribot.navigation.planner import GridPlanner
from agribot.navigation.route import RouteConfig, RouteKeeper


class StraightPlanner:
    """A fake planner: a straight line, or nothing while anyone is to be avoided (``strict``)."""

    def __init__(self, strict: bool = False) -> None:
        self.strict, self.last_failure, self.calls = strict, "", 0

    def __call__(self, start, goal, avoid=()):  # type: ignore[no-untyped-def]
        self.calls += 1
        if self.strict and avoid:
            self.last_failure = "people block every way"
            return None
        return np.array([start, goal], dtype=float)


def _keeper(planner: object, **cfg: float) -> RouteKeeper:
    return RouteKeeper(planner, (20.0, 0.0), RouteConfig(**cfg))  # type: ignore[arg-type]


def test_arrives_inside_the_tolerance() -> None:
    k = _keeper(StraightPlanner())
    k.start(0.0, (0.0, 0.0))
    assert k.update(0.1, (10.0, 0.0)).status == "running"
    assert k.update(0.2, (19.9, 0.0)).status == "arrived"


def test_gives_way_to_a_person_on_the_path_then_goes_on() -> None:
    k = _keeper(StraightPlanner(strict=True), give_way=2.0)
    k.start(0.0, (0.0, 0.0))
    assert k.update(0.1, (5.0, 0.0), people=[(8.0, 0.3)]).status == "waiting"
    assert k.update(0.2, (5.0, 0.0), people=[(8.0, 5.0)]).status == "waiting"  # she has just passed
    assert k.update(1.3, (5.0, 0.0), people=[(8.0, 5.0)]).status == "running"  # clear for a second


def test_a_person_behind_or_beside_does_not_block() -> None:
    k = _keeper(StraightPlanner())
    k.start(0.0, (0.0, 0.0))
    assert k.update(0.1, (5.0, 0.0), people=[(3.0, 0.2), (6.0, 2.5)]).status == "running"


def test_replans_round_a_person_who_stays_on_the_path() -> None:
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20)))
    planner = GridPlanner.from_mission(m)
    k = RouteKeeper(planner, (25.0, 10.0), RouteConfig(give_way=1.0, replan_period=0.5))
    k.start(0.0, (3.0, 10.0))
    person = [(10.0, 10.0)]
    statuses = [k.update(0.1 * i, (4.0, 10.0), person).status for i in range(1, 16)]
    assert statuses[0] == "waiting" and statuses[-1] == "running"
    assert k.plans >= 2 and len(k.path) > 2  # a detour


def test_blocked_longer_than_the_timeout_is_unreachable_with_why() -> None:
    k = _keeper(StraightPlanner(strict=True), blocked_timeout=5.0, give_way=1.0)
    k.start(0.0, (0.0, 0.0))
    steps = [k.update(0.1 * i, (5.0, 0.0), people=[(8.0, 0.0)]) for i in range(1, 70)]
    assert steps[40].status == "waiting"
    assert steps[-1].status == "unreachable"
    assert "person has blocked the path" in steps[-1].reason


def test_no_plan_is_unreachable_at_once_with_the_planners_reason() -> None:
    walls = [Obstacle(center=(20, 0.0), size=(6, 6))]
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=walls))
    k = RouteKeeper(GridPlanner.from_mission(m), (20.0, 0.0), RouteConfig())
    k.start(0.0, (3.0, 10.0))
    step = k.update(0.1, (3.0, 10.0))
    assert step.status == "unreachable" and "obstacle" in step.reason


def _tracker(**kw: object) -> PathTracker:
    return PathTracker(Navigation(), 1.2, **kw)  # type: ignore[arg-type]


def test_tracker_slows_for_a_sharp_turn_and_brakes_towards_it() -> None:
    straight = np.array([[0.0, 0.0], [20.0, 0.0]])
    corner = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 10.0]])  # a 90 degree turn 3 m ahead
    tracker = _tracker()

    def limit(path: np.ndarray, x: float) -> float:
        return tracker.speed_limit(path, PoseEstimate(x, 0.0, 0.0, 0.01), 20.0)

    assert limit(straight, 0.0) == Navigation().cruise_speed
    at_corner, before = limit(corner, 3.0), limit(corner, 2.5)
    assert at_corner < 0.75 * Navigation().cruise_speed
    assert at_corner < before < limit(corner, 0.0) + 1e-9


def test_tracker_slows_near_people_down_to_the_envelope_speed() -> None:
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.01)
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    far, _, _ = _tracker().command(path, pose, people=[(9.0, 3.0)])
    near, _, _ = _tracker().command(path, pose, people=[(1.8, 1.0)])
    assert far == Navigation().cruise_speed
    assert near <= 0.2 + 1e-9


def test_tracker_slows_near_obstacles_with_a_map() -> None:
    wall = Obstacle(center=(5, 1.0), size=(4, 0.5))
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=[wall]))
    clearance = GridPlanner.from_mission(m).clearance
    path = np.array([[0.0, 0.0], [20.0, 0.0]])
    v, _, _ = _tracker(clearance=clearance).command(path, PoseEstimate(5.0, 0.0, 0.0, 0.01))
    assert v < 0.5


def test_tracker_turns_in_place_when_the_path_is_behind() -> None:
    v, w, _ = _tracker().command(np.array([[0.0, 0.0], [-10.0, 0.0]]), PoseEstimate(0.0, 0.0, 0.0, 0.01))
    assert v == 0.0 and abs(w) > 0.5
    v, w, d = _tracker().command(np.array([[0.0, 0.0], [0.1, 0.0]]), PoseEstimate(0.0, 0.0, math.pi, 0.01))
    assert (v, w) == (0.0, 0.0) and d < 0.15  # inside the arrival aim: stop
