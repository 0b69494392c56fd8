"""agribot sweep: trials, resumption without redoing work, and 95 % intervals."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agribot.sweep import aggregate, sweep

MISSION = Path(__file__).resolve().parents[1] / "missions" / "emergency_stop.yaml"


def _oracle_copy(tmp_path: Path) -> Path:
    """The e-stop mission with oracle recognisers: these tests are about the sweep's bookkeeping;
    how the networks fare across seeds is the behaviour benchmark's job (agribot eval behaviour)."""
    text = MISSION.read_text().replace("recognisers: {gesture: neural, activity: neural}",
                                       "recognisers: {gesture: oracle, activity: oracle}")  # fmt: skip
    assert "gesture: oracle" in text
    path = tmp_path / "missions" / MISSION.name
    path.parent.mkdir()
    path.write_text(text)
    return path


def test_sweep_runs_and_resumes_without_redoing_trials(tmp_path: Path) -> None:
    mission = _oracle_copy(tmp_path)
    tmp_path = tmp_path / "out"
    trials = sweep([mission], seeds=2, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)
    assert len(trials) == 2 and all(t["expectations_passed"] for t in trials)
    lines = (tmp_path / "trials.jsonl").read_text().splitlines()
    again = sweep([mission], seeds=3, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)
    assert len(again) == 3
    assert (tmp_path / "trials.jsonl").read_text().splitlines()[:2] == lines  # first two kept, not re-run
    assert len((tmp_path / "trials.jsonl").read_text().splitlines()) == 3


def test_aggregate_gives_mean_and_normal_95_interval() -> None:
    base = {"mission": "m", "noise": 1.0, "occlusion": 0.0, "expectations_passed": True}
    trials = [{**base, **{k: None for k in ("follow_rms_m", "collisions", "accepted_from_others", "violations",
                                            "command_latency_s", "harvest_misrecognition",
                                            "harvest_following_failure", "transition_misrecognition",
                                            "transition_following_failure")}, "min_gap_m": g}
              for g in (1.0, 2.0, 3.0)]  # fmt: skip
    row = aggregate(trials)[0]
    assert row["min_gap_m"]["mean"] == pytest.approx(2.0)
    assert row["min_gap_m"]["ci95"] == pytest.approx(1.96 * 1.0 / math.sqrt(3))
    assert row["follow_rms_m"]["n"] == 0 and row["pass_rate"] == 1.0
