"""The simulator's adapter around the robot stack: simulated sensors -> stack -> simulated base.

One :class:`MissionRunner` runs one mission in the simulator on the mission clock (10 Hz by
default, never sleeping): each tick the simulator's readings become one
:class:`~agribot.core.sensing.SensorFrame`, :meth:`agribot.stack.RobotStack.step` decides, the
recorder and the invariant monitor score the tick against the simulator's ground truth and
the simulator moves by the governed command. The recording runner (:mod:`agribot.replay`) and
a live robot run the same step.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import py_trees

from agribot.control.monitor import InvariantMonitor
from agribot.control.safety import SafeCommand
from agribot.core.sensing import Odometry, SensorFrame
from agribot.mission import Mission
from agribot.perception.tracking import PersonTracker
from agribot.recognisers.base import Recogniser
from agribot.report.recorder import Recorder
from agribot.sim.simulator import Simulator
from agribot.stack import RobotStack


@dataclass(frozen=True)
class TickTimes:
    """Wall-clock cost of one tick's stages [s] (for ``agribot bench``), in tick order.

    ``sense`` and ``step`` are the simulator (camera, sensors; moving robot and workers) and
    ``record`` the recorder and invariant monitor: none of them runs on a robot. The robot's
    own work is ``localise`` .. ``control`` (:attr:`robot`).
    """

    sense: float
    localise: float
    geometry: float  # deprojection, pitch, robot frame, following point (Eq 12-14) per detection
    tracking: float  # association, lower-limb prediction + fusion, Kalman filters
    recognisers: float  # gesture (every person in view) and activity (the locked worker)
    tree: float
    control: float  # follow / path control and the safety governor
    record: float
    step: float

    @property
    def robot(self) -> float:
        """Seconds of the stages a robot runs (everything but the simulator and recorder)."""
        return self.localise + self.geometry + self.tracking + self.recognisers + self.tree + self.control

    @property
    def total(self) -> float:
        """Seconds of the whole tick, simulator and recorder included."""
        return self.robot + self.sense + self.record + self.step


class MissionRunner:
    """Runs a mission: the simulator feeds the robot stack (:class:`agribot.stack.RobotStack`)
    one sensor frame per tick and moves by its governed command; the recorder and the safety
    monitor score each tick against the simulator's truth. ``gesture``/``activity`` override
    the mission's recogniser choice (unit tests pass scripted fakes here)."""

    def __init__(
        self,
        mission: Mission,
        gesture: Recogniser | None = None,
        activity: Recogniser | None = None,
        profile: bool = False,
    ) -> None:
        self.mission = mission
        self.sim = Simulator(mission)
        m = mission
        self.dt = m.tick
        self.stack = RobotStack(m.stack_config(), gesture=gesture, activity=activity, ground_truth=self._truth,
                                rng=self.sim.rng_recognisers, name_of=self._name_of, profile=profile)  # fmt: skip
        self.recorder = Recorder(mission, self.sim, events=self.stack.events.records)
        self.recorder.plans = self.stack.events.plans
        self.monitor = InvariantMonitor(m.safety, m.robot)
        self.rng_clock = np.random.default_rng([m.seed, 0xC10C])
        self._dt_last = m.tick
        self._resets = sorted(e.at for e in m.robot.operator if e.reset_estop)
        self.profile = profile
        self.times: list[TickTimes] = []
        self._clock: _Clock | _NullClock = _Clock() if profile else _NullClock()

    # ------------------------------------------------------------------ the stack's parts
    @property
    def tracker(self) -> PersonTracker:
        return self.stack.tracker

    @property
    def reader(self) -> py_trees.blackboard.Client:
        """A read-only view of the tree's state (mode, goal, decisions, lock)."""
        return self.stack.reader

    @property
    def gesture(self) -> Recogniser:
        return self.stack.gesture

    @gesture.setter
    def gesture(self, recogniser: Recogniser) -> None:
        self.stack.gesture = recogniser

    @property
    def activity(self) -> Recogniser:
        return self.stack.activity

    @activity.setter
    def activity(self, recogniser: Recogniser) -> None:
        self.stack.activity = recogniser

    def _truth(self, person: int, t: float, kind: str) -> str | None:
        """The simulator's true ``kind`` label of worker ``person`` at ``t`` [s] (oracle, scripted)."""
        return self.sim.workers[person].label_at(t, kind)

    def _name_of(self, track_id: int | None) -> str:
        """Who really is behind a track (ground truth), for the event log."""
        return self.recorder.worker_of(self.stack.tracker, track_id)

    # ------------------------------------------------------------------ the tick
    def tick(self) -> SafeCommand:
        """Run one tick at the simulator's current time and advance the simulator."""
        clock = self._clock
        clock.start()
        t = self.sim.t
        r = self.sim.sense()
        clock.lap("sense")
        reset = bool(self._resets) and t + 1e-9 >= self._resets[0]
        if reset:
            self._resets.pop(0)
        # The robot's controllers run at the nominal tick (dt); the odometry integrates over
        # the time that really passed (the last step's jittered length).
        frame = SensorFrame(t=t, detections=tuple(r.detections), odometry=Odometry(r.odometry_v, r.imu_heading,
                            self._dt_last), gnss=r.gnss, proximity=r.proximity, obstacles=r.obstacles,
                            camera_fresh=r.camera_fresh,
                            operator_reset=reset, dt=self.dt)  # fmt: skip
        out = self.stack.step(frame)
        clock.lap("stack")  # the stack's own stages are in out.times
        safe = out.command
        self.recorder.tick(out.snapshot, out.mode, out.goal, list(out.decisions), out.locked, safe, self.tracker,
                           out.ceiling_cut)  # fmt: skip
        self.recorder.nav_start = self.stack.nav_start
        broken = self.monitor.check(t, out.mode, list(out.decisions), safe, list(out.gaps), out.locked_before,
                                    out.follow_target_lost, self.recorder.series.clearance[-1],
                                    self.recorder.series.min_gap[-1], self.recorder.nearest_person_x,
                                    self.recorder.obeyed_from_others_now)  # fmt: skip
        if broken:
            self.recorder.violation(t, broken)
        clock.lap("record")
        dt = self.dt
        if self.mission.tick_jitter > 0.0:
            dt *= 1.0 + self.mission.tick_jitter * (2.0 * float(self.rng_clock.random()) - 1.0)
        self._dt_last = dt
        self.sim.step(safe.v, safe.w, dt)
        if self.profile:
            clock.lap("step")
            laps = {**out.times, **clock.laps}
            self.times.append(TickTimes(**{k: laps.get(k, 0.0) for k in TickTimes.__dataclass_fields__}))
        return safe

    def run(self, on_tick: Callable[[float], None] | None = None, signals: bool | None = None) -> Recorder:
        """Run the whole mission; ``on_tick(t)`` is called after each tick (progress bars).

        Fail-safe on every exit: an exception inside a tick or ``on_tick``, Ctrl-C (SIGINT) and,
        with ``signals`` (default: in a process's main thread, not in a pool worker), SIGTERM
        command a stop, are logged as a ``failure`` event and end the run with
        :class:`RunFailedError` (carrying the partial record).
        """
        end = self.mission.duration - 1e-9
        with terminate_raises(signals):
            while self.sim.t < end:
                try:
                    self.tick()
                    if on_tick is not None:
                        on_tick(self.sim.t)
                except BaseException as exc:
                    self.sim.robot.stop()
                    self.recorder.failure(self.sim.t, exc)
                    self.recorder.finish()
                    raise RunFailedError(self.sim.t, exc, self.recorder) from exc
        self.recorder.finish()
        return self.recorder


