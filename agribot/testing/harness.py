"""A tree harness: the mode machine ticked on snapshots, with named workers instead of track ids.

:class:`TreeHarness` builds the real tree (:func:`behaviours.tree.create_tree`, in a blackboard
namespace of its own) and the real command gate, places the named workers in front of the robot
and, each 10 Hz tick, turns a :class:`~agribot.testing.script.Script`'s outputs for them into
one :class:`~agribot.core.contracts.Snapshot`: their gestures through the gate into commands,
the locked worker's scripted activity, scripted commands straight to the tree. It records the
mode after every tick and every decision with the worker's name, so a test says
``h.run(until=4); assert h.mode is Mode.FOLLOW and h.locked == "anna"``.

No perception, no control: a worker is where the test puts her (robot frame, metres), the robot
stays where it is unless the test moves it (:meth:`TreeHarness.move_robot`).
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import py_trees

from agribot.commands import CommandGateFilter
from agribot.config.robot import CommandGate
from agribot.core.contracts import CommandEvent, Decision, Goal, Person, Snapshot
from agribot.core.vocabulary import Mode
from agribot.gestures import default_command_map
from agribot.recognisers.base import Estimate
from agribot.testing.script import Script
from behaviours.keys import tree_namespace
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, release_namespace, snapshot_writer, tree_reader

TICK = 0.1  # [s] the mission default (10 Hz)
#: Where the n-th named worker stands by default: robot frame (x forward, y left) [m].
DEFAULT_PLACES = ((3.0, 0.0), (3.0, 1.5), (3.0, -1.5), (4.5, 0.75), (4.5, -0.75), (6.0, 0.0))
DEFAULT_SITES = {"site": (20.0, 0.0)}  # world [m]: where "navigate" goes


@dataclass(frozen=True)
class HarnessDecision:
    """One decision of the tree, with the name of the worker behind its track ("" for the robot's
    own events: reset, release of nobody, a navigation's end)."""

    t: float  # [s]
    worker: str
    command: str
    gesture: str
    accepted: bool
    why: str
    before: Mode
    after: Mode


@dataclass
class _Worker:
    name: str
    track: int
    x: float
    y: float
    present: bool = True  # her track exists (she may be unseen: see ``seen``)
    seen: bool = True  # in this tick's view
    target_ok: bool = True  # a fresh following point
    radial_speed: float = 0.0  # [m/s] away from the robot


class TreeHarness:
    """The tree and the command gate, ticked on snapshots built from a script of named workers.

    ``workers``: names (or name -> robot-frame (x, y) [m]) placed in front of the robot; every
    worker the ``script`` names is added too, in order of appearance, at :data:`DEFAULT_PLACES`.
    ``config`` is the tree's :class:`~behaviours.modes.TreeConfig` (its namespace is replaced by
    the harness's own); ``gate`` and ``command_map`` the command gate's settings and the
    gesture -> command map (defaults: the mission defaults); ``sites``/``target_site`` where
    ``navigate`` drives; ``tick`` [s] the tick length.
    """

    def __init__(self, script: Script | None = None, workers: Sequence[str] | Mapping[str, tuple[float, float]] = (),
                 *, config: TreeConfig | None = None, gate: CommandGate | None = None,
                 command_map: Mapping[str, str] | None = None, sites: Mapping[str, tuple[float, float]] | None = None,
                 target_site: str | None = "site", pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 tick: float = TICK) -> None:  # fmt: skip
        self.script = script if script is not None else Script()
        self.namespace = tree_namespace()
        self.tree = create_tree(dataclasses.replace(config or TreeConfig(), namespace=self.namespace))
        self.writer, self.reader = snapshot_writer(self.namespace), tree_reader(self.namespace)
        weakref.finalize(self, release_namespace, self.namespace)
        self.gate = CommandGateFilter(gate or CommandGate(), command_map if command_map is not None
                                      else default_command_map())  # fmt: skip
        self.sites = dict(DEFAULT_SITES if sites is None else sites)
        self.target_site = target_site
        self.pose = pose
        self.tick_s = tick
        self.t = 0.0
        self._workers: dict[str, _Worker] = {}
        workers = [workers] if isinstance(workers, str) else workers  # one name, not its letters
        places = dict(workers) if isinstance(workers, Mapping) else {}
        for name in [*workers, *(w for w in self.script.workers if w not in workers)]:
            self.add_worker(name, *places.get(name, DEFAULT_PLACES[len(self._workers) % len(DEFAULT_PLACES)]))
        self.history: list[tuple[float, Mode]] = []  # (t [s], mode after that tick)
        self.decisions: list[HarnessDecision] = []
        self._pending_reset = False

    # ------------------------------------------------------------------ the scene
    def add_worker(self, name: str, x: float, y: float) -> None:
        """Place one more named worker at robot-frame (``x``, ``y``) [m]; she gets the next track."""
        if name in self._workers:
            raise ValueError(f"worker {name!r} is already in the harness")
        self._workers[name] = _Worker(name, len(self._workers) + 1, float(x), float(y))

    def _worker(self, name: str) -> _Worker:
        try:
            return self._workers[name]
        except KeyError:
            raise KeyError(f"no worker {name!r} in the harness; workers: {', '.join(self._workers)}") from None

    def place(self, name: str, x: float, y: float, radial_speed: float = 0.0) -> None:
        """Move worker ``name`` to robot-frame (``x``, ``y``) [m] (moving away at ``radial_speed`` [m/s])."""
        w = self._worker(name)
        w.x, w.y, w.radial_speed = float(x), float(y), float(radial_speed)

    def leave(self, name: str) -> None:
        """Worker ``name`` is gone: her track ends (not seen, not known to the tracker)."""
        w = self._worker(name)
        w.present = w.seen = False
        self.gate.forget(w.track)

    def come_back(self, name: str, new_track: bool = False) -> None:
        """Worker ``name`` is back in view (on a new track if ``new_track``: the tracker lost her)."""
        w = self._worker(name)
        if new_track:
            w.track = max(v.track for v in self._workers.values()) + 1
        w.present = w.seen = w.target_ok = True

    def lose_target(self, name: str, lost: bool = True) -> None:
        """Worker ``name`` is in view but without a fresh following point (``lost``), or has one again."""
        self._worker(name).target_ok = not lost

    def move_robot(self, x: float, y: float, heading: float = 0.0) -> None:
        """Put the robot at world (``x``, ``y``) [m], ``heading`` [rad] (the snapshot's pose)."""
        self.pose = (float(x), float(y), float(heading))

    def reset_estop(self) -> None:
        """The operator's deliberate reset of the emergency stop, on the next tick."""
        self._pending_reset = True

    def track(self, name: str) -> int:
        """The track id the harness gave worker ``name`` (tests need not know it)."""
        return self._worker(name).track

    def worker_of(self, track: int | None) -> str:
        """The name of the worker on ``track`` ("" for none)."""
        return next((w.name for w in self._workers.values() if w.track == track), "")

    # ------------------------------------------------------------------ ticking
    def tick(self, n: int = 1, *, commands: Iterable[tuple[str, str]] = (), identity_doubt: str | None = None,
             owners: Iterable[str] = ()) -> TreeHarness:  # fmt: skip
        """Tick ``n`` times. ``commands``: (worker, command) pairs given straight to the tree on the
        first tick; ``identity_doubt``: why the locked track may no longer be its worker;
        ``owners``: workers on other tracks who look like the lock owner (re-identification)."""
        extra = list(commands)
        for _ in range(n):
            self._tick_once(extra, identity_doubt, tuple(owners))
            extra = []
        return self

    def command(self, worker: str, command: str, **kw: object) -> TreeHarness:
        """One tick in which ``worker`` gives ``command`` (past the gesture recogniser and the gate)."""
        return self.tick(commands=[(worker, command)], **kw)  # type: ignore[arg-type]

    def run(self, until: float) -> TreeHarness:
        """Tick until the clock reaches ``until`` [s] (the last tick is the one before it)."""
        while self.t < until - 1e-9:
            self._tick_once([], None, ())
        return self

    def run_for(self, seconds: float) -> TreeHarness:
        """Tick for ``seconds`` [s] more."""
        return self.run(self.t + seconds)

    def _tick_once(self, extra: list[tuple[str, str]], doubt: str | None, owners: tuple[str, ...]) -> None:
        t = round(self.t, 9)
        locked_before = self.locked_track
        cmds: list[CommandEvent] = []
        for w in self._workers.values():
            if not w.seen:
                continue
            found = self.script.label("gesture", w.name, t)
            estimate = Estimate(found[0], found[1], t) if found is not None else None
            event = self.gate.update(w.track, estimate, t)
            if event is not None:
                cmds.append(event)
            cmds += [CommandEvent(w.track, g, c, t, 0.95)
                     for c, g in self.script.commands_between(w.name, t, t + self.tick_s)]  # fmt: skip
        cmds += [CommandEvent(self._worker(name).track, "scripted", c, t, 0.95) for name, c in extra]
        activity = self.script.label("activity", self.worker_of(locked_before), t) if locked_before else None
        people = tuple(Person(w.track, w.x, w.y, w.target_ok, w.radial_speed) for w in self._workers.values() if w.seen)
        self.writer.snapshot = Snapshot(
            t=t, pose=self.pose, commands=tuple(cmds), people=people,
            locked_activity=activity[0] if activity else None,
            known_tracks=frozenset(w.track for w in self._workers.values() if w.present),
            sites=self.sites, target_site=self.target_site, operator_reset=self._pending_reset,
            identity_doubt=doubt, owner_tracks=frozenset(self.track(o) for o in owners),
        )  # fmt: skip
        self._pending_reset = False
        self.tree.tick()
        self.decisions += [self._named(d) for d in self.reader.decisions]
        self.history.append((t, self.mode))
        self.t = round(t + self.tick_s, 9)

    def _named(self, d: Decision) -> HarnessDecision:
        return HarnessDecision(d.t, self.worker_of(d.track_id) if d.track_id >= 0 else "", d.command, d.gesture,
                               d.accepted, d.reason, d.mode_before, d.mode_after)  # fmt: skip

    # ------------------------------------------------------------------ what the tree decided
    @property
    def mode(self) -> Mode:
        """The mode after the last tick."""
        return self.reader.mode

    @property
    def locked_track(self) -> int | None:
        """The locked track (None: nobody), after the last tick."""
        return self.reader.locked_id if self.reader.exists("locked_id") else None

    @property
    def locked(self) -> str | None:
        """The name of the locked worker (None: nobody), after the last tick."""
        track = self.locked_track
        return (self.worker_of(track) or None) if track is not None else None

    @property
    def goal(self) -> Goal:
        """The goal the active mode's behaviour wrote on the last tick."""
        return self.reader.goal

    @property
    def tip(self) -> str:
        """The name of the behaviour the last tick ended on (``tree.tip().name``)."""
        tip = self.tree.tip()
        return tip.name if tip is not None else ""

    @property
    def nav_start(self) -> tuple[float, float] | None:
        """Where navigation was first activated (world [m]), if it was."""
        return self.reader.nav_start

    @property
    def last_decision(self) -> HarnessDecision:
        """The most recent decision (raises if there was none)."""
        if not self.decisions:
            raise AssertionError("the tree has decided nothing yet")
        return self.decisions[-1]

    def tick_decisions(self) -> list[HarnessDecision]:
        """The decisions of the last tick only."""
        return [self._named(d) for d in self.reader.decisions]

    def accepted(self, worker: str | None = None, command: str | None = None) -> list[HarnessDecision]:
        """Accepted decisions, of ``worker`` and/or ``command`` if given."""
        return [d for d in self.decisions if d.accepted and worker in (None, d.worker) and command in (None, d.command)]

    def ignored(self, worker: str | None = None, command: str | None = None) -> list[HarnessDecision]:
        """Ignored commands, of ``worker`` and/or ``command`` if given."""
        return [d for d in self.decisions if not d.accepted and worker in (None, d.worker)
                and command in (None, d.command)]  # fmt: skip

    def mode_at(self, t: float) -> Mode:
        """The mode after the last tick at or before ``t`` [s] (idle before the first)."""
        mode = Mode.IDLE
        for when, m in self.history:
            if when > t + 1e-9:
                break
            mode = m
        return mode

    def mode_changes(self) -> list[tuple[float, Mode]]:
        """(t [s], mode) at every tick whose mode differs from the tick before (idle at the start)."""
        out, prev = [], Mode.IDLE
        for t, m in self.history:
            if m is not prev:
                out.append((t, m))
                prev = m
        return out

    def modes_entered(self) -> list[Mode]:
        """The modes entered, in order (without times)."""
        return [m for _, m in self.mode_changes()]

    def time_in(self, mode: Mode) -> float:
        """Seconds spent in ``mode`` so far."""
        return sum(self.tick_s for _, m in self.history if m is mode)

    def behaviour(self) -> py_trees.behaviour.Behaviour | None:
        """The tree's tip behaviour object (for assertions on a behaviour's own state)."""
        return self.tree.tip()

    def __repr__(self) -> str:
        who = ", ".join(f"{w.name}=track {w.track}" for w in self._workers.values())
        return f"TreeHarness(t={self.t:g} s, mode={self.mode.value}, locked={self.locked}, {who})"
