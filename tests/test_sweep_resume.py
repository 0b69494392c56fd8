"""A sweep killed while writing a trial resumes: the cut-short line is ignored and that trial reruns."""

from __future__ import annotations

import json
from pathlib import Path

from agribot.sweep import sweep

MISSION = Path(__file__).resolve().parents[1] / "missions" / "unreachable_site.yaml"


def test_a_cut_short_trial_line_is_run_again(tmp_path: Path) -> None:
    first = sweep([MISSION], seeds=1, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)
    log = tmp_path / "trials.jsonl"
    whole = log.read_text()
    log.write_text(whole + json.dumps({**first[0], "seed": 1})[:40])  # seed 1's line, cut short by a kill
    again = sweep([MISSION], seeds=2, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)
    assert [t["seed"] for t in again] == [0, 1] and again[0] == first[0]
    lines = log.read_text().splitlines()
    assert lines[0] == whole.strip() and json.loads(lines[-1])["seed"] == 1  # rerun, on a line of its own
    assert len(sweep([MISSION], seeds=2, noise=[1.0], occlusion=[0.0], out=tmp_path, jobs=1, progress=False)) == 2
    assert log.read_text().splitlines() == lines  # nothing left to run
