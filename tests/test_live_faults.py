"""Faults on a live robot over real Zenoh peers: the e-stop latch across a restart of the stack and
the operator's reset; SIGTERM to an ``agribot live`` process (the robot's peer lost and restarted,
odometry or camera stopping and an exception in a tick: tests/test_live_node.py).

The stack is the real one (fake pose backend only); each fault is injected while the robot is
being driven forward, so a zero that follows it is the watchdog's doing, not the stack idling.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from live_helpers import (
    TEST_STALE,
    Script,
    first_zero_after,
    free_endpoint,
    live_config,
    moving,
    play_until,
    register,
    session,
    start_node,
)
from replay_fakes import simulated_people, wave_mission

from agribot.live.robot_peer import RobotPeer
from agribot.mission import Mission

pytest.importorskip("zenoh")

LIMIT = TEST_STALE + 0.1  # [s] zero velocity within 0.1 s after the stale limit
TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def wave() -> tuple[list, list]:
    return simulated_people(wave_mission(duration=14.0))


def estop_mission() -> Mission:
    """A worker 3.5 m ahead waves both hands (emergency stop: anyone's is obeyed)."""
    return Mission.model_validate({
        "name": "live_estop", "seed": 5, "duration": 8.0,
        "robot": {"pose": [0.0, 0.0, 0.0], "camera": {"pitch_deg": 10, "fx": 615.0, "fy": 615.0}},
        "workers": [{"id": "ana", "height": 1.7, "pose": [3.5, 0.0, 3.14159],
                     "script": [{"at": 1.0, "gesture": "both_hands_wave"}, {"stand": 10}]}],
        "perception": {"pixel_sigma": 0.0, "depth_sigma": 0.0, "joint_dropout": 0.0},
    })  # fmt: skip


def test_estop_latch_outlives_a_restart_and_only_the_operator_reset_clears_it(wave: tuple, tmp_path: Path) -> None:
    stop_kp, stop_depth = simulated_people(estop_mission())
    ep = free_endpoint()
    cfg = live_config()
    nodes: list[Any] = []
    with session(listen=ep) as robot_s, session(connect=ep) as stack_s, contextlib.ExitStack() as stop_all:
        stop_all.callback(lambda: [n.__exit__(None) for n in nodes])
        robot = RobotPeer(robot_s, cfg)
        register(stop_kp)
        first = start_node(stack_s, estop_mission(), cfg, tmp_path)
        nodes.append(first)
        script = Script(stop_kp, stop_depth)
        stopped = play_until(robot, script, lambda: (robot.last_state() or {}).get("mode") == "emergency_stop", 20.0)
        assert stopped
        assert (tmp_path / "estop.latch").exists()
        robot.reset(False)  # a reset message that says no: nothing changes
        play_until(robot, script, lambda: False, timeout=0.5)
        assert robot.last_state()["mode"] == "emergency_stop"
        assert first.stop() == 0  # the stack goes down mid-run, latched
        # a new stack on the same robot: the worker locks and beckons; the latch keeps it still
        keypoints, depths = wave
        register(keypoints)
        second = start_node(stack_s, wave_mission(duration=14.0), cfg, tmp_path)
        nodes.append(second)
        script = Script(keypoints, depths)
        assert play_until(robot, script, lambda: (robot.last_state() or {}).get("mode") == "follow", timeout=25.0)
        play_until(robot, script, lambda: False, timeout=0.5)
        state = robot.last_state()
        assert state["estop_latched"] and "estop latched: operator reset needed" in state["faults"]
        since = time.monotonic() - 1.0
        assert all((c.v, c.w) == (0.0, 0.0) for c in robot.commands_since(since))
        robot.reset(True)  # the operator's deliberate reset
        assert play_until(robot, script, moving(robot), timeout=5.0), "commands did not pass after the reset"
        assert not (tmp_path / "estop.latch").exists()
        stopped_at = time.monotonic()
        assert second.stop() == 0  # a normal stop while the robot is driven: zero goes out last
        time.sleep(0.3)
        after = robot.commands_since(stopped_at)
        assert after and (after[-1].v, after[-1].w) == (0.0, 0.0)
        robot.close()
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert any(e["type"] == "command_accepted" and e["command"] == "emergency_stop" for e in events)
    assert [e["latched"] for e in events if e["type"] == "estop_reset"] == [True]


def test_sigterm_stops_the_robot_and_exits_3(wave: tuple, tmp_path: Path) -> None:
    keypoints, depths = wave
    ep = free_endpoint()
    cfg = live_config()
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    robot_yaml = tmp_path / "robot.yaml"
    robot_yaml.write_text("name: live_wave\nrobot:\n  camera: {fx: 615, fy: 615}\nlive:\n"
                          f"  stale: {{camera: {TEST_STALE}, odom: {TEST_STALE}}}\n"
                          "  camera: {height: 1.7, pitch_deg: 10}\n")  # fmt: skip
    with session(listen=ep) as robot_s:
        robot = RobotPeer(robot_s, cfg)
        proc = subprocess.Popen([sys.executable, "-m", "agribot.live.cli", str(robot_yaml), "--connect", ep,
                                 "--pose", "fake-scripted", "--pose-plugin", "live_fake_plugin",
                                 "--out", str(tmp_path / "out"), "--quiet"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # fmt: skip
        try:
            script = Script(keypoints, depths)
            answered = play_until(robot, script, lambda: bool(robot.states) or proc.poll() is not None, 60.0)
            assert answered and proc.poll() is None, proc.stdout.read() if proc.stdout else "the stack never answered"
            script.index = 0  # the worker's gestures from the start, now that the stack listens
            assert play_until(robot, script, moving(robot), timeout=25.0)
            sent = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            zero = first_zero_after(robot, sent)
            print(f"\nSIGTERM: first zero {zero} s after the signal")  # pytest -s shows it
            assert zero is not None and zero <= 0.1 + TEST_STALE
            code = proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        robot.close()
    output = proc.stdout.read() if proc.stdout else ""
    assert code == 3, output
    events = [json.loads(line) for line in (tmp_path / "out" / "events.jsonl").read_text().splitlines()]
    assert any(e["type"] == "failure" and "SIGTERM" in e["error"] for e in events)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["steps"] > 20
