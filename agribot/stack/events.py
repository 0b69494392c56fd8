"""The robot stack's event log: what the robot decided, as ``events.jsonl`` records.

One writer for every runner (simulator, recording, live robot): per tick, in this order,
``command_accepted`` / ``command_ignored`` (track, [worker,] gesture, command, why),
``lock_released`` / ``lock_reacquired`` (track, [worker,] why), ``plan`` (mode, points,
length_m, why: a new planned path), ``mode_change`` (from, to, why, ``locked_worker`` or
``locked_track``) and ``safety`` (the governor's rules when they change). Times are rounded
to the microsecond.

Who a track is can only be said where someone knows it: the simulator passes ``name_of``
(track id -> the worker behind it, its ground truth) and the records carry ``worker`` and
``locked_worker``; without it (recordings, live robots) they carry the track id only. Ground
truth events (collisions, identity switches, violations) are the simulator recorder's, appended
to the same list after the stack's records of the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from agribot.core.contracts import Decision, Goal
from agribot.core.vocabulary import Mode, is_command

#: track id -> the person behind it ("" unknown); the simulator's ground truth
NameOf = Callable[[int | None], str]


class EventLog:
    """Appends one tick's decision records to :attr:`records` (a list others may append to)."""

    def __init__(self, name_of: NameOf | None = None, records: list[dict[str, Any]] | None = None) -> None:
        self.name_of = name_of
        self.records: list[dict[str, Any]] = [] if records is None else records
        #: (t [s], mode, path (N, 2) world [m]) of every new plan, for the report's map
        self.plans: list[tuple[float, str, np.ndarray]] = []
        self._mode: Mode | None = None
        self._safety: tuple[str, ...] = ()
        self._last_path: np.ndarray | None = None

    def _who(self, record: dict[str, Any], track: int | None) -> None:
        if self.name_of is not None:
            record["worker"] = self.name_of(track) if track is not None and track >= 0 else ""

    def tick(self, t: float, mode: Mode, goal: Goal, decisions: list[Decision], locked: int | None,
             interventions: tuple[str, ...]) -> None:  # fmt: skip
        """Record the tick at ``t`` [s]: its decisions, a new plan, a mode change, new safety rules."""
        t = round(t, 6)
        out = self.records
        for d in decisions:
            if d.command in ("release", "reacquire"):  # the lock ended (lost, identity doubt) or moved
                rec: dict[str, Any] = {"t": t, "type": "lock_released" if d.command == "release" else "lock_reacquired",
                                       "track": d.track_id}  # fmt: skip
                self._who(rec, d.track_id)
                rec["why"] = d.reason
                out.append(rec)
            elif is_command(d.command):  # a registered command (not a robot event: arrived, reset)
                rec = {"t": t, "type": "command_accepted" if d.accepted else "command_ignored", "track": d.track_id}
                self._who(rec, d.track_id)
                rec.update(gesture=d.gesture, command=d.command, why=d.reason)
                out.append(rec)
        if goal.path is not None and goal.path is not self._last_path:  # a new (re)plan
            self._last_path = goal.path
            self.plans.append((t, mode.value, goal.path))
            out.append({"t": t, "type": "plan", "mode": mode.value, "points": len(goal.path),
                        "length_m": round(float(np.linalg.norm(np.diff(goal.path, axis=0), axis=1).sum()), 2),
                        "why": goal.reason})  # fmt: skip
        if mode is not self._mode:
            why = next((d.reason for d in reversed(decisions) if d.accepted), goal.reason)
            rec = {"t": t, "type": "mode_change", "from": self._mode.value if self._mode else None,
                   "to": mode.value, "why": why}  # fmt: skip
            if self.name_of is not None:
                rec["locked_worker"] = self.name_of(locked)
            else:
                rec["locked_track"] = locked
            out.append(rec)
            self._mode = mode
        if interventions != self._safety:
            if interventions:
                out.append({"t": t, "type": "safety", "rules": list(interventions), "mode": mode.value})
            self._safety = interventions
