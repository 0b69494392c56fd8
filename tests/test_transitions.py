"""The mode machine, ticked with fake command events: every mode x command x who.

Written with the testing kit (agribot.testing.TreeHarness, README "Testing your modes"): the
workers are named, anna is the one who locks, ben is someone else in view."""

from __future__ import annotations

import itertools

import pytest

from agribot.core.vocabulary import Mode
from agribot.mission import COMMANDS, Authority
from agribot.testing import Script, TreeHarness
from behaviours.modes import TreeConfig
from behaviours.transitions import next_mode

SETUP: dict[Mode, list[str]] = {  # commands from the locked worker that reach each mode
    Mode.IDLE: [],
    Mode.LOCKED: ["lock"],
    Mode.FOLLOW: ["lock", "follow"],
    Mode.PAUSE: ["lock", "follow", "pause"],
    Mode.NAVIGATE: ["lock", "navigate"],
    Mode.RETURN: ["lock", "navigate", "return"],
    Mode.ESTOP: ["lock", "emergency_stop"],
}


def harness(authority: Authority | None = None, script: Script | None = None) -> TreeHarness:
    """anna (who will lock) and ben, both in view 3 m ahead."""
    return TreeHarness(script, ["anna", "ben"], config=TreeConfig(authority=authority or Authority()))


def reach(mode: Mode, script: Script | None = None) -> TreeHarness:
    h = harness(script=script)
    for c in SETUP[mode]:
        h.command("anna", c)
        h.move_robot(h.pose[0] + 5.0, 0.0)  # the robot drives on, away from nav_start
    assert h.mode is mode
    return h


@pytest.mark.parametrize(("mode", "command"), list(itertools.product(SETUP, COMMANDS)))
def test_command_from_locked_worker_follows_the_table(mode: Mode, command: str) -> None:
    h = reach(mode)
    h.command("anna", command)
    if mode is Mode.IDLE:
        expected = {"lock": Mode.LOCKED, "emergency_stop": Mode.ESTOP}.get(command, Mode.IDLE)
    elif command == "return" and "navigate" not in SETUP[mode]:
        expected = mode  # nowhere to return to before navigation ever started
    else:
        expected = next_mode(mode, command) or mode
    assert h.mode is expected


@pytest.mark.parametrize(("mode", "command"), list(itertools.product(SETUP, COMMANDS)))
def test_command_from_another_person_never_changes_the_mode(mode: Mode, command: str) -> None:
    if mode is Mode.IDLE:
        pytest.skip("while nobody is locked, anyone may lock: covered below")
    if command == "emergency_stop" and mode is not Mode.ESTOP:
        pytest.skip("anyone may stop the robot: covered below")
    h = reach(mode)
    h.command("ben", command)
    assert h.mode is mode
    assert h.locked == "anna"
    assert not h.last_decision.accepted and h.last_decision.worker == "ben"


def test_lock_locks_the_person_who_waved() -> None:
    h = harness().command("ben", "lock")
    assert h.mode is Mode.LOCKED and h.locked == "ben"


def test_unlock_releases_and_another_worker_can_lock() -> None:
    h = reach(Mode.FOLLOW).command("anna", "unlock")
    assert h.mode is Mode.IDLE and h.locked is None
    h.command("ben", "lock")
    assert h.locked == "ben"


def test_emergency_stop_latches_until_the_operator_reset() -> None:
    h = reach(Mode.ESTOP)
    for c in COMMANDS:
        h.command("anna", c)
        assert h.mode is Mode.ESTOP
    h.reset_estop()
    h.tick()
    assert h.mode is Mode.IDLE


def test_emergency_stop_preempts_navigation_on_the_same_tick() -> None:
    h = reach(Mode.NAVIGATE)
    # NavigateTo runs (its goal may be "stop" while giving way to the worker on the path)
    assert h.tip == "NavigateTo(site)"
    h.command("anna", "emergency_stop")
    assert h.mode is Mode.ESTOP
    assert h.goal.kind in ("stop", "velocity")
    assert h.tip == "EmergencyRetreat"


def test_follow_halts_when_the_target_is_lost() -> None:
    h = reach(Mode.FOLLOW)
    h.lose_target("anna")
    h.tick()
    assert h.goal.kind == "stop" and h.goal.reason == "target lost"


def test_follow_distance_switches_with_activity() -> None:
    # (label, her distance [m], goal [m]): near only after harvesting; held while the robot closes
    # in from where the transition was seen (3 m) and while she stands at the stand-off; released
    # once she is near_hold_radius (0.8 m) beyond the nearest she has been since.
    steps = ([("loading", 3.0, 2.0)] + [("harvest_crouch", 3.0, 2.0)] * 11
             + [("loading", 3.0, 1.0), ("transition", 3.0, 1.0), (None, 3.0, 1.0), (None, 2.0, 1.0),
                (None, 1.2, 1.0), (None, 1.9, 1.0), (None, 2.1, 2.0)])  # fmt: skip
    script, t0 = Script(), 0.2  # following from the third tick on (lock, follow)
    for i, (activity, _, _) in enumerate(steps):
        if activity is not None:
            script.activity("anna", activity, start=t0 + 0.1 * i, end=t0 + 0.1 * (i + 1))
    h = reach(Mode.FOLLOW, script)
    h.leave("ben")
    for k, (_, distance, d_goal) in enumerate(steps):
        h.place("anna", distance, 0.0)
        h.tick()
        assert h.goal.kind == "follow"
        assert h.goal.d_goal == pytest.approx(d_goal), (k, distance)


