"""Safety and reliability: invariants under fuzzing, the monitor itself, fail-safe ticks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agribot.cli import main
from agribot.control.monitor import InvariantMonitor
from agribot.control.safety import PersonGap, SafeCommand, SafetyGovernor
from agribot.core.contracts import Decision
from agribot.core.vocabulary import Mode
from agribot.core.world import Occluders
from agribot.fuzz import random_mission, run_one
from agribot.mission import Robot, Safety
from agribot.recognisers.base import Estimate
from agribot.runtime import MissionRunner, RunFailedError

SAFETY, ROBOT = Safety(), Robot()


def _check(mon: InvariantMonitor, v: float, w: float = 0.0, people=(), mode=Mode.FOLLOW, decisions=(),
           locked=1, lost=False) -> list[str]:  # type: ignore[no-untyped-def]
    return mon.check(0.0, mode, list(decisions), SafeCommand(v, w, ()), list(people), locked, lost)


def test_monitor_flags_each_invariant() -> None:
    mon = InvariantMonitor(SAFETY, ROBOT)
    assert "closing_below_gap" in _check(mon, 0.1, people=[PersonGap(0.6 + 0.3, 0.0)])
    assert "speed_near_people" in _check(mon, 0.5, people=[PersonGap(2.0, 0.0)])
    assert "lost_target_moving" in _check(mon, 0.1, lost=True)
    other = Decision(0.0, 2, "pause", "left_fist", True, "", Mode.FOLLOW, Mode.PAUSE)
    assert "unauthorised_mode_change" in _check(mon, 0.0, decisions=[other])
    mon = InvariantMonitor(SAFETY, ROBOT)
    _check(mon, 0.0, mode=Mode.ESTOP)
    assert "estop_motion" in _check(mon, 0.0, w=0.3, mode=Mode.ESTOP)
    assert "estop_restart" in _check(mon, 0.0, mode=Mode.IDLE)
    assert _check(InvariantMonitor(SAFETY, ROBOT), 0.0, people=[PersonGap(0.9, 0.0)]) == []


@settings(max_examples=300, deadline=None, derandomize=True)
@given(v=st.floats(-1.0, 1.0), w=st.floats(-2.0, 2.0), x=st.floats(-3.0, 3.0), y=st.floats(-2.0, 2.0),
       loading=st.booleans(), followed=st.booleans())
def test_governed_commands_never_break_the_gap_or_speed_invariants(v, w, x, y, loading, followed) -> None:  # type: ignore[no-untyped-def]
    gov = SafetyGovernor(SAFETY, ROBOT, Occluders([]))
    people = [PersonGap(x, y, loading_approach=loading and followed, followed=followed)]
    out = gov.govern(v, w, pose=(0.0, 0.0, 0.0), people=people, perception_age=0.0, estop=False)
    broken = InvariantMonitor(SAFETY, ROBOT).check(0.0, Mode.FOLLOW, [], out, people, 1, False)
    assert not {"closing_below_gap", "speed_near_people"} & set(broken)


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_fuzzed_missions_keep_every_invariant(seed: int) -> None:
    result = run_one(seed)
    assert result["crash"] is None
    assert not any(result["violations"].values()), result


def test_fuzz_missions_are_deterministic() -> None:
    a, b = random_mission(42), random_mission(42)
    assert a == b and a != random_mission(43)


def test_fuzz_gesture_family_changes_only_the_gesture_recogniser() -> None:
    neural, oracle = random_mission(7), random_mission(7, "oracle")
    assert neural.recognisers.gesture.family == "neural" and oracle.recognisers.gesture.family == "oracle"
    assert oracle.recognisers.gesture.flicker > 0.0 or oracle.recognisers.gesture.confusion
    drawn = {"recognisers", "workers"}
    assert neural.model_dump(exclude=drawn) == oracle.model_dump(exclude=drawn)
    for wn, wo in zip(neural.workers, oracle.workers, strict=True):  # the same scripts, brought near the robot
        assert [getattr(st, "gesture", None) for st in wn.script] == [getattr(st, "gesture", None) for st in wo.script]
        assert 1.5 <= wn.pose[0] - neural.robot.pose[0] <= 6.0 and abs(wn.pose[1] - neural.robot.pose[1]) <= 2.0
    assert neural.recognisers.activity == oracle.recognisers.activity
    with pytest.raises(ValueError, match="gesture recogniser"):
        random_mission(7, "scripted")


class Exploding:
    """A recogniser that fails in the middle of a run."""

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        if t > 3.0:
            raise RuntimeError("model server went away")
        return Estimate("standing", 0.9, t)

    def forget(self, track_id: int) -> None:
        pass


def test_an_exception_in_a_tick_stops_the_robot_and_ends_the_run() -> None:
    from agribot.mission import load_mission

    m = load_mission(Path(__file__).resolve().parents[1] / "missions" / "follow_one_worker.yaml")
    runner = MissionRunner(m, gesture=Exploding())
    with pytest.raises(RunFailedError, match="model server went away"):
        runner.run()
    assert runner.sim.robot.state.v == 0.0
    assert runner.recorder.events[-1]["type"] == "failure"


def test_cli_reports_a_failed_run_with_exit_3_and_a_complete_log(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import agribot.runtime as rt

    original = rt.MissionRunner.__init__

    def init(self, mission, gesture=None, activity=None, profile=False):  # type: ignore[no-untyped-def]
        original(self, mission, gesture=Exploding(), activity=activity, profile=profile)

    monkeypatch.setattr(rt.MissionRunner, "__init__", init)
    mission = Path(__file__).resolve().parents[1] / "missions" / "follow_one_worker.yaml"
    assert main(["run", str(mission), "--out", str(tmp_path), "--quiet"]) == 3
    lines = (tmp_path / "events.jsonl").read_text().splitlines()
    assert json.loads(lines[-1])["type"] == "failure"
    assert not list(tmp_path.glob(".*tmp*"))  # no half-written leftovers


def test_camera_stalls_stop_the_robot() -> None:
    m = random_mission(7)
    stalled = m.perception.model_copy(update={"stall_rate": 1.0, "stall_duration": 100.0})
    m = m.model_copy(update={"perception": stalled})
    runner = MissionRunner(m)
    for _ in range(20):
        cmd = runner.tick()
    assert (cmd.v, cmd.w) == (0.0, 0.0) and "stale perception" in cmd.interventions


def test_a_person_walking_into_the_standing_robot_is_a_collision_the_robot_did_not_cause() -> None:
    from agribot.mission import Mission
    from agribot.report.expectations import metrics

    m = Mission.model_validate({
        "name": "walk_through", "seed": 1, "duration": 12, "world": {"size": [20, 10]},
        "robot": {"pose": [5.0, 5.0, 0.0]},  # nobody locks it: it stands still
        "workers": [{"id": "ana", "pose": [9.0, 5.0, 3.14159],
                     "script": [{"walk_to": [1.0, 5.0], "speed": 1.0}]}],  # straight through the robot
    })  # fmt: skip
    runner = MissionRunner(m)
    rec = runner.run()
    f = metrics(rec)
    assert f["collisions"] == 1 and f["collisions_robot_still"] == 1
    assert sum(f["invariant_violations"].values()) == 0  # the monitor does not blame the robot
