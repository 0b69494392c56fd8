"""Navigation in the tree: unreachable -> halt, log why, wait, resume; retreat using the map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agribot.core.contracts import CommandEvent, Person, Snapshot
from agribot.core.vocabulary import Mode
from agribot.mission import Mission, Obstacle, World, load_mission
from agribot.navigation.planner import GridPlanner
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, snapshot_writer, tree_reader

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
LOCKED = 1
PEN = [Obstacle(center=c, size=s) for c, s in (((20, 12.25), (5, 0.5)), ((20, 7.75), (5, 0.5)),
                                                ((17.75, 10), (0.5, 4)), ((22.25, 10), (0.5, 4)))]  # fmt: skip


class Harness:
    """A tree on a map; ``tick`` writes one snapshot (robot at ``pose``, worker ahead-left)."""

    def __init__(self, mission: Mission, site: tuple[float, float]) -> None:
        planner = GridPlanner.from_mission(mission)
        self.tree = create_tree(TreeConfig(planner=planner, clearance=planner.clearance, safety=mission.safety,
                                           navigation=mission.navigation))  # fmt: skip
        self.writer, self.reader = snapshot_writer(), tree_reader()
        self.t, self.pose, self.site = 0.0, (5.0, 10.0, 0.0), site
        self.people = (Person(LOCKED, 3.0, 2.5, True),)

    def tick(self, command: str | None = None) -> None:
        cmds = () if command is None else (CommandEvent(LOCKED, "g", command, self.t, 0.95),)
        self.writer.snapshot = Snapshot(t=self.t, pose=self.pose, commands=cmds, people=self.people,
                                        known_tracks=frozenset({LOCKED}), sites={"site": self.site},
                                        target_site="site")  # fmt: skip
        self.tree.tick()
        self.t += 0.1


def test_unreachable_site_halts_says_why_and_resumes_on_the_next_command() -> None:
    h = Harness(Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=PEN)), (20.0, 10.0))
    h.tick("lock")
    h.tick("navigate")
    h.tick()
    assert h.reader.mode is Mode.LOCKED
    why = [d.reason for d in h.reader.decisions]  # this tick's: the arbiter's record
    h.tick()
    assert h.reader.goal.kind in ("stop", "velocity")  # holding for the worker
    assert any("unreachable" in w and "enclosed" in w for w in why), why
    h.tick("follow")
    assert h.reader.mode is Mode.FOLLOW  # resumes on her command


def test_navigation_goal_follows_the_planned_path_round_obstacles() -> None:
    m = Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=[Obstacle(center=(12, 10), size=(2, 4))]))
    h = Harness(m, (25.0, 10.0))
    h.tick("lock")
    h.tick("navigate")
    goal = h.reader.goal
    assert h.reader.mode is Mode.NAVIGATE and goal.kind == "navigate"
    assert len(goal.path) > 2 and np.abs(goal.path[:, 1] - 10.0).max() > 2.0  # round the box


def _retreat(mission: Mission, pose: tuple[float, float, float]) -> tuple[str, float]:
    h = Harness(mission, (25.0, 10.0))
    h.pose = pose
    h.people = (Person(LOCKED, 1.5, 0.0, True),)  # right in front
    h.tick("lock")
    h.tick("emergency_stop")
    h.tick()
    return h.reader.goal.kind, h.reader.goal.v


def test_emergency_retreat_backs_away_from_people_in_the_open() -> None:
    kind, v = _retreat(Mission(name="t", duration=1.0, world=World(size=(30, 20))), (10.0, 10.0, 0.0))
    assert kind == "velocity" and v < 0


def test_emergency_retreat_does_not_back_into_an_obstacle() -> None:
    wall = Obstacle(center=(8.8, 10.0), size=(0.4, 6.0))  # 0.6 m behind the robot's rear
    kind, _ = _retreat(Mission(name="t", duration=1.0, world=World(size=(30, 20), obstacles=[wall])),
                       (10.0, 10.0, 0.0))  # fmt: skip
    assert kind == "stop"


def test_unreachable_mission_logs_why_in_the_events(tmp_path: Path) -> None:
    from agribot.cli import main

    assert load_mission(MISSIONS / "unreachable_site.yaml").expect  # the shipped mission
    assert main(["run", str(MISSIONS / "unreachable_site.yaml"), "--out", str(tmp_path), "--quiet",
                 "--no-report"]) == 0  # fmt: skip
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    halts = [e for e in events if e["type"] == "mode_change" and e["to"] == "locked" and e["from"] == "navigate"]
    assert halts and all("enclosed by obstacles" in e["why"] for e in halts)
    nav = json.loads((tmp_path / "metrics.json").read_text())["navigation"]
    assert nav["unreachable"] == len(halts) == 2


def test_blocked_alley_times_out_and_logs_that_a_person_blocked_it(tmp_path: Path) -> None:
    from agribot.cli import main

    path = MISSIONS / "navigate_blocked_alley.yaml"
    timeout = load_mission(path).navigation.blocked_timeout
    main(["run", str(path), "--out", str(tmp_path), "--quiet", "--no-report", "--duration", "32"])
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    halt = next(e for e in events if e["type"] == "mode_change" and e["from"] == "navigate")
    assert halt["to"] == "locked" and "a person has blocked the path" in halt["why"]
    start = next(e["t"] for e in events if e["type"] == "mode_change" and e["to"] == "navigate")
    assert halt["t"] - start >= timeout  # it waited the timeout out before giving up


def test_report_draws_the_planned_paths_and_metrics_have_the_legs(tmp_path: Path) -> None:
    from agribot.report.figure import render_report
    from agribot.report.navigation import navigation_metrics
    from agribot.runtime import MissionRunner

    mission = load_mission(MISSIONS / "orchard_navigate.yaml").model_copy(update={"duration": 20.0})
    rec = MissionRunner(mission).run()
    assert rec.plans and all(p[2].shape[1] == 2 for p in rec.plans)
    assert any(e["type"] == "plan" for e in rec.events)
    nav = navigation_metrics(rec)
    leg = nav["legs"][0]
    assert leg["destination"] == "bin_drop" and leg["outcome"] == "running" and leg["planned_m"] > 30.0
    assert leg["min_clearance_m"] >= mission.safety.obstacle_margin
    render_report(rec, tmp_path / "report.png")
    assert (tmp_path / "report.png").stat().st_size > 10_000
