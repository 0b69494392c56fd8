"""The robot stack as one Zenoh peer of a ROS 2 robot: subscribe, perceive, step, publish, guard.

Threads and who owns what:

- Zenoh's callback threads only store bytes: colour and depth images (raw CDR, decoded later and
  only if used), camera info, odometry (decoded: small), GNSS, the operator's reset.
- the pose thread (:class:`~agribot.live.pose_worker.PoseWorker`) takes the newest colour image
  once per tick, pairs depth and odometry, runs the pose backend;
- the main thread (:meth:`LiveNode.run`) steps the stack (:class:`~agribot.live.brain.RobotBrain`)
  on each perceived frame and offers the governed command to the output, then publishes the
  state (JSON ``std_msgs/String`` and ``diagnostic_msgs/DiagnosticArray``) and logs events;
- the watchdog thread (:class:`~agribot.live.watchdog.Watchdog`) forces zero velocity while the
  camera or odometry is stale, a tick overruns, the stack failed, the node is stopping, or the
  e-stop latch survives from an earlier run without the operator's reset.

Times: ``t`` in events is the stack's time (image stamps since the first, [s]); ``wall_s`` is
seconds since the node started (monotonic).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agribot.core.sensing import Intrinsics
from agribot.live.brain import BrainStep, RobotBrain
from agribot.live.config import LiveConfig
from agribot.live.keys import bridge_key
from agribot.live.latch import EStopLatch
from agribot.live.mailbox import Latest
from agribot.live.messages import (
    Fix,
    decode_camera_info,
    decode_navsatfix,
    decode_odometry,
    decode_reset,
    diagnostic_array_msg,
    serialize,
    string_msg,
    twist_msg,
    twist_stamped_msg,
)
from agribot.live.pose_worker import DepthPairer, Perceived, PoseWorker
from agribot.live.watchdog import CommandOutput, StopRequested, Watchdog, install_exit_stops
from agribot.pose.base import PoseBackend
from agribot.sources.odometry import OdometryTrack, PlanarPose
from agribot.timing import percentiles_ms


def percentiles(values: Sequence[float]) -> dict[str, float | None]:
    """p50 and p99 of ``values`` in milliseconds (None when empty)."""
    if not values:
        return {"p50_ms": None, "p99_ms": None, "n": 0}
    p50, p99 = percentiles_ms(values)
    return {"p50_ms": round(p50, 3), "p99_ms": round(p99, 3), "n": len(values)}


class EventsFile:
    """events.jsonl, one JSON object per line, appended and flushed as it happens (a live run
    may be killed at any moment: every line written so far stays readable)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._lock = threading.Lock()
        self._f = None
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._f = path.open("a", encoding="utf-8")

    def write(self, event: dict[str, Any]) -> None:
        if self._f is None:
            return
        line = json.dumps(event, separators=(",", ":"), default=str)
        with self._lock:
            if self._f is not None:
                self._f.write(line + "\n")
                self._f.flush()

    def close(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.close()
                self._f = None


#: Steps whose timings the summary keeps (the last hour at 10 Hz): memory stays bounded on a long run.
KEEP_STEPS = 36_000


def _window() -> deque[float]:
    return deque(maxlen=KEEP_STEPS)


@dataclass
class LiveStats:
    """Per-step timings [s] (the last :data:`KEEP_STEPS`) and counters of one live run."""

    latency: deque[float] = field(default_factory=_window)  # image bytes in -> cmd_vel out
    latency_no_pose: deque[float] = field(default_factory=_window)  # the same less the pose backend's time
    pose: deque[float] = field(default_factory=_window)
    step: deque[float] = field(default_factory=_window)  # the stack's step alone
    steps: int = 0
    faults: dict[str, int] = field(default_factory=dict)  # fault -> times it became active
    exit_reason: str = ""


class LiveNode:
    """One live run: ``session`` (an open Zenoh session), ``config`` (topics, limits, mounting),
    ``brain`` (the stack), ``backend`` (pose), ``tick`` [s]; ``out`` folder for events.jsonl and
    the e-stop latch (None: no files; the latch then lives in ``config.latch_file`` or nowhere)."""

    def __init__(self, session: Any, config: LiveConfig, brain: RobotBrain, backend: PoseBackend, tick: float,
                 out: Path | None = None, clock: Callable[[], float] = time.monotonic) -> None:  # fmt: skip
        self.session, self.config, self.brain, self.tick = session, config, brain, tick
        self.clock = clock
        self.started = clock()
        self.stats = LiveStats()
        self.events = EventsFile(out / "events.jsonl" if out is not None else None)
        latch_path = config.latch_file or (str(out / "estop.latch") if out is not None else None)
        self.latch = EStopLatch(latch_path) if latch_path else None
        key = self.key
        t = config.topics
        self._cmd = session.declare_publisher(key(t.cmd_vel))
        self._state = session.declare_publisher(key(t.state))
        self._diag = session.declare_publisher(key(t.diagnostics))
        self._publish_lock = threading.Lock()
        self.output = CommandOutput(self._send_cmd)
        self.images: Latest[bytes] = Latest()
        self.odom_box: Latest[PlanarPose] = Latest()
        self.fix: Fix | None = None
        self._fix_new = False  # a fix arrived since the last step
        self._fix_arrived: float | None = None
        self._intrinsics: Intrinsics | None = None
        self._odometry = OdometryTrack()
        self._odom_lock = threading.Lock()
        self._reset = threading.Event()
        self.failure: str | None = None
        self.stopping = False
        self._stop_requested = threading.Event()
        self.step_started: float | None = None
        self.last: BrainStep | None = None
        self.perceived: Latest[Perceived] = Latest()
        depth = DepthPairer(t.depth, config.depth_tolerance) if t.depth else None
        self.pose = PoseWorker(backend, self.images, self.perceived, tick, t.color, depth, self._pose_at,
                               lambda: self._intrinsics)  # fmt: skip
        subs = [(t.color, lambda raw: self.images.put(raw)), (t.odom, self._on_odom), (t.estop_reset, self._on_reset)]
        if depth is not None and t.depth:
            subs.append((t.depth, depth.add))
        if t.camera_info:
            subs.append((t.camera_info, self._on_info))
        if t.gnss:
            subs.append((t.gnss, self._on_fix))
        self._subs = [session.declare_subscriber(key(topic), self._callback(topic, fn)) for topic, fn in subs]
        self.watchdog = Watchdog(self.output, self.health, config.watchdog_period, self._on_faults)

    # ------------------------------------------------------------------ transport
    def key(self, topic: str) -> str:
        """The Zenoh key of ``topic`` (resolved in the namespace, behind the bridge's namespace)."""
        return bridge_key(self.config.resolve(topic), self.config.bridge_namespace)

    def _callback(self, topic: str, fn: Callable[[bytes], None]) -> Callable[[Any], None]:
        def on_sample(sample: Any) -> None:
            try:
                fn(sample.payload.to_bytes())
            except Exception as exc:  # a malformed message is logged, never fatal to the transport
                self.events.write({"type": "bad_message", "wall_s": self._wall(), "topic": topic,
                                   "error": f"{type(exc).__name__}: {exc}"})  # fmt: skip

        return on_sample

    def _send_cmd(self, v: float, w: float) -> None:
        if self.config.cmd_type == "twist_stamped":
            msg = twist_stamped_msg(v, w, time.time_ns(), self.config.cmd_frame_id)
        else:
            msg = twist_msg(v, w)
        self._cmd.put(serialize(msg))

    def _on_odom(self, raw: bytes) -> None:
        stamp, pose = decode_odometry(raw)
        with self._odom_lock:
            self._odometry.add(stamp, pose)
        self.odom_box.put(pose)

    def _pose_at(self, stamp: int) -> PlanarPose | None:
        with self._odom_lock:
            return self._odometry.at(stamp)

    def _on_info(self, raw: bytes) -> None:
        self._intrinsics = decode_camera_info(raw) or self._intrinsics

    def _on_fix(self, raw: bytes) -> None:
        self.fix = decode_navsatfix(raw)
        self._fix_arrived = self.clock()
        self._fix_new = True

    def _on_reset(self, raw: bytes) -> None:
        if not decode_reset(raw, self.config.reset_type):
            return
        was = self.latch.clear() if self.latch is not None else False
        self._reset.set()
        self.events.write({"type": "estop_reset", "wall_s": self._wall(), "latched": was,
                           "by": "operator reset message"})  # fmt: skip

    # ------------------------------------------------------------------ safety
    def health(self, now: float) -> tuple[str, ...]:
        """The faults active at ``now`` [s, monotonic] (the watchdog's question)."""
        c = self.config
        faults = []
        if self.stopping:
            faults.append("stopping")
        if self.failure is not None:
            faults.append(f"failure: {self.failure}")
        cam = self.images.age(now)
        if cam > c.stale.camera:
            faults.append("camera stale" if math.isfinite(cam) else "no camera yet")
        odo = self.odom_box.age(now)
        if odo > c.stale.odom:
            faults.append("odometry stale" if math.isfinite(odo) else "no odometry yet")
        started = self.step_started
        if started is not None and now - started > c.tick_overrun:
            faults.append("tick overrun")
        busy = self.pose.busy_since
        if busy is not None and now - busy > c.tick_overrun:
            faults.append("pose overrun")  # the newest command is getting old: never let the base coast on it
        if self.pose.error is not None and self.failure is None:
            faults.append(f"failure: pose worker: {self.pose.error}")
        if self.latch is not None and self.latch.latched and (self.last is None or not self.last.estop):
            faults.append("estop latched: operator reset needed")
        return tuple(faults)

    def _on_faults(self, faults: tuple[str, ...]) -> None:
        for f in faults:
            self.stats.faults[f] = self.stats.faults.get(f, 0) + 1
        self.events.write({"type": "watchdog", "wall_s": self._wall(), "faults": list(faults),
                           "action": "zero velocity" if faults else "commands pass"})  # fmt: skip
        self._publish_state()

    def _wall(self) -> float:
        return round(self.clock() - self.started, 4)

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """The state published as JSON: mode, locked track, command, this step's decisions, the
        governor's rules, the watchdog's faults, the e-stop latch, GNSS."""
        last = self.last
        decisions = [e for e in (last.events if last else []) if e["type"] in ("command_accepted", "command_ignored")]
        fix = self.fix
        return {
            "wall_s": self._wall(),
            "t": None if last is None else next((e["t"] for e in last.events if e["type"] == "tick"), None),
            "mode": None if last is None else last.mode,
            "locked_track": None if last is None else last.locked,
            "people": 0 if last is None else last.people,
            "pose": None if last is None else [round(v, 4) for v in last.pose],
            "cmd": {"v": self.output.stats.last_sent[0], "w": self.output.stats.last_sent[1]},
            "decisions": decisions,
            "safety": [] if last is None else list(last.interventions),
            "faults": list(self.output.faults),
            "estop_latched": bool(self.latch is not None and self.latch.latched),
            "gnss": None if fix is None else {"lat": fix.lat, "lon": fix.lon, "ok": fix.ok,
                                              "age_s": round(self.clock() - (self._fix_arrived or 0.0), 3)},
            "steps": self.stats.steps,
        }  # fmt: skip

    def _publish_state(self) -> None:
        s = self.state()
        stamp = time.time_ns()
        faults = s["faults"]
        level = 2 if any(not f.startswith("no ") for f in faults) else (1 if faults else 0)
        values = {"mode": str(s["mode"]), "locked_track": str(s["locked_track"]), "v": f"{s['cmd']['v']:.3f}",
                  "w": f"{s['cmd']['w']:.3f}", "faults": "; ".join(faults), "safety": "; ".join(s["safety"]),
                  "estop_latched": str(s["estop_latched"]).lower(), "steps": str(s["steps"])}  # fmt: skip
        message = "; ".join(faults) if faults else f"mode {s['mode']}"
        with self._publish_lock:
            self._state.put(serialize(string_msg(json.dumps(s, default=str))))
            self._diag.put(serialize(diagnostic_array_msg(stamp, level, "agribot: stack", message, values)))

    # ------------------------------------------------------------------ the loop
    def _step(self, p: Perceived) -> None:
        reset = self._reset.is_set()
        self._reset.clear()
        t0 = time.perf_counter()
        self.step_started = self.clock()
        fix = self.fix if self._fix_new else None
        self._fix_new = False
        step = self.brain.step(p.frame, p.detections, reset, fix)
        self.step_started = None
        self.stats.step.append(time.perf_counter() - t0)
        self.last = step
        if step.estop and self.latch is not None:
            self.latch.engage("the stack entered the emergency stop")
        self.output.command(step.v, step.w)
        done = self.clock()
        self.stats.steps += 1
        self.stats.latency.append(done - p.arrived)
        self.stats.latency_no_pose.append(done - p.arrived - p.pose_s)
        self.stats.pose.append(p.pose_s)
        for e in step.events:
            self.events.write(e | {"wall_s": self._wall()})
        self._publish_state()

    def run(self, duration: float | None = None, handle_signals: bool = True) -> int:
        """Run until ``duration`` [s] has passed (None: until SIGINT/SIGTERM); returns the exit
        code: 0 after the duration, 3 after a failure or a signal (the robot is stopped either way)."""
        restore = install_exit_stops(self.output) if handle_signals else None
        self.events.write({"type": "start", "wall_s": 0.0, "keys": {k: self.key(v) for k, v in
                                                                   self.config.topics.model_dump().items() if v},
                           "estop_latched": bool(self.latch is not None and self.latch.latched)})  # fmt: skip
        code = 0
        self.watchdog.start()
        self.pose.start()
        end = None if duration is None else self.clock() + duration
        try:
            while (end is None or self.clock() < end) and not self._stop_requested.is_set():
                if self.pose.error is not None:
                    raise RuntimeError(f"pose worker: {type(self.pose.error).__name__}: {self.pose.error}")
                got = self.perceived.take(timeout=0.05)
                if got is not None:
                    self._step(got.item)
            self.stats.exit_reason = "stop requested" if self._stop_requested.is_set() else "duration"
        except StopRequested as exc:
            code, self.stats.exit_reason = 3, f"signal {exc}"
            self.events.write({"type": "failure", "wall_s": self._wall(), "error": f"interrupted by {exc}"})
        except Exception as exc:  # fail-safe on every exit: the watchdog zeroes, the run ends with 3
            self.failure = f"{type(exc).__name__}: {exc}"
            self.output.set_faults((f"failure: {self.failure}",))
            code, self.stats.exit_reason = 3, f"failure: {self.failure}"
            self.events.write({"type": "failure", "wall_s": self._wall(), "error": self.failure})
        finally:
            self.shutdown()
            if restore is not None:
                restore()
        return code

    def request_stop(self) -> None:
        """Ask :meth:`run` to end after the current step (from any thread); exit code 0."""
        self._stop_requested.set()

    def shutdown(self) -> None:
        """Zero velocity, stop the threads, undeclare everything (the session stays open: its owner closes it)."""
        self.stopping = True
        self.output.set_faults(("stopping",))
        self.watchdog.stop()
        self.pose.stop()
        self.output.close()
        self.events.write({"type": "stop", "wall_s": self._wall(), "reason": self.stats.exit_reason,
                           "summary": self.summary()})  # fmt: skip
        self.events.close()
        for sub in self._subs:
            sub.undeclare()
        for pub in (self._cmd, self._state, self._diag):
            pub.undeclare()

    def summary(self) -> dict[str, Any]:
        """Counts and p50/p99 timings of the run (what ``agribot live`` prints and ``--json`` writes)."""
        s = self.stats
        o = self.output.stats
        return {
            "steps": s.steps,
            "images_received": self.images.received,
            "images_dropped_unread": self.images.dropped,
            "images_not_due": self.pose.skipped,
            "perceived_dropped": self.perceived.dropped,
            "latency_including_pose": percentiles(s.latency),
            "latency_excluding_pose": percentiles(s.latency_no_pose),
            "pose": percentiles(s.pose),
            "stack_step": percentiles(s.step),
            "commands_passed": o.passed,
            "zeros_sent": o.zeros,
            "faults": dict(s.faults),
            "watchdog_checks": self.watchdog.checks,
            "exit_reason": s.exit_reason,
        }
