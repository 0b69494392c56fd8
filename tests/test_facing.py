"""Turning to face the locked worker while holding for her: the tree ticked with fake recogniser outputs."""

from __future__ import annotations

import math

import pytest

from agribot.core.contracts import CommandEvent, Goal, Person, Snapshot
from agribot.core.vocabulary import Mode
from agribot.mission import Mission, Obstacle, World
from agribot.navigation.planner import GridPlanner
from behaviours.facing import Facing, turn_rate
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, snapshot_writer, tree_reader

LOCKED, OTHER = 1, 2
FACING = Facing()


class World2D:
    """A tree, a robot pose and people at fixed world positions; ``tick`` integrates the turn."""

    def __init__(self, people: dict[int, tuple[float, float]], config: TreeConfig | None = None,
                 pose: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:  # fmt: skip
        self.tree = create_tree(config or TreeConfig())
        self.writer, self.reader = snapshot_writer(), tree_reader()
        self.t, self.pose, self.people = 0.0, pose, dict(people)
        self.hidden: set[int] = set()  # tracked (coasting) but not in this tick's people
        self.nearby: tuple[tuple[float, float], ...] = ()  # robot frame: the proximity ring only

    def bearing(self, track: int) -> float:
        x, y, h = self.pose
        wx, wy = self.people[track]
        b = math.atan2(wy - y, wx - x) - h
        return math.atan2(math.sin(b), math.cos(b))

    def tick(self, command: str | None = None, track: int = LOCKED, reset: bool = False) -> None:
        x, y, h = self.pose
        c, s = math.cos(h), math.sin(h)
        seen = tuple(Person(tid, c * (wx - x) + s * (wy - y), -s * (wx - x) + c * (wy - y), True)
                     for tid, (wx, wy) in self.people.items() if tid not in self.hidden)  # fmt: skip
        cmds = () if command is None else (CommandEvent(track, "g", command, self.t, 0.95),)
        self.writer.snapshot = Snapshot(t=self.t, pose=self.pose, commands=cmds, people=seen,
                                        known_tracks=frozenset(self.people), track_positions=dict(self.people),
                                        sites={"site": (30.0, 0.0)}, target_site="site",
                                        operator_reset=reset, nearby=self.nearby)  # fmt: skip
        self.tree.tick()
        goal = self.reader.goal
        if goal.kind == "velocity":  # the robot turns as asked (perfect actuation)
            self.pose = (x + goal.v * 0.1 * c, y + goal.v * 0.1 * s, h + goal.w * 0.1)
        self.t += 0.1

    @property
    def goal(self) -> Goal:
        return self.reader.goal


def test_locked_robot_turns_in_place_towards_the_worker_and_stops_facing_her() -> None:
    w = World2D({LOCKED: (3.0, 2.5)})  # 40 deg to the left
    w.tick("lock")
    assert w.reader.mode is Mode.LOCKED
    assert w.goal.kind == "velocity" and w.goal.v == 0.0 and 0.0 < w.goal.w <= FACING.max_rate
    rates = []
    for _ in range(60):
        w.tick()
        rates.append(w.goal.w)
        assert w.goal.v == 0.0  # never any forward motion
        if w.goal.kind == "stop":
            break
    assert w.goal.kind == "stop" and "waiting for the locked worker" in w.goal.reason
    assert abs(w.bearing(LOCKED)) <= FACING.stop
    assert all(abs(r) <= FACING.max_rate for r in rates)
    assert rates[0] > rates[-2] > 0.0  # slows as the bearing closes; never reverses
    for _ in range(10):  # and then holds still
        w.tick()
        assert w.goal.kind == "stop"


def test_turns_right_for_a_worker_on_the_right_and_faces_one_behind_it() -> None:
    w = World2D({LOCKED: (2.0, -2.0)})
    w.tick("lock")
    assert w.goal.w < 0.0
    behind = World2D({LOCKED: (-3.0, 0.5)})  # behind and out of the camera's view: coasting track
    behind.hidden.add(LOCKED)
    behind.tick("lock")
    for _ in range(200):
        behind.tick()
        if behind.goal.kind == "stop":
            break
    assert abs(behind.bearing(LOCKED)) <= FACING.stop


def test_a_worker_well_inside_the_image_does_not_make_it_turn_one_near_the_edge_does() -> None:
    inside = math.radians(12)  # 4 m away: elbows (0.5 m reach) at <= 19 deg, inside the 27.5 deg half-view
    w = World2D({LOCKED: (4.0 * math.cos(inside), 4.0 * math.sin(inside))})
    w.tick("lock")
    assert w.goal.kind == "stop"
    assert turn_rate(inside, 4.0, True, FACING) > 0.0  # but a turn already going carries on to centre her
    edge = math.radians(22)  # her far elbow at ~29 deg: outside the image
    w = World2D({LOCKED: (4.0 * math.cos(edge), -4.0 * math.sin(edge))})
    w.tick("lock")
    assert w.goal.kind == "velocity" and w.goal.w < 0.0
    wide = TreeConfig(facing=Facing.for_camera(fx=400.0, cx=320.0, width=640))  # a 77 deg lens: no need
    w = World2D({LOCKED: (4.0 * math.cos(edge), -4.0 * math.sin(edge))}, wide)
    w.tick("lock")
    assert w.goal.kind == "stop"


def test_close_by_she_is_centred_whatever_her_bearing() -> None:
    assert FACING.start(1.0) == FACING.stop  # atan(0.5 / 1.0) = 27 deg: only centring keeps her elbows in view
    assert FACING.start(3.0) < FACING.start(6.0) < FACING.half_fov


@pytest.mark.parametrize("bearing_deg", [4.0, 10.0, 45.0, 170.0])
def test_turn_rate_is_bounded_and_signed(bearing_deg: float) -> None:
    for sign in (1.0, -1.0):
        r = turn_rate(sign * math.radians(bearing_deg), 3.0, True, FACING)
        assert FACING.min_rate <= abs(r) <= FACING.max_rate and math.copysign(1.0, r) == sign


def test_pause_holds_and_turns_to_the_worker_too() -> None:
    w = World2D({LOCKED: (3.0, 0.0)})
    for c in ("lock", "follow", "pause"):
        w.tick(c)
    assert w.reader.mode is Mode.PAUSE and w.goal.kind == "stop"
    w.people[LOCKED] = (2.0, 2.5)  # she walks round to the robot's left side
    w.tick()
    assert w.goal.kind == "velocity" and w.goal.v == 0.0 and w.goal.w > 0.0
    assert "following paused" in w.goal.reason


def test_never_turns_to_anyone_but_the_locked_worker() -> None:
    idle = World2D({OTHER: (2.0, 3.0)})
    idle.tick()
    assert idle.reader.mode is Mode.IDLE and idle.goal.kind == "stop"
    idle.tick("follow", track=OTHER)  # a non-lock command while nobody is locked
    assert idle.goal.kind == "stop"
    w = World2D({LOCKED: (4.0, 0.0), OTHER: (1.0, 3.0)})  # she is ahead; someone else waves off to the left
    w.tick("lock")
    for _ in range(5):
        w.tick("navigate", track=OTHER)
        assert w.reader.mode is Mode.LOCKED and w.goal.kind == "stop"


def test_emergency_stop_never_turns() -> None:
    w = World2D({LOCKED: (4.0, 0.0)})
    w.tick("lock")
    w.tick("emergency_stop")
    w.people[LOCKED] = (1.0, 3.0)  # she walks off to the side
    for _ in range(10):
        w.tick()
        assert w.reader.mode is Mode.ESTOP and w.goal.w == 0.0


def test_a_person_in_the_swept_outline_stops_the_turn() -> None:
    w = World2D({LOCKED: (0.0, 4.0), OTHER: (0.3, 0.9)})  # locked: 90 deg left; other: by the front-left corner
    w.tick("lock")
    assert w.goal.kind == "stop" and "person" in w.goal.reason
    w.hidden.add(OTHER)  # out of the camera's view, still tracked (coasting): still in the way
    w.tick()
    assert w.goal.kind == "stop" and "person" in w.goal.reason
    w.people[OTHER] = (0.3, -2.5)  # he moves off to the right: free to turn
    w.tick()
    assert w.goal.kind == "velocity" and w.goal.w > 0.0
    ring = World2D({LOCKED: (0.0, 4.0)})
    ring.nearby = ((-0.2, -0.9),)  # untracked, by the right rear: only the 360-degree ring sees him
    ring.tick("lock")
    assert ring.goal.kind == "stop" and "person" in ring.goal.reason  # the back-right corner swings into him


def test_an_obstacle_in_the_swept_outline_stops_the_turn() -> None:
    box = Obstacle(center=(5.6, 11.0), size=(0.4, 0.5))  # 0.4 m left of the front-left corner
    mission = Mission(name="t", duration=1.0, world=World(size=(20, 20), obstacles=[box]))
    planner = GridPlanner.from_mission(mission)
    config = TreeConfig(planner=planner, clearance=planner.clearance)
    w = World2D({LOCKED: (5.0, 14.0)}, config, pose=(5.0, 10.0, 0.0))  # she stands 90 deg to the left
    w.tick("lock")
    assert w.goal.kind == "stop" and "obstacle" in w.goal.reason
    # 30 deg to the right: the outline's sweep stays clear of the box (a 90 deg turn either way would not)
    free = World2D({LOCKED: (5.0 + 4.0 * math.cos(math.pi / 6), 8.0)}, config, pose=(5.0, 10.0, 0.0))
    free.tick("lock")
    assert free.goal.kind == "velocity" and free.goal.w < 0.0


def test_facing_rejects_inconsistent_tolerances() -> None:
    with pytest.raises(ValueError, match="stop < half_fov"):
        Facing(half_fov=math.radians(2), stop=math.radians(5))


def test_a_locked_robot_looks_for_her_when_she_is_out_of_sight() -> None:
    from agribot.core.contracts import CommandEvent, Person, Snapshot
    from behaviours.keys import tree_namespace
    from behaviours.modes import TreeConfig
    from behaviours.tree import create_tree, snapshot_writer, tree_reader

    ns = tree_namespace()
    tree, w, r = create_tree(TreeConfig(namespace=ns)), snapshot_writer(ns), tree_reader(ns)
    her = Person(1, 3.0, 0.0, True)
    w.snapshot = Snapshot(t=0.0, pose=(0.0, 0.0, 0.0), people=(her,), known_tracks=frozenset({1}),
                          commands=(CommandEvent(1, "g", "lock", 0.0, 0.95),))  # fmt: skip
    tree.tick()
    goals = []
    for k in range(1, 25):  # her track is gone; she was last tracked straight ahead
        w.snapshot = Snapshot(t=k * 0.1, pose=(0.0, 0.0, 0.0), owner_last_seen=(3.0, 0.0))
        tree.tick()
        goals.append(r.goal)
    assert all(g.kind == "stop" for g in goals[:9])  # the first second: she may just be hidden
    assert goals[-1].kind == "velocity" and goals[-1].v == 0.0 and goals[-1].w != 0.0
    assert "look for her" in goals[-1].reason and r.locked_id == 1
    w.snapshot = Snapshot(t=2.5, pose=(0.0, 0.0, 0.0), people=(her,), known_tracks=frozenset({1}))
    tree.tick()
    assert r.goal.kind == "stop"  # found: she is in front again
