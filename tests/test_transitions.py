"""The mode machine, ticked with fake command events: every mode x command x who."""

from __future__ import annotations

import itertools

import pytest

from agribot.core.contracts import CommandEvent, Person, Snapshot
from agribot.core.vocabulary import Mode
from agribot.mission import COMMANDS, Authority
from behaviours.modes import TreeConfig
from behaviours.transitions import next_mode
from behaviours.tree import create_tree, snapshot_writer, tree_reader

LOCKED, OTHER = 1, 2
SETUP: dict[Mode, list[str]] = {  # commands from the locked worker that reach each mode
    Mode.IDLE: [],
    Mode.LOCKED: ["lock"],
    Mode.FOLLOW: ["lock", "follow"],
    Mode.PAUSE: ["lock", "follow", "pause"],
    Mode.NAVIGATE: ["lock", "navigate"],
    Mode.RETURN: ["lock", "navigate", "return"],
    Mode.ESTOP: ["lock", "emergency_stop"],
}


class Harness:
    """A tree and a clock; ``send`` ticks once with one command from one track."""

    def __init__(self, authority: Authority | None = None) -> None:
        self.tree = create_tree(TreeConfig(authority=authority or Authority()))
        self.writer, self.reader = snapshot_writer(), tree_reader()
        self.t = 0.0
        self.pose = (0.0, 0.0, 0.0)

    def send(self, track: int | None, command: str | None, reset: bool = False, known: frozenset[int] | None = None,
             doubt: str | None = None, owners: frozenset[int] = frozenset()) -> None:  # fmt: skip
        cmds = () if command is None else (CommandEvent(track, "g", command, self.t, 0.95),)  # type: ignore[arg-type]
        known = frozenset({LOCKED, OTHER}) if known is None else known
        everyone = (Person(LOCKED, 3.0, 0.0, True), Person(OTHER, 3.0, 1.5, True))
        people = tuple(p for p in everyone if p.track_id in known)
        self.writer.snapshot = Snapshot(
            t=self.t, pose=self.pose, commands=cmds, people=people,
            known_tracks=known, sites={"site": (20.0, 0.0)},
            target_site="site", operator_reset=reset, identity_doubt=doubt, owner_tracks=owners,
        )  # fmt: skip
        self.tree.tick()
        self.t += 0.1

    @property
    def mode(self) -> Mode:
        return self.reader.mode


def reach(mode: Mode) -> Harness:
    h = Harness()
    for c in SETUP[mode]:
        h.send(LOCKED, c)
        h.pose = (h.pose[0] + 5.0, 0.0, 0.0)  # the robot drives on, away from nav_start
    assert h.mode is mode
    return h


@pytest.mark.parametrize(("mode", "command"), list(itertools.product(SETUP, COMMANDS)))
def test_command_from_locked_worker_follows_the_table(mode: Mode, command: str) -> None:
    h = reach(mode)
    h.send(LOCKED, command)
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
    h.send(OTHER, command)
    assert h.mode is mode
    assert h.reader.locked_id == LOCKED
    assert not h.reader.decisions[-1].accepted


def test_lock_locks_the_person_who_waved() -> None:
    h = Harness()
    h.send(OTHER, "lock")
    assert h.mode is Mode.LOCKED and h.reader.locked_id == OTHER


def test_unlock_releases_and_another_worker_can_lock() -> None:
    h = reach(Mode.FOLLOW)
    h.send(LOCKED, "unlock")
    assert h.mode is Mode.IDLE and h.reader.locked_id is None
    h.send(OTHER, "lock")
    assert h.reader.locked_id == OTHER


def test_emergency_stop_latches_until_the_operator_reset() -> None:
    h = reach(Mode.ESTOP)
    for c in COMMANDS:
        h.send(LOCKED, c)
        assert h.mode is Mode.ESTOP
    h.send(None, None, reset=True)
    assert h.mode is Mode.IDLE