def test_a_harvest_label_at_the_far_goal_releases_a_hold_at_once() -> None:
    # A transition misread at the far goal (3 m): held while she is read standing, but a harvest
    # label there -- her whole body in view -- releases it on its first tick (eval seed 125076).
    steps = ([("harvest_crouch", 2.0)] * 11 + [("transition", 1.0), ("standing", 1.0), ("harvest_crouch", 2.0)])
    script, t0 = Script(), 0.2
    for i, (activity, _) in enumerate(steps):
        script.activity("anna", activity, start=t0 + 0.1 * i, end=t0 + 0.1 * (i + 1))
    h = reach(Mode.FOLLOW, script)
    h.leave("ben")
    h.place("anna", 3.0, 0.0)
    for k, (_, d_goal) in enumerate(steps):
        h.tick()
        assert h.goal.d_goal == pytest.approx(d_goal), k


def test_return_records_where_navigation_began() -> None:
    h = reach(Mode.LOCKED)
    h.command("anna", "return")
    assert h.mode is Mode.LOCKED  # nothing to return to yet
    h.command("anna", "navigate")
    assert h.nav_start == (5.0, 0.0)


@pytest.mark.parametrize("mode", [m for m in SETUP if m is not Mode.ESTOP])
def test_anyone_may_stop_the_robot_in_every_mode(mode: Mode) -> None:
    h = reach(mode)
    h.command("ben", "emergency_stop")
    assert h.mode is Mode.ESTOP
    d = h.last_decision
    assert d.accepted and d.worker == "ben" and "anyone may stop" in d.why


def _lost_while_navigating(**authority: float) -> TreeHarness:
    h = harness(Authority(reacquire_within=0.0, **authority))  # type: ignore[arg-type]
    for c in ("lock", "navigate"):
        h.command("anna", c)
    h.leave("anna")  # her track is gone: she sent the robot away
    h.tick()
    assert h.mode is Mode.NAVIGATE and h.locked is None
    return h


def _arrive(h: TreeHarness) -> None:
    h.move_robot(*h.sites["site"])  # at the site: navigation ends, nobody to hold for
    h.tick(2)
    assert h.mode is Mode.IDLE and h.decisions[-1].command == "arrived"


def test_no_bystander_lock_while_the_robot_is_on_its_workers_errand() -> None:
    h = _lost_while_navigating()
    h.command("ben", "lock")
    assert h.mode is Mode.NAVIGATE and h.locked is None
    assert "errand" in h.last_decision.why
    h.command("ben", "emergency_stop")  # ... but he may always stop it
    assert h.mode is Mode.ESTOP


def test_takeover_waits_as_configured_once_the_robot_has_stopped() -> None:
    h = _lost_while_navigating(takeover_after=2.0)
    h.command("ben", "pause")
    assert h.mode is Mode.NAVIGATE  # only her commands
    _arrive(h)
    h.command("ben", "lock")
    assert h.locked is None and "2 s after the worker was lost" in h.last_decision.why
    h.run_for(2.0)
    h.command("ben", "lock")
    assert h.locked == "ben"


def test_without_takeover_only_the_lost_worker_may_lock_again() -> None:
    h = _lost_while_navigating(takeover=False)
    _arrive(h)
    h.command("ben", "lock")
    assert h.locked is None and "takeover is off" in h.last_decision.why
    h.command("ben", "lock", owners=["ben"])  # looks like her: she is back
    assert h.locked == "ben"


def test_identity_doubt_releases_the_lock_and_ignores_the_track() -> None:
    h = reach(Mode.FOLLOW)
    h.command("anna", "navigate", identity_doubt="track 1 no longer looks like the worker who locked")
    assert h.mode is Mode.IDLE and h.locked is None
    release, cmd = h.tick_decisions()
    assert release.command == "release" and "identity doubt" in release.why
    assert cmd.command == "navigate" and not cmd.accepted


def test_two_trees_in_one_process_keep_their_own_state() -> None:
    a, b = TreeHarness(workers=["anna"]), TreeHarness(workers=["anna"])
    a.command("anna", "lock").command("anna", "emergency_stop")
    b.tick()
    TreeHarness()  # a third tree is built: the latch holds
    assert a.mode is Mode.ESTOP and b.mode is Mode.IDLE


def test_a_lost_worker_keeps_her_lock_while_the_robot_looks_for_her() -> None:
    h = harness(Authority(reacquire_within=2.0))
    for c in ("lock", "follow"):
        h.command("anna", c)
    h.leave("anna")
    for _ in range(15):  # her track is gone for 1.5 s: still hers, the robot holds
        h.command("ben", "lock")
        assert h.locked == "anna" and h.mode is Mode.FOLLOW and h.goal.kind == "stop"
    h.tick(6)
    assert h.locked is None and h.mode is Mode.IDLE  # 2 s: released as lost


def test_navigation_backs_away_from_her_before_turning_when_she_stands_at_the_stand_off() -> None:
    h = TreeHarness(workers={"anna": (3.0, 0.0)}, sites={"site": (-20.0, 0.0)})
    for c in ("lock", "navigate"):
        h.command("anna", c)
    h.place("anna", 1.05, 0.0)  # 0.45 m in front of the robot's front: no room to turn
    h.tick()
    g = h.goal
    assert g.kind == "velocity" and g.v < 0.0 and g.w == 0.0 and "backing away" in g.reason
    h.add_worker("ben", -1.5, 0.2)  # someone behind: it does not back into him
    h.tick()
    assert h.goal.kind != "velocity"
