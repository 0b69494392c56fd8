"""Per-stage latency of the 10 Hz tick with one and with five people in view (``agribot bench``).

The scenario is built here, not shipped as a mission: an open field, the robot pitched 10 deg
down (raised hands stay in view), worker ``w0`` locks and has the robot follow while she walks
a metre and harvests; the other workers (with ``people=5``) stand, harvest and walk 2.5-5 m
beyond her, all in view. Every recogniser is neural. A profiled :class:`~agribot.runtime.MissionRunner` times each
stage of every tick; the bench wraps the Kalman filters, the lower-limb fusers, the STS-GCN
predictor and both recognisers with accumulating timers (nothing is wrapped in a normal run).
Only ticks with at least ``people`` confirmed tracks in view count, so the five-people rows are
really five people.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter

from agribot.mission import Mission
from agribot.runtime import MissionRunner, TickTimes
from agribot.stack.glue import SEEN_RECENTLY
from agribot.timing import Accumulator, percentiles_ms

SEED_TICK_MS = 95.8  # seed 000 §IV-A: whole pipeline per frame (laptop GPU), 93.4 ms of it recognition
SEED_PREDICTION_MS = 31.1  # seed 001: 29-33 ms prediction per frame (RTX 4090)
SEED_ACTION_MS = 93.4
TARGET_TICK_P50_MS = 10.0  # five people in view, all neural recognisers
TARGET_TICK_P99_MS = 20.0

_OTHERS = (  # (pose x, y, heading [rad]; script) of the people ahead of the locked worker
    ((9.0, 8.6, 3.14), [{"harvest": "standing", "side": "left", "for": 200, "drift": 0.05}]),
    ((9.5, 5.6, 3.14), [{"harvest": "semi_squat", "side": "right", "for": 200, "drift": 0.05}]),
    ((10.5, 7.6, 3.14), [{"stand": 200}]),
    ((8.0, 5.8, 1.57), [{"walk_to": [8.0, 8.4], "speed": 0.3}, {"walk_to": [8.0, 5.8], "speed": 0.3},
                        {"walk_to": [8.0, 8.4], "speed": 0.3}, {"walk_to": [8.0, 5.8], "speed": 0.3},
                        {"stand": 200}]),
)  # fmt: skip


def bench_mission(people: int = 5, duration: float = 40.0, seed: int = 11) -> Mission:
    """The bench scenario with ``people`` (1-5) workers, all recognisers neural."""
    if not 1 <= people <= 1 + len(_OTHERS):
        raise ValueError(f"people must be 1..{1 + len(_OTHERS)}, got {people}")
    lead = {"id": "w0", "height": 1.65, "pose": [4.5, 7.0, 3.14159], "script": [
        {"at": 2, "gesture": "left_hand_wave"}, {"gesture": "left_hand_come"}, {"turn": 0},
        {"walk_to": [5.5, 7.0], "speed": 0.5}, {"harvest": "standing", "side": "left", "for": 200, "drift": 0.05},
    ]}  # fmt: skip
    workers = [lead] + [{"id": f"w{i + 1}", "height": 1.6 + 0.05 * i, "pose": list(pose), "script": script}
                        for i, (pose, script) in enumerate(_OTHERS[: people - 1])]  # fmt: skip
    return Mission.model_validate({
        "name": f"bench_{people}_people", "seed": seed, "duration": duration,
        "world": {"size": [30, 14]},
        "robot": {"pose": [1.0, 7.0, 0.0], "camera": {"pitch_deg": 10}},
        "workers": workers,
        "recognisers": {"gesture": "neural", "activity": "neural"},
    })  # fmt: skip


class _TimedKalmanFilter(KalmanFilter):
    """A filterpy filter whose predict/update time goes to the class's accumulator."""

    acc = Accumulator()

    def predict(self, *args: Any, **kwargs: Any) -> None:
        self.acc.wrap(super().predict)(*args, **kwargs)

    def update(self, *args: Any, **kwargs: Any) -> None:
        self.acc.wrap(super().update)(*args, **kwargs)


@dataclass
class _Probes:
    kalman: Accumulator
    fusion: Accumulator
    stsgcn: Accumulator
    gesture: Accumulator
    activity: Accumulator