def test_emergency_stop_preempts_navigation_on_the_same_tick() -> None:
    h = reach(Mode.NAVIGATE)
    # NavigateTo runs (its goal may be "stop" while giving way to the worker on the path)
    assert h.tree.tip().name == "NavigateTo(site)"
    h.send(LOCKED, "emergency_stop")
    assert h.mode is Mode.ESTOP
    assert h.reader.goal.kind in ("stop", "velocity")
    assert h.tree.tip().name == "EmergencyRetreat"


def test_follow_halts_when_the_target_is_lost() -> None:
    h = reach(Mode.FOLLOW)
    h.writer.snapshot = Snapshot(t=h.t, pose=(0.0, 0.0, 0.0), people=(Person(LOCKED, 3.0, 0.0, False),),
                                 known_tracks=frozenset({LOCKED}))  # fmt: skip
    h.tree.tick()
    assert h.reader.goal.kind == "stop" and h.reader.goal.reason == "target lost"


def test_follow_distance_switches_with_activity() -> None:
    h = reach(Mode.FOLLOW)
    steps = [("loading", 2.0)] + [("harvest_crouch", 2.0)] * 11 + [("loading", 1.0), ("transition", 1.0), (None, 2.0)]
    for activity, d_goal in steps:  # near only after harvesting; released once she is 3 m away
        h.writer.snapshot = Snapshot(t=h.t, pose=(0.0, 0.0, 0.0), people=(Person(LOCKED, 3.0, 0.0, True),),
                                     known_tracks=frozenset({LOCKED}), locked_activity=activity)  # fmt: skip
        h.tree.tick()
        assert h.reader.goal.kind == "follow"
        assert h.reader.goal.d_goal == pytest.approx(d_goal)
        h.t = round(h.t + 0.1, 6)


def test_return_records_where_navigation_began() -> None:
    h = reach(Mode.LOCKED)
    h.send(LOCKED, "return")
    assert h.mode is Mode.LOCKED  # nothing to return to yet
    h.send(LOCKED, "navigate")
    assert h.reader.nav_start == (5.0, 0.0)


@pytest.mark.parametrize("mode", [m for m in SETUP if m is not Mode.ESTOP])
def test_anyone_may_stop_the_robot_in_every_mode(mode: Mode) -> None:
    h = reach(mode)
    h.send(OTHER, "emergency_stop")
    assert h.mode is Mode.ESTOP
    d = h.reader.decisions[-1]
    assert d.accepted and d.track_id == OTHER and "anyone may stop" in d.reason


def _lost_while_navigating(**authority: float) -> Harness:
    h = Harness(Authority(reacquire_within=0.0, **authority))  # type: ignore[arg-type]
    for c in ("lock", "navigate"):
        h.send(LOCKED, c)
    h.send(None, None, known=frozenset({OTHER}))  # her track is gone: she sent the robot away
    assert h.mode is Mode.NAVIGATE and h.reader.locked_id is None
    return h


def test_no_bystander_lock_while_the_robot_is_on_its_workers_errand() -> None:
    h = _lost_while_navigating()
    h.send(OTHER, "lock", known=frozenset({OTHER}))
    assert h.mode is Mode.NAVIGATE and h.reader.locked_id is None
    assert "errand" in h.reader.decisions[-1].reason
    h.send(OTHER, "emergency_stop", known=frozenset({OTHER}))  # ... but he may always stop it
    assert h.mode is Mode.ESTOP


def test_takeover_waits_as_configured_once_the_robot_has_stopped() -> None:
    h = _lost_while_navigating(takeover_after=2.0)
    h.send(OTHER, "pause", known=frozenset({OTHER}))
    assert h.mode is Mode.NAVIGATE  # only her commands
    h.tree.root.children[0].bb.mode = Mode.IDLE  # arrived (as the arbiter does on nav_status)
    h.send(OTHER, "lock", known=frozenset({OTHER}))
    assert h.reader.locked_id is None and "2 s after the worker was lost" in h.reader.decisions[-1].reason
    h.t += 2.0
    h.send(OTHER, "lock", known=frozenset({OTHER}))
    assert h.reader.locked_id == OTHER


