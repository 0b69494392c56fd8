"""Mode arbitration as a pure function, pinned table-first: every row of the transition tables
is what :func:`behaviours.arbitration.arbitrate` does, and nothing outside them changes a mode."""

from __future__ import annotations

import itertools

import pytest

from agribot.config.robot import Authority
from agribot.core.contracts import CommandEvent, Person, Snapshot
from agribot.core.vocabulary import COMMANDS, Mode
from behaviours.arbitration import ArbiterState, NavReport, arbitrate
from behaviours.transitions import EVENTS, GIVEN_BY, HOLD, LATCHED, TRANSITIONS

WORKER, OTHER = 1, 2


def _snap(*commands: tuple[int, str], t: float = 10.0, reset: bool = False) -> Snapshot:
    people = (Person(WORKER, 3.0, 0.0, True), Person(OTHER, 4.0, 1.0, True))
    return Snapshot(t=t, pose=(0.0, 0.0, 0.0), people=people, known_tracks=frozenset({WORKER, OTHER}),
                    commands=tuple(CommandEvent(track, f"g_{c}", c, t, 0.9) for track, c in commands),
                    target_site="drop_off", operator_reset=reset)  # fmt: skip


def _state(mode: Mode) -> ArbiterState:
    locked = None if mode in (Mode.IDLE, Mode.ESTOP) else WORKER
    return ArbiterState(mode=mode, locked=locked, nav_start=(0.0, 0.0))


@pytest.mark.parametrize(("mode", "command"), sorted(TRANSITIONS, key=str))
def test_every_table_row_is_obeyed_from_whoever_may_give_it(mode: Mode, command: str) -> None:
    giver = OTHER if GIVEN_BY.get(command) == "anyone" else WORKER
    state, decisions = arbitrate(_state(mode), _snap((giver, command)))
    assert state.mode is TRANSITIONS[(mode, command)]
    assert [(d.command, d.accepted, d.mode_before, d.mode_after) for d in decisions] == [
        (command, True, mode, state.mode)]


@pytest.mark.parametrize(("mode", "command"), [(m, c) for m, c in itertools.product(Mode, COMMANDS)
                                               if (m, c) not in TRANSITIONS])  # fmt: skip
def test_a_pair_missing_from_the_table_changes_nothing(mode: Mode, command: str) -> None:
    before = _state(mode)
    state, decisions = arbitrate(before, _snap((WORKER, command)))
    assert state == before
    assert len(decisions) == 1 and not decisions[0].accepted


@pytest.mark.parametrize("command", [c for c in COMMANDS if GIVEN_BY.get(c) != "anyone"])
def test_only_the_locked_worker_commands_an_active_mode(command: str) -> None:
    before = _state(Mode.FOLLOW)
    state, decisions = arbitrate(before, _snap((OTHER, command)))
    assert state == before and decisions[0].reason == f"track {OTHER} is not the locked worker ({WORKER})"


def test_latched_modes_ignore_every_command_even_from_the_worker() -> None:
    for mode in LATCHED:
        before = ArbiterState(mode=mode, locked=WORKER)
        state, decisions = arbitrate(before, _snap(*((WORKER, c) for c in COMMANDS)))
        assert state == before and not any(d.accepted for d in decisions)


def test_the_emergency_stop_is_applied_before_the_other_commands_of_its_tick() -> None:
    state, decisions = arbitrate(_state(Mode.LOCKED), _snap((WORKER, "follow"), (OTHER, "emergency_stop")))
    assert state.mode is Mode.ESTOP
    assert [(d.command, d.accepted) for d in decisions] == [("emergency_stop", True), ("follow", False)]


@pytest.mark.parametrize(("mode", "event"), sorted((k for k in EVENTS if k[1] != "release"), key=str))
def test_every_event_row_leads_where_the_table_says(mode: Mode, event: str) -> None:
    before = _state(mode)
    snap = _snap(reset=event == "reset")
    state, decisions = arbitrate(before, snap, NavReport(event) if event != "reset" else NavReport())
    target = EVENTS[(mode, event)]
    expected = (Mode.LOCKED if before.locked is not None else Mode.IDLE) if target == HOLD else target
    assert state.mode is expected and decisions[0].command == event and decisions[0].accepted


def test_a_lost_worker_is_released_where_the_release_rows_say() -> None:
    authority = Authority(reacquire_within=0.0)
    for mode in (Mode.LOCKED, Mode.FOLLOW, Mode.PAUSE, Mode.NAVIGATE, Mode.RETURN):
        before = ArbiterState(mode=mode, locked=7)  # track 7 is not known any more
        state, decisions = arbitrate(before, _snap(), authority=authority)
        assert state.locked is None and state.vacated_at == 10.0
        assert state.mode is EVENTS.get((mode, "release"), Mode.IDLE)
        assert decisions[0].command == "release"


def test_the_function_is_pure_the_state_given_is_not_changed() -> None:
    before = _state(Mode.IDLE)
    after, _ = arbitrate(before, _snap((WORKER, "lock")))
    assert before == ArbiterState(nav_start=(0.0, 0.0)) and after.locked == WORKER and after.mode is Mode.LOCKED
