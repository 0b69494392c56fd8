"""Leg prediction batched over people (agribot bench optimisation): the same numbers as one by one."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agribot.mission import load_mission
from agribot.runtime import MissionRunner
from agribot.tickbench import bench_mission
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor


def test_batched_prediction_equals_each_person_alone() -> None:
    predictor = STSGCNPredictor.from_file(DEFAULT_WEIGHTS)
    rng = np.random.default_rng(5)
    hist = rng.normal(size=(4, predictor.frames_in, 6, 4))
    hist[..., 3] = rng.uniform(0, 1, size=hist.shape[:-1])
    batch = predictor.predict_batch(hist)
    assert batch.shape == (4, predictor.frames_out, 6, 3)
    for i in range(4):
        assert np.array_equal(batch[i], predictor.predict(hist[i]))


def _trace(mission, batched: bool) -> tuple[list, list, int]:  # type: ignore[no-untyped-def]
    runner = MissionRunner(mission)
    calls = []
    predict = runner.tracker._predict_legs

    def spy(t, pose):  # type: ignore[no-untyped-def]
        out = predict(t, pose) if batched else {}
        calls.append(len(out))
        return out

    runner.tracker._predict_legs = spy  # type: ignore[method-assign]
    commands, points = [], []
    for _ in range(round(mission.duration / mission.tick) - 1):
        commands.append(runner.tick())
        points.append({tid: None if tr.fused is None or tr.fused.point is None else tr.fused.point.tolist()
                       for tid, tr in runner.tracker.tracks.items()})  # fmt: skip
    return commands, points, max(calls)


def test_tracker_batching_changes_nothing_in_a_run() -> None:
    crossing = load_mission(Path(__file__).resolve().parents[1] / "missions" / "crossing_workers.yaml")
    for mission in (bench_mission(5, duration=15.0), crossing):
        a_cmd, a_pts, most = _trace(mission, batched=True)
        b_cmd, b_pts, _ = _trace(mission, batched=False)
        assert most >= 2  # several people were predicted in one batch
        assert a_cmd == b_cmd and a_pts == b_pts


class _OneByOne:
    """A recogniser seen only through ``update``/``forget``: the runtime calls it once per person."""

    def __init__(self, inner: object) -> None:
        self.inner = inner

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> object:
        return self.inner.update(track_id, t, skeleton)  # type: ignore[attr-defined]

    def forget(self, track_id: int) -> None:
        self.inner.forget(track_id)  # type: ignore[attr-defined]


def test_runtime_batching_gestures_of_everyone_in_view_changes_nothing() -> None:
    mission = bench_mission(5, duration=12.0)
    runs = []
    for batched in (True, False):
        runner = MissionRunner(mission)
        if not batched:
            runner.gesture = _OneByOne(runner.gesture)  # type: ignore[assignment]
        runs.append(([runner.tick() for _ in range(110)], runner.reader.locked_id))
    assert runs[0] == runs[1]
    assert runs[0][1] is not None  # the lead's wave was recognised: gestures reached the tree