def test_without_takeover_only_the_lost_worker_may_lock_again() -> None:
    h = _lost_while_navigating(takeover=False)
    h.tree.root.children[0].bb.mode = Mode.IDLE
    h.send(OTHER, "lock", known=frozenset({OTHER}))
    assert h.reader.locked_id is None and "takeover is off" in h.reader.decisions[-1].reason
    h.send(OTHER, "lock", known=frozenset({OTHER}), owners=frozenset({OTHER}))  # looks like her: she is back
    assert h.reader.locked_id == OTHER


def test_identity_doubt_releases_the_lock_and_ignores_the_track() -> None:
    h = reach(Mode.FOLLOW)
    h.send(LOCKED, "navigate", doubt="track 1 no longer looks like the worker who locked")
    assert h.mode is Mode.IDLE and h.reader.locked_id is None
    release, cmd = h.reader.decisions
    assert release.command == "release" and "identity doubt" in release.reason
    assert cmd.command == "navigate" and not cmd.accepted


def test_two_trees_in_one_process_keep_their_own_state() -> None:
    from behaviours.keys import tree_namespace

    a, b = tree_namespace(), tree_namespace()
    ta, tb = create_tree(TreeConfig(namespace=a)), create_tree(TreeConfig(namespace=b))
    wa, ra, wb, rb = snapshot_writer(a), tree_reader(a), snapshot_writer(b), tree_reader(b)
    people = (Person(LOCKED, 3.0, 0.0, True),)
    for cmd in ("lock", "emergency_stop"):
        wa.snapshot = Snapshot(t=0.0, pose=(0.0, 0.0, 0.0), people=people, known_tracks=frozenset({LOCKED}),
                               commands=(CommandEvent(LOCKED, "g", cmd, 0.0, 0.95),))  # fmt: skip
        ta.tick()
    wb.snapshot = Snapshot(t=0.0, pose=(0.0, 0.0, 0.0), people=people, known_tracks=frozenset({LOCKED}))
    tb.tick()
    create_tree(TreeConfig(namespace=tree_namespace()))  # a third tree is built: the latch holds
    assert ra.mode is Mode.ESTOP and rb.mode is Mode.IDLE


def test_a_lost_worker_keeps_her_lock_while_the_robot_looks_for_her() -> None:
    h = Harness(Authority(reacquire_within=2.0))
    for c in ("lock", "follow"):
        h.send(LOCKED, c)
    for _ in range(15):  # her track is gone for 1.5 s: still hers, the robot holds
        h.send(OTHER, "lock", known=frozenset({OTHER}))
        assert h.reader.locked_id == LOCKED and h.mode is Mode.FOLLOW and h.reader.goal.kind == "stop"
    for _ in range(6):
        h.send(None, None, known=frozenset({OTHER}))
    assert h.reader.locked_id is None and h.mode is Mode.IDLE  # 2 s: released as lost


def test_navigation_backs_away_from_her_before_turning_when_she_stands_at_the_stand_off() -> None:
    h = Harness()
    for c in ("lock", "navigate"):
        h.send(LOCKED, c)
    site = {"sites": {"site": (-20.0, 0.0)}, "target_site": "site"}
    her = Person(LOCKED, 1.05, 0.0, True)  # 0.45 m in front of the robot's front: no room to turn
    h.writer.snapshot = Snapshot(t=h.t, pose=h.pose, people=(her,), known_tracks=frozenset({LOCKED}), **site)
    h.tree.tick()
    g = h.reader.goal
    assert g.kind == "velocity" and g.v < 0.0 and g.w == 0.0 and "backing away" in g.reason
    him = Person(OTHER, -1.5, 0.2, True)  # someone behind: it does not back into him
    h.writer.snapshot = Snapshot(t=h.t + 0.1, pose=h.pose, people=(her, him), known_tracks=frozenset({LOCKED, OTHER}),
                                 **site)  # fmt: skip
    h.tree.tick()
    assert h.reader.goal.kind != "velocity"
