"""The mode machine's transition tables (seed 002 §2.3), derived from the vocabulary registry.

Every table here is a live, read-only view of :mod:`agribot.core.vocabulary`: a command's
:class:`~agribot.core.vocabulary.CommandSpec` says which mode it enters from which, a mode's
:class:`~agribot.core.vocabulary.ModeSpec` whether it is latched and where the robot's own
events lead from it. Registering a command or a mode changes these tables; nothing is added here.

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

:func:`behaviours.arbitration.arbitrate` applies the tables (README "Adding a command or a
mode").
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Set as AbstractSet

from agribot.core.vocabulary import (
    HOLD,
    Giver,
    Mode,
    ModeSetView,
    TableView,
    command_spec,
    command_specs,
    event_table,
    is_command,
    transition_table,
)

__all__ = ["EVENTS", "GIVEN_BY", "HOLD", "LATCHED", "TRANSITIONS", "Giver", "after_event", "given_by", "is_urgent",
           "next_mode"]

#: Who may give each registered command (see the module docstring).
GIVEN_BY: Mapping[str, Giver] = TableView(lambda: {c.name: c.given_by for c in command_specs()}, "given by")
#: Modes that no command leaves (only an :data:`EVENTS` row does).
LATCHED: AbstractSet[Mode] = ModeSetView(lambda spec: spec.latched, "latched modes")
#: ``{(mode, command): mode entered}``.
TRANSITIONS: Mapping[tuple[Mode, str], Mode] = TableView(transition_table, "transitions")
#: ``{(mode, event): mode entered, or HOLD}``.
EVENTS: Mapping[tuple[Mode, str], Mode | str] = TableView(event_table, "events")


def next_mode(mode: Mode, command: str) -> Mode | None:
    """The mode after ``command`` in ``mode``, or None if it does not apply."""
    return transition_table().get((mode, command))


def after_event(mode: Mode, event: str, locked: int | None) -> Mode | None:
    """The mode after the robot's own ``event`` in ``mode`` (None: the event does not apply;
    ``release`` always applies: idle unless the mode has a row)."""
    after = event_table().get((mode, event))
    if after is None:
        return Mode.IDLE if event == "release" else None
    if after == HOLD:
        return Mode.LOCKED if locked is not None else Mode.IDLE
    return Mode(after)


def given_by(command: str) -> Giver:
    """Who may give ``command``."""
    return command_spec(command).given_by if is_command(command) else "locked_worker"


def is_urgent(command: str) -> bool:
    """Whether ``command`` is applied before the other commands of its tick (the emergency stop)."""
    return is_command(command) and command_spec(command).urgent
