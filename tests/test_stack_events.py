"""The stack's event log (agribot.stack.events): one writer, the worker named only where the
simulator's truth knows her."""

from __future__ import annotations

import numpy as np

from agribot.core.contracts import Decision, Goal
from agribot.core.vocabulary import Mode
from agribot.stack.events import EventLog


def _lock(t: float) -> Decision:
    return Decision(t, 3, "lock", "left_hand_wave", True, "locked onto track 3", Mode.IDLE, Mode.LOCKED)


def test_a_recording_log_names_tracks_and_a_simulated_one_names_workers() -> None:
    plain, named = EventLog(), EventLog(name_of=lambda track: {3: "ana"}.get(track, "") if track is not None else "")
    for log in (plain, named):
        log.tick(0.0, Mode.IDLE, Goal("stop", "nobody locked"), [], None, ())
        log.tick(0.1, Mode.LOCKED, Goal("stop", "waiting"), [_lock(0.1)], 3, ())
    assert [r["type"] for r in plain.records] == ["mode_change", "command_accepted", "mode_change"]
    assert plain.records[-1]["locked_track"] == 3 and "worker" not in plain.records[1]
    assert named.records[-1]["locked_worker"] == "ana" and named.records[1]["worker"] == "ana"
    assert named.records[-1]["why"] == "locked onto track 3"  # a mode change says the decision behind it


def test_lock_events_plans_and_safety_rules_are_logged_once_when_they_change() -> None:
    log = EventLog()
    path = np.array([[0.0, 0.0], [3.0, 4.0]])
    release = Decision(1.0, 3, "release", "", True, "locked worker lost", Mode.FOLLOW, Mode.IDLE)
    reset = Decision(1.0, -1, "reset", "", True, "operator reset", Mode.ESTOP, Mode.IDLE)
    log.tick(1.0, Mode.NAVIGATE, Goal("navigate", "to site", path=path), [release, reset], None, ("near_people",))
    log.tick(1.1, Mode.NAVIGATE, Goal("navigate", "to site", path=path), [], None, ("near_people",))
    kinds = [r["type"] for r in log.records]
    assert kinds == ["lock_released", "plan", "mode_change", "safety"]  # no command record for the reset
    assert log.records[1]["length_m"] == 5.0 and len(log.plans) == 1
