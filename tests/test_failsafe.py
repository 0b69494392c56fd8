"""Fail-safe on every exit: an interrupt or SIGTERM mid-run stops the robot, logs a failure
and writes complete outputs with a non-zero exit; two runners in one process stay apart."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agribot.mission import parse_mission
from agribot.runtime import MissionRunner, RunFailedError

MISSION = """
name: long_walk
duration: 3600
perception: {leg_prediction: false}
recognisers: {gesture: oracle, activity: oracle}
robot: {pose: [2.0, 5.0, 0.0]}
workers:
  - id: ana
    pose: [6.0, 5.0, 3.14159]
    script:
      - {at: 1, gesture: left_hand_wave}
      - {gesture: left_hand_come}
      - {turn: 0}
      - {walk_to: [40, 5], speed: 0.8}
      - {stand: 3000}
"""


def test_sigterm_mid_run_stops_the_robot_logs_and_exits_non_zero(tmp_path: Path) -> None:
    mission = tmp_path / "long_walk.yaml"
    mission.write_text(MISSION)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "agribot.cli", "run", str(mission), "--out", str(out), "--quiet",
                             "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    time.sleep(8.0)  # imports, then a few hundred simulated seconds
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, err.decode()
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    failure = events[-1]
    assert failure["type"] == "failure" and "SIGTERM" in failure["error"]
    assert "stop commanded" in failure["action"]
    assert json.loads((out / "metrics.json").read_text())["failed_at_s"] > 0.0
    assert b"Traceback" not in err


def test_an_interrupt_in_any_part_of_a_tick_stops_the_robot() -> None:
    runner = MissionRunner(parse_mission(MISSION.replace("duration: 3600", "duration: 30")))

    def interrupt(t: float) -> None:
        if t > 10.0:
            raise KeyboardInterrupt

    with pytest.raises(RunFailedError) as info:
        runner.run(interrupt)
    assert isinstance(info.value.cause, KeyboardInterrupt)
    assert runner.sim.robot.state.v == 0.0 and runner.sim.robot.state.w == 0.0
    assert runner.recorder.events[-1]["type"] == "failure"


def test_a_second_runner_does_not_clear_the_first_ones_emergency_stop() -> None:
    text = MISSION.replace("duration: 3600", "duration: 12").replace(
        "      - {gesture: left_hand_come}", "      - {gesture: both_hands_wave}")
    first = MissionRunner(parse_mission(text))
    first.run()
    assert first.reader.mode.value == "emergency_stop"
    MissionRunner(parse_mission(text))  # builds a tree of its own
    assert first.reader.mode.value == "emergency_stop"
