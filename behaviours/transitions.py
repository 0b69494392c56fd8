"""The mode machine's transition table (seed 002 §2.3), in one place.

``TRANSITIONS[(mode, command)]`` is the mode a command from the *locked* worker leads to;
a pair missing from the table leaves the mode unchanged and the command is ignored.
While nobody is locked only ``lock`` (it locks the person who waved) and ``emergency_stop``
count. The emergency stop is obeyed from anyone, in every mode (``ModeArbiter``), and latches: no
gesture leaves it; only the operator's deliberate reset (README) does.
"""

from __future__ import annotations

from agribot.core.vocabulary import Mode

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
del _m


def next_mode(mode: Mode, command: str) -> Mode | None:
    """The mode after ``command`` from the locked worker, or None if it does not apply."""
    return TRANSITIONS.get((mode, command))