def _instrument(runner: MissionRunner) -> _Probes:
    """Wrap the tracker's filters and fusers, the predictor and the recognisers with timers."""
    probes = _Probes(_TimedKalmanFilter.acc, Accumulator(), Accumulator(), Accumulator(), Accumulator())
    tracker = runner.tracker
    new_kf = tracker._new_kf

    def timed_kf(xy: np.ndarray) -> KalmanFilter:
        kf = new_kf(xy)
        kf.__class__ = _TimedKalmanFilter  # same state, timed predict/update
        return kf

    tracker._new_kf = timed_kf  # type: ignore[method-assign]
    factory = tracker.fuser_factory
    if factory is not None:
        if hasattr(tracker, "_predict_legs"):  # the batched leg prediction of every person
            tracker._predict_legs = probes.fusion.wrap(tracker._predict_legs)  # type: ignore[method-assign]

        def timed_fuser():  # type: ignore[no-untyped-def]
            fuser = factory()
            fuser.step = probes.fusion.wrap(fuser.step)  # type: ignore[method-assign]
            predictor = fuser.predictor
            if not hasattr(predictor, "_bench_wrapped"):  # one predictor serves every fuser
                predictor.predict = probes.stsgcn.wrap(predictor.predict)
                if hasattr(predictor, "predict_batch"):
                    predictor.predict_batch = probes.stsgcn.wrap(predictor.predict_batch)
                predictor._bench_wrapped = True
            return fuser

        tracker.fuser_factory = timed_fuser
    if hasattr(runner.gesture, "update_many"):  # everyone in one batch (the neural LSTM; update calls it)
        runner.gesture.update_many = probes.gesture.wrap(runner.gesture.update_many)  # type: ignore[attr-defined]
    else:
        runner.gesture.update = probes.gesture.wrap(runner.gesture.update)  # type: ignore[method-assign]
    runner.activity.update = probes.activity.wrap(runner.activity.update)  # type: ignore[method-assign]
    return probes


STAGES = (  # (row name, key of the per-tick record)
    ("geometry (Eq 12-14, every detection)", "geometry"),
    ("tracking with prediction + fusion", "tracking"),
    ("  of which Kalman filters", "kalman"),
    ("  of which leg prediction + fusion (seed 001 Eq 1-2)", "fusion"),
    ("    of which STS-GCN forwards (people batched)", "stsgcn"),
    ("gesture LSTM recogniser (every person)", "gesture"),
    ("activity ST-GCN recogniser (locked worker)", "activity"),
    ("tree tick (py_trees)", "tree"),
    ("control + safety governor", "control"),
    ("localisation (GNSS + odometry KF)", "localise"),
    ("whole tick, robot stages", "robot"),
    ("whole tick incl. simulator + recorder", "total"),
)


def measure_ticks(people: int, duration: float = 40.0, keep_records: bool = False) -> dict[str, Any]:
    """Run the scenario profiled; per-stage p50/p99 [ms] over ticks with ``people`` tracks in view.

    Returns ``{"people", "ticks", "locked_ticks", "stages": [{"stage", "key", "p50_ms", "p99_ms"}]}``
    and, with ``keep_records``, ``"records"``: every counted tick's stage times [s] by key.
    """
    runner = MissionRunner(bench_mission(people, duration), profile=True)
    probes = _instrument(runner)
    records: list[dict[str, float]] = []
    locked_ticks = 0
    reader = runner.reader
    end = runner.mission.duration - 1e-9
    while runner.sim.t < end:
        t = runner.sim.t
        runner.tick()
        times: TickTimes = runner.times[-1]
        row = {k: getattr(times, k) for k in TickTimes.__dataclass_fields__}
        row.update(robot=times.robot, total=times.total, kalman=probes.kalman.take(), fusion=probes.fusion.take(),
                   stsgcn=probes.stsgcn.take(), gesture=probes.gesture.take(), activity=probes.activity.take())
        in_view = sum(1 for tr in runner.tracker.confirmed() if t - tr.last_seen <= SEEN_RECENTLY)
        locked = reader.exists("locked_id") and reader.locked_id is not None
        if in_view >= people:
            records.append(row)
            locked_ticks += locked
    runner.stack.release()  # this run's tree state only: other trees in the process keep theirs
    if not records:
        raise RuntimeError(f"the bench scenario never had {people} people in view")
    stages = []
    for name, key in STAGES:
        p50, p99 = percentiles_ms([r[key] for r in records])
        stages.append({"stage": name, "key": key, "p50_ms": p50, "p99_ms": p99})
    out: dict[str, Any] = {"people": people, "ticks": len(records), "locked_ticks": locked_ticks, "stages": stages}
    if keep_records:
        out["records"] = records
    return out
