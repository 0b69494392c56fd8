"""agribot live --bench (agribot/livebench.py): the pose rows skip without a model and time a given one;
the loopback run reports its figures."""

from __future__ import annotations

from pathlib import Path

import pytest

from agribot import livebench

pytest.importorskip("zenoh")


def test_pose_rows_say_why_they_are_skipped_without_a_model(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(livebench.MODEL_ENV, raising=False)
    rows = livebench.pose_rows(livebench.find_pose_model(None))
    assert len(rows) == 1 and livebench.MODEL_ENV in rows[0]["skipped"]
    assert "no model file" in livebench.pose_rows(Path("/nonexistent.onnx"))[0]["skipped"]


def test_pose_rows_time_every_size_and_thread_count(tmp_path: Path) -> None:
    pytest.importorskip("onnxruntime")
    from test_pose_yolo_onnx import write_model

    rows = livebench.pose_rows(write_model(tmp_path / "pose.onnx"), repeats=3)
    assert [(r["size"], r["threads"]) for r in rows] == [(s, t) for s in (320, 416, 640) for t in (1, 2)]
    assert all(r["input"] == [320, 320] for r in rows)  # a fixed-shape model runs at its own size, and says so
    assert all(r["p99_ms"] >= r["p50_ms"] > 0 for r in rows)
    assert livebench.choose(rows) is not None


def test_loopback_reports_latency_round_trip_and_memory() -> None:
    run = livebench.loopback(2.0)
    assert run["people_per_frame"] >= 3 and run["frames_sent"] == 20
    assert run["steps"] >= 12 and run["latency_excluding_pose"]["n"] == run["steps"]
    assert run["round_trip"]["n"] >= 12 and run["rss_mb"]["end"] > 0
    checks = livebench.targets(run, None)
    assert [c["limit"] for c in checks] == [30.0, 60.0]
