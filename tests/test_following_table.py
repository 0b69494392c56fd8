"""Seed 000 Table IV from mission runs: the rates respond to what the recogniser does."""

from __future__ import annotations

from pathlib import Path

from agribot.cli import main
from agribot.mission import load_mission
from agribot.report.following import TRIALS_DIR, pool, table_iv_counts
from agribot.runtime import MissionRunner


def _trial(activity: dict) -> dict:
    m = load_mission(TRIALS_DIR / "semi_squat_left.yaml")
    rec = m.recognisers.model_copy(update={"activity": m.recognisers.activity.model_copy(update=activity)})
    m = m.model_copy(update={"duration": 60.0, "recognisers": rec})
    return pool([table_iv_counts(MissionRunner(m).run())])["semi_squat"]


def test_exact_recognition_gives_no_misrecognition() -> None:
    row = _trial({"family": "scripted"})
    assert row["trials"] >= 2
    assert row["harvest_misrecognition"] == 0.0
    assert row["transition_misrecognition"] == 0.0
    assert row["transition_following_failure"] == 0.0


def test_harvest_confused_with_loading_raises_the_harvest_rate() -> None:
    row = _trial({"family": "oracle", "delay": 0.0, "confusion": {"harvest_semi_squat": {"loading": 0.3}}})
    assert 20.0 < row["harvest_misrecognition"] < 40.0
    assert row["transition_misrecognition"] == 0.0


def test_a_blind_transition_recogniser_misses_every_event() -> None:
    blind = {"loading": {"harvest_standing": 1.0}, "transition": {"harvest_standing": 1.0}}
    row = _trial({"family": "oracle", "delay": 0.0, "confusion": blind})
    assert row["transition_misrecognition"] == 100.0
    assert row["transition_following_failure"] == 100.0
    assert row["harvest_misrecognition"] == 0.0


def test_every_trial_mission_runs(tmp_path: Path) -> None:
    paths = sorted(TRIALS_DIR.glob("*.yaml"))
    assert len(paths) == 6
    assert main(["eval", "following", "--duration", "30", "--json", str(tmp_path / "t.json")]) == 0
    assert (tmp_path / "t.json").exists()
