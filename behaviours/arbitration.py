"""Mode arbitration as a pure function: (state, snapshot) -> (state, decisions).

:func:`arbitrate` applies one tick's events and commands to the mode machine's state using
the tables of :mod:`behaviours.transitions`; the :class:`~behaviours.modes.ModeArbiter`
behaviour only reads the state and the snapshot from its blackboard and writes the result.

Who is obeyed (README "Who the robot obeys"):
- the emergency stop from anyone in view, in every mode, locked or not (stopping is always
  safe); every other command only from the locked worker;
- while nobody is locked, ``lock`` locks the person who waved -- except while the robot is
  away on the errand of a worker it lost (navigate, return: it keeps her goal, no new lock
  while it moves), and, after a worker was lost, only as ``authority`` allows (``takeover``,
  ``takeover_after``); the lost worker herself (``Snapshot.owner_tracks``) may always lock again;
- a locked track whose identity evidence no longer matches the worker who locked
  (``Snapshot.identity_doubt``) is released: the robot holds and waits for a new lock gesture;
- when the locked worker is out of sight and exactly one other track in view looks like her
  where she could have walked (``Snapshot.owner_tracks``), the lock moves to that track
  (re-identification: a split track or her return keeps her lock and the mode); her lock is
  kept ``authority.reacquire_within`` seconds after her track is gone (the robot holds:
  there is no one to follow), and only then released as lost.
Every command is recorded as a :class:`~agribot.core.contracts.Decision`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from agribot.config.robot import Authority
from agribot.core.contracts import CommandEvent, Decision, Snapshot
from agribot.core.vocabulary import Mode
from behaviours.transitions import LATCHED, after_event, given_by, is_urgent, next_mode


@dataclass(frozen=True)
class ArbiterState:
    """The mode machine's state between ticks.

    ``locked``: the locked track (None: nobody); ``nav_start``: world (x, y) [m] where
    navigation was first activated; ``vacated_at`` [s]: when the last worker was lost (not
    unlocked); ``missing_since`` [s]: since when the locked worker's track is gone.
    """

    mode: Mode = Mode.IDLE
    locked: int | None = None
    nav_start: tuple[float, float] | None = None
    vacated_at: float | None = None
    missing_since: float | None = None


@dataclass(frozen=True)
class NavReport:
    """What the active navigation behaviour said last tick: ``status`` (running, waiting,
    arrived, unreachable, or "" before any) and ``reason``."""

    status: str = ""
    reason: str = ""


NO_NAVIGATION = NavReport()
DEFAULT_AUTHORITY = Authority()


def arbitrate(state: ArbiterState, snap: Snapshot, nav: NavReport = NO_NAVIGATION,
              authority: Authority = DEFAULT_AUTHORITY) -> tuple[ArbiterState, list[Decision]]:  # fmt: skip
    """Apply this tick's events (operator reset, lost or re-identified worker, navigation's end)
    and then its commands (the emergency stop first) to ``state``; returns the new state and a
    :class:`Decision` per event and command, in that order."""
    decisions: list[Decision] = []
    s = state

    def record(track: int, command: str, gesture: str, ok: bool, why: str, before: Mode, after: Mode) -> None:
        decisions.append(Decision(snap.t, track, command, gesture, ok, why, before, after))

    reset = after_event(s.mode, "reset", s.locked) if snap.operator_reset else None
    if reset is not None:
        record(-1, "reset", "", True, "operator reset the emergency stop", s.mode, reset)
        s = replace(s, mode=reset, locked=None, vacated_at=None)
    s = _follow_the_worker(s, snap, authority, record)
    after = after_event(s.mode, nav.status, s.locked) if nav.status not in ("", "release", "reset") else None
    if after is not None:
        detail = f": {nav.reason}" if nav.status == "unreachable" and nav.reason else ""
        record(-1, nav.status, "", True, f"navigation {nav.status}{detail}", s.mode, after)
        s = replace(s, mode=after)
    for cmd in sorted(snap.commands, key=lambda c: not is_urgent(c.command)):  # the emergency stop first
        before = s.mode
        s, ok, why = _command(s, snap, cmd, authority)
        decisions.append(Decision(snap.t, cmd.track_id, cmd.command, cmd.gesture, ok, why, before, s.mode))
    return s, decisions


def _follow_the_worker(s: ArbiterState, snap: Snapshot, authority: Authority, record) -> ArbiterState:  # type: ignore[no-untyped-def]
    """Re-identification, the lost-worker timeout and identity doubt: who holds the lock now."""
    if s.locked is not None and snap.person(s.locked) is None and len(snap.owner_tracks) == 1:
        new = next(iter(snap.owner_tracks))  # she is on another track now (re-identified)
        record(new, "reacquire", "", True, f"locked worker re-identified on track {new} (was {s.locked})", s.mode,
               s.mode)  # fmt: skip
        s = replace(s, locked=new, missing_since=None)
    lost = None
    if s.locked is not None and s.locked in snap.known_tracks:
        if s.missing_since is not None:
            s = replace(s, missing_since=None)
    elif s.locked is not None:  # her track is gone: hold her lock a while, she may be re-identified
        s = replace(s, missing_since=snap.t if s.missing_since is None else s.missing_since)
        assert s.missing_since is not None
        if snap.t - s.missing_since >= authority.reacquire_within - 1e-9:
            lost = "locked worker lost"
    if lost is None and s.locked is not None and snap.identity_doubt is not None:
        lost = f"identity doubt: {snap.identity_doubt}; waiting for a new lock gesture"
    if lost is not None:
        assert s.locked is not None
        after = after_event(s.mode, "release", s.locked)
        assert after is not None
        record(s.locked, "release", "", True, lost, s.mode, after)
        s = replace(s, mode=after, locked=None, vacated_at=snap.t, missing_since=None)
    return s


def _command(s: ArbiterState, snap: Snapshot, cmd: CommandEvent,
             authority: Authority) -> tuple[ArbiterState, bool, str]:  # fmt: skip
    """One command against the tables: the new state, whether it was obeyed, and why."""
    if s.mode in LATCHED:
        return s, False, f"{s.mode.value.replace('_', ' ')} is latched"
    giver = given_by(cmd.command)
    if giver == "anyone":
        new = next_mode(s.mode, cmd.command)
        if new is None:
            return s, False, f"{cmd.command} has no effect in {s.mode.value}"
        who = "the locked worker" if cmd.track_id == s.locked else f"track {cmd.track_id} (anyone may stop)"
        return replace(s, mode=new), True, f"{cmd.gesture} from {who}"
    if s.locked is None:
        if giver != "whoever_waves":
            return s, False, "nobody is locked"
        new = next_mode(s.mode, cmd.command)
        refused = _lock_refused(s, snap, cmd.track_id, authority) if new is not None else \
            f"the robot is on its worker's errand ({s.mode.value}): lock once it has stopped"  # fmt: skip
        if refused is not None or new is None:
            return s, False, str(refused)
        return replace(s, locked=cmd.track_id, mode=new, vacated_at=None), True, f"locked onto track {cmd.track_id}"
    if cmd.track_id != s.locked:
        return s, False, f"track {cmd.track_id} is not the locked worker ({s.locked})"
    new = next_mode(s.mode, cmd.command)
    if new is Mode.RETURN and s.nav_start is None:
        return s, False, "no navigation start recorded yet"
    if new is Mode.NAVIGATE and snap.target_site is None:
        return s, False, "the mission has no site to navigate to"
    if new is None:
        return s, False, f"{cmd.command} has no effect in {s.mode.value}"
    if new is Mode.NAVIGATE and s.nav_start is None:
        s = replace(s, nav_start=(snap.pose[0], snap.pose[1]))
    if not new.spec.holds_lock and not new.spec.latched:  # idle: the worker let the robot go
        s = replace(s, locked=None, vacated_at=None)
    return replace(s, mode=new), True, f"{cmd.gesture} from the locked worker"


def _lock_refused(s: ArbiterState, snap: Snapshot, track_id: int, authority: Authority) -> str | None:
    """Why a lock from ``track_id`` while nobody is locked is refused, or None."""
    if s.vacated_at is None or track_id in snap.owner_tracks:
        return None
    a = authority
    if not a.takeover:
        return "takeover is off: only the worker who was locked may lock again"
    wait = s.vacated_at + a.takeover_after - snap.t
    if wait > 1e-9:
        return f"another person may take over {a.takeover_after:g} s after the worker was lost ({wait:.1f} s left)"
    return None