class Terminated(BaseException):
    """SIGTERM arrived during a run (raised by :func:`terminate_raises`'s handler)."""


@contextlib.contextmanager
def terminate_raises(enabled: bool | None = None) -> Iterator[None]:
    """While active, SIGTERM raises :class:`Terminated` (as SIGINT raises KeyboardInterrupt), so
    a run's fail-safe stops the robot and writes its log. ``None``: only in the main thread of a
    process that no multiprocessing pool started (a pool must still be able to end its workers)."""
    if enabled is None:
        enabled = threading.current_thread() is threading.main_thread() and mp.parent_process() is None
    if not enabled:
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise Terminated(f"signal {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class RunFailedError(RuntimeError):
    """A tick raised: the robot was stopped and the run ended at ``t`` [s]."""

    def __init__(self, t: float, cause: BaseException, recorder: Recorder) -> None:
        super().__init__(f"the run stopped at t={t:.1f} s: {type(cause).__name__}: {cause}")
        self.t, self.cause, self.recorder = t, cause, recorder


class _Clock:
    """Stage timer of a profiled run: ``start`` each tick, then ``lap(name)`` after each stage."""

    def __init__(self) -> None:
        import time

        self._now = time.perf_counter
        self._t = 0.0
        self.laps: dict[str, float] = {}

    def start(self) -> None:
        self.laps = {}
        self._t = self._now()

    def lap(self, name: str) -> None:
        now = self._now()
        self.laps[name] = now - self._t
        self._t = now


class _NullClock:
    """The clock of an unprofiled run: one empty method call per stage, nothing else."""

    laps: dict[str, float] = {}  # noqa: RUF012 -- never written

    def start(self) -> None:
        pass

    def lap(self, name: str) -> None:
        pass
