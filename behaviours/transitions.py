"""The mode machine's transition tables (seed 002 §2.3), in one place.

``TRANSITIONS[(mode, command)]`` is the mode a command leads to from ``mode``; a pair missing
from the table leaves the mode unchanged and the command is ignored. Who may give it is
:data:`GIVEN_BY`'s word: the locked worker (the default), ``anyone`` in view (the emergency
stop: stopping is always safe) or, while nobody is locked, ``whoever_waves`` (``lock`` locks
the person who waved).

``EVENTS[(mode, event)]`` is where the robot's own events lead: the operator's deliberate
``reset`` of the emergency stop, navigation that ``arrived`` or found its goal
``unreachable`` (:data:`HOLD`: hold for the locked worker, idle if there is none), and the
``release`` of a lock whose worker was lost or no longer looks like her (a mode missing
from the ``release`` rows falls back to idle). :data:`LATCHED` modes ignore every command.

:func:`behaviours.arbitration.arbitrate` applies the tables; adding a mode is a member of
:class:`agribot.core.vocabulary.Mode`, its rows here and its behaviour in
``behaviours.tree.MODE_ACTIONS`` (README "Adding a mode").
"""

from __future__ import annotations

from typing import Literal

from agribot.core.vocabulary import Mode

#: Who may give a command (see the module docstring).
Giver = Literal["locked_worker", "anyone", "whoever_waves"]
GIVEN_BY: dict[str, Giver] = {"emergency_stop": "anyone", "lock": "whoever_waves"}

#: Modes that no command leaves (only an :data:`EVENTS` row does).
LATCHED: frozenset[Mode] = frozenset({Mode.ESTOP})
#: An :data:`EVENTS` target: hold for the locked worker (``locked``), or ``idle`` with nobody locked.
HOLD = "hold"

_ACTIVE = (Mode.LOCKED, Mode.FOLLOW, Mode.PAUSE, Mode.NAVIGATE, Mode.RETURN)

TRANSITIONS: dict[tuple[Mode, str], Mode] = {
    (Mode.IDLE, "lock"): Mode.LOCKED,
    (Mode.IDLE, "emergency_stop"): Mode.ESTOP,
}
for _m in _ACTIVE:
    TRANSITIONS[(_m, "unlock")] = Mode.IDLE
    TRANSITIONS[(_m, "emergency_stop")] = Mode.ESTOP
    TRANSITIONS[(_m, "navigate")] = Mode.NAVIGATE
    TRANSITIONS[(_m, "return")] = Mode.RETURN
    TRANSITIONS[(_m, "follow")] = Mode.FOLLOW
TRANSITIONS[(Mode.FOLLOW, "pause")] = Mode.PAUSE
TRANSITIONS[(Mode.NAVIGATE, "pause")] = Mode.LOCKED  # halt and wait for the worker
TRANSITIONS[(Mode.RETURN, "pause")] = Mode.LOCKED

EVENTS: dict[tuple[Mode, str], Mode | str] = {
    (Mode.ESTOP, "reset"): Mode.IDLE,
    # a lost worker's errand goes on (and the latch holds): the robot keeps her goal
    (Mode.NAVIGATE, "release"): Mode.NAVIGATE,
    (Mode.RETURN, "release"): Mode.RETURN,
    (Mode.ESTOP, "release"): Mode.ESTOP,
}
for _m in (Mode.NAVIGATE, Mode.RETURN):
    EVENTS[(_m, "arrived")] = HOLD
    EVENTS[(_m, "unreachable")] = HOLD
del _m


def next_mode(mode: Mode, command: str) -> Mode | None:
    """The mode after ``command`` in ``mode``, or None if it does not apply."""
    return TRANSITIONS.get((mode, command))


def after_event(mode: Mode, event: str, locked: int | None) -> Mode | None:
    """The mode after the robot's own ``event`` in ``mode`` (None: the event does not apply;
    ``release`` always applies: idle unless the mode has a row)."""
    after = EVENTS.get((mode, event))
    if after is None:
        return Mode.IDLE if event == "release" else None
    if after == HOLD:
        return Mode.LOCKED if locked is not None else Mode.IDLE
    return Mode(after)


def given_by(command: str) -> Giver:
    """Who may give ``command``."""
    return GIVEN_BY.get(command, "locked_worker")
