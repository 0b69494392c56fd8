"""The guides are tests: every file of docs/*.md is written and every command run, as written
(on the tiny sizes a block declares), in a fresh folder (tests/docs_blocks.py says how)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.docs_blocks import REPO, blocks, commands, run_guide

GUIDES = sorted((REPO / "docs").glob("*.md"))


def test_every_guide_is_run_here() -> None:
    assert {g.name for g in GUIDES} == {"adding_a_command.md", "adding_a_gesture.md", "testing_modes.md"}
    for guide in GUIDES:
        runnable = [b for b in blocks(guide) if b.lang == "bash" or "file" in b.options]
        assert runnable, f"{guide.name} has nothing to run"
        for b in blocks(guide):
            if b.lang == "bash":
                commands(b)  # every command is one the runner runs (agribot, pytest, python)


def test_testing_modes_worked_example_passes(tmp_path: Path) -> None:
    (ran,) = run_guide(REPO / "docs" / "testing_modes.md", tmp_path)
    assert "7 passed" in ran.output, ran.output


def test_adding_a_command_runs_and_the_robot_obeys_the_new_command(tmp_path: Path) -> None:
    run, tree = run_guide(REPO / "docs" / "adding_a_command.md", tmp_path)
    assert "toy_stay (anna): right_fist from the locked worker" in run.output
    events = [json.loads(line) for line in (tmp_path / "runs" / "toy_stay" / "events.jsonl").read_text().splitlines()]
    stay = [e for e in events if e["type"] == "command_accepted" and e["command"] == "toy_stay"]
    assert [(e["worker"], e["gesture"]) for e in stay] == [("anna", "right_fist")]  # logged, not dropped
    figures = json.loads((tmp_path / "runs" / "toy_stay" / "metrics.json").read_text())
    assert all(e["passed"] for e in figures["expectations"]), figures["expectations"]
    assert "-^- toy_stay" in tree.output and "HaltStay" in tree.output


def test_the_readme_testing_example_passes_as_written(tmp_path: Path) -> None:
    readme = (REPO / "README.md").read_text()
    section = readme.split("\n## Testing your modes\n", 1)[1].split("\n## ", 1)[0]
    example = section.split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "conftest.py").write_text('pytest_plugins = ["agribot.testing.pytest_plugin"]\n')
    (tmp_path / "test_readme_example.py").write_text(example)
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "test_readme_example.py"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0 and "1 passed" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
def test_adding_a_gesture_from_registration_to_a_mission_that_obeys_it(tmp_path: Path) -> None:
    ran = run_guide(REPO / "docs" / "adding_a_gesture.md", tmp_path)
    mission = next(r for r in ran if r.argv[:2] == ["agribot", "run"])
    assert "follow (anna): toy_both_fists from the locked worker" in mission.output, mission.output
    assert (tmp_path / "toy_extended.pt").exists() and (tmp_path / "toy_quick.pt").exists()
