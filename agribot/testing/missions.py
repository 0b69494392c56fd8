"""Small in-memory missions for tests: build one in a few lines, run it in the simulator, ask what
the robot did by worker name.

:func:`tiny_mission` makes a validated :class:`~agribot.mission.Mission` (an open 20 x 10 m
field, the robot at its west end looking east, the scripted recognisers unless told otherwise)
from :func:`worker` builders whose methods are the mission file's script steps;
:func:`run_mission` runs it (optionally with a :class:`~agribot.testing.script.Script` of
recogniser outputs in place of the mission's recognisers) and returns a :class:`MissionResult`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agribot.core.vocabulary import Mode
from agribot.mission import Mission
from agribot.report.expectations import Check, check_all
from agribot.report.recorder import Recorder
from agribot.runtime import MissionRunner
from agribot.testing.script import Script

#: The tiny field: its size [m], the robot's pose and where the n-th worker stands by default.
FIELD = (20.0, 10.0)
ROBOT_POSE = (2.0, 5.0, 0.0)  # x, y [m], heading [rad]: looking east along the field
WORKER_PLACES = ((6.0, 5.0), (6.5, 6.5), (6.5, 3.5), (8.0, 5.0), (8.0, 7.0), (8.0, 3.0))


class WorkerBuilder:
    """One worker of a :func:`tiny_mission`: her pose and script, built step by step (each method
    is the mission file's script step of the same name and returns the builder)."""

    def __init__(self, id: str, x: float | None = None, y: float | None = None,
                 heading: float = math.pi, height: float = 1.7) -> None:  # fmt: skip
        self.id, self.x, self.y, self.heading, self.height = id, x, y, heading, height
        self.steps: list[dict[str, Any]] = []

    def _step(self, step: dict[str, Any], at: float | None) -> WorkerBuilder:
        self.steps.append({"at": at, **step} if at is not None else step)
        return self

    def gesture(self, name: str, at: float | None = None, for_: float = 2.0) -> WorkerBuilder:
        """Perform gesture ``name`` (any registered one) for ``for_`` seconds."""
        return self._step({"gesture": name, "for": for_}, at)

    def stand(self, seconds: float, at: float | None = None) -> WorkerBuilder:
        """Stand still for ``seconds``."""
        return self._step({"stand": seconds}, at)

    def walk_to(self, x: float, y: float, speed: float = 1.0, at: float | None = None) -> WorkerBuilder:
        """Walk to world (``x``, ``y``) [m] at ``speed`` [m/s]."""
        return self._step({"walk_to": [x, y], "speed": speed}, at)

    def turn(self, heading: float | str, at: float | None = None) -> WorkerBuilder:
        """Turn to ``heading`` [deg], or ``"robot"`` to face the robot."""
        return self._step({"turn": heading}, at)

    def harvest(self, posture: str = "standing", for_: float = 10.0, side: str = "left",
                at: float | None = None) -> WorkerBuilder:  # fmt: skip
        """Harvest in ``posture`` (standing, semi_squat, crouch) for ``for_`` seconds."""
        return self._step({"harvest": posture, "for": for_, "side": side}, at)

    def transition(self, duration: float = 0.8, at: float | None = None) -> WorkerBuilder:
        """Rise and turn to the robot (seed 000's transition)."""
        return self._step({"transition": {"duration": duration}}, at)

    def load(self, for_: float = 5.0, at: float | None = None) -> WorkerBuilder:
        """Load a crate for ``for_`` seconds."""
        return self._step({"load": {"for": for_}}, at)

    def as_dict(self, index: int = 0) -> dict[str, Any]:
        """The mission file's entry for this worker (default pose: the ``index``-th place)."""
        px, py = WORKER_PLACES[index % len(WORKER_PLACES)]
        x = self.x if self.x is not None else px
        y = self.y if self.y is not None else py
        return {"id": self.id, "height": self.height, "pose": [x, y, self.heading], "script": list(self.steps)}


def worker(id: str, x: float | None = None, y: float | None = None, heading: float = math.pi,
           height: float = 1.7) -> WorkerBuilder:  # fmt: skip
    """A worker for :func:`tiny_mission`: at world (``x``, ``y``) [m] (default: a free place in
    front of the robot), facing ``heading`` [rad] (default west, towards the robot)."""
    return WorkerBuilder(id, x, y, heading, height)


def tiny_mission(*workers: WorkerBuilder, duration: float = 20.0, name: str = "tiny", seed: int = 0,
                 recognisers: str | Mapping[str, Any] = "scripted", gestures: Mapping[str, str] | None = None,
                 expect: Sequence[Mapping[str, Any]] = (), plugins: Sequence[str] = (),
                 **sections: Any) -> Mission:  # fmt: skip
    """A validated mission on the tiny field (see the module docstring).

    ``recognisers``: one family for both (``scripted``: the script's own labels, exact;
    ``oracle``; ``neural``: the shipped networks) or the mission file's mapping; ``gestures``:
    gesture -> command overrides; ``expect``: the mission file's expectations; ``plugins``:
    files or modules registering vocabulary; any other mission section by keyword
    (``robot={"pose": [1, 5, 0]}``, ``world={...}``, ``command_gate={...}``).
    """
    rec = {"gesture": recognisers, "activity": recognisers} if isinstance(recognisers, str) else dict(recognisers)
    data: dict[str, Any] = {
        "name": name, "seed": seed, "duration": duration,
        "world": {"size": list(FIELD)}, "robot": {"pose": list(ROBOT_POSE)},
        "workers": [w.as_dict(i) for i, w in enumerate(workers)], "recognisers": rec,
    }  # fmt: skip
    for key, value in sections.items():
        data[key] = {**data[key], **value} if isinstance(data.get(key), dict) and isinstance(value, dict) else value
    if gestures:
        data["gestures"] = dict(gestures)
    if expect:
        data["expect"] = [dict(e) for e in expect]
    if plugins:
        data["plugins"] = list(plugins)
    return Mission.model_validate(data)


@dataclass
class MissionResult:
    """A finished simulated run, asked by worker name."""

    mission: Mission
    recorder: Recorder

    @property
    def events(self) -> list[dict[str, Any]]:
        """The run's ``events.jsonl`` records."""
        return self.recorder.events

    def _index(self, t: float) -> int:
        ts = self.recorder.series.t
        return int(np.searchsorted(ts, t + 1e-9, side="right")) - 1

    def mode_at(self, t: float) -> Mode:
        """The mode at the last tick at or before ``t`` [s] (idle before the first)."""
        i = self._index(t)
        return Mode(self.recorder.series.mode[i]) if i >= 0 else Mode.IDLE

    def locked_at(self, t: float) -> str | None:
        """Who held the lock at ``t`` [s] (the simulator's truth of the locked track), or None."""
        i = self._index(t)
        return (self.recorder.series.locked_worker[i] or None) if i >= 0 else None

    def mode_changes(self) -> list[tuple[float, Mode]]:
        """(t [s], mode entered) of every mode change, from the event log."""
        return [(e["t"], Mode(e["to"])) for e in self.events if e["type"] == "mode_change" and e["from"] is not None]

    def modes_entered(self) -> list[Mode]:
        """The modes entered, in order."""
        return [m for _, m in self.mode_changes()]

    def accepted(self, worker: str | None = None, command: str | None = None) -> list[dict[str, Any]]:
        """``command_accepted`` records, of ``worker`` and/or ``command`` if given."""
        return self._commands("command_accepted", worker, command)

    def ignored(self, worker: str | None = None, command: str | None = None) -> list[dict[str, Any]]:
        """``command_ignored`` records, of ``worker`` and/or ``command`` if given."""
        return self._commands("command_ignored", worker, command)

    def _commands(self, kind: str, worker: str | None, command: str | None) -> list[dict[str, Any]]:
        return [e for e in self.events if e["type"] == kind and worker in (None, e.get("worker"))
                and command in (None, e["command"])]  # fmt: skip

    def checks(self) -> list[Check]:
        """Each ``expect:`` entry of the mission, and the check that no safety invariant broke."""
        return check_all(self.recorder)

    def failed(self) -> list[Check]:
        """The checks that failed (empty: the run meets every expectation)."""
        return [c for c in self.checks() if not c.passed]


def run_mission(mission: Mission, script: Script | None = None) -> MissionResult:
    """Run ``mission`` in the simulator; a ``script`` replaces the gesture and/or activity
    recogniser (each kind it has spans of) with its outputs for whoever is behind each track."""
    kinds = {s.kind for s in script.spans} if script is not None else set()
    gesture = script.recogniser("gesture") if script is not None and "gesture" in kinds else None
    activity = script.recogniser("activity") if script is not None and "activity" in kinds else None
    runner = MissionRunner(mission, gesture=gesture, activity=activity)
    for rec in (gesture, activity):
        if rec is not None:
            rec.name_of = lambda track, r=runner: r.recorder.worker_of(r.tracker, track)  # type: ignore[misc]
    return MissionResult(mission, runner.run())
