"""Every shipped mission runs and meets its expectations; runs are deterministic."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agribot.cli import main

MISSIONS = sorted(Path(__file__).resolve().parents[1].glob("missions/*.yaml"))


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_shipped_mission_passes(path: Path, tmp_path: Path) -> None:
    out = tmp_path / path.stem
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-report"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert all(e["passed"] for e in metrics["expectations"])
    assert metrics["collisions"] == 0


def test_same_mission_and_seed_give_identical_events(tmp_path: Path) -> None:
    path = next(p for p in MISSIONS if p.stem == "two_workers")
    for run in ("a", "b"):
        main(["run", str(path), "--out", str(tmp_path / run), "--quiet", "--no-report"])
    a = (tmp_path / "a" / "events.jsonl").read_bytes()
    assert a == (tmp_path / "b" / "events.jsonl").read_bytes()
    assert b'"command_ignored"' in a


def test_report_figure_is_written(tmp_path: Path) -> None:
    path = next(p for p in MISSIONS if p.stem == "emergency_stop")
    assert main(["run", str(path), "--out", str(tmp_path), "--quiet", "--duration", "20"]) in (0, 1)
    assert (tmp_path / "report.png").stat().st_size > 10_000


def test_tree_command_writes_dot(tmp_path: Path) -> None:
    assert main(["tree", "--dot", str(tmp_path / "t.dot")]) == 0
    assert "EmergencyRetreat" in (tmp_path / "t.dot").read_text()
