"""The live node end to end over real Zenoh peers on 127.0.0.1: a scripted robot publishes CDR
frames of a simulated worker (the fake pose backend reads the frame index from the image and
returns her keypoints) with aligned depth and odometry; the real stack -- tracker, neural
gesture and activity recognisers, gate, tree, controllers, governor -- answers on cmd_vel.

Timings: the tests' stale limit is 0.3 s; the issue allows 0.1 s beyond it for the zero to go
out. Every check waits generously for what it expects, and no latency is asserted.
"""

from __future__ import annotations

import json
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
    two_worker_mission,
)
from replay_fakes import simulated_people

from agribot.live.robot_peer import RobotPeer

pytest.importorskip("zenoh")

LIMIT = TEST_STALE + 0.1  # [s] the bound: zero velocity within 0.1 s after the stale limit


@pytest.fixture(scope="module")
def wave() -> tuple[list, list]:
    """Ana locks and has the robot follow; Ben beside her gestures too: 16 s of frames."""
    return simulated_people(two_worker_mission())


def _events(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def followed(wave: tuple[list, list], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One run: lock, follow (the robot is driven forward), odometry stops and comes back, the camera
    stops and comes back, then the node is stopped while the robot is moving."""
    keypoints, depths = wave
    register(keypoints)
    out = tmp_path_factory.mktemp("live")
    ep = free_endpoint()
    found: dict[str, Any] = {"out": out}
    with session(listen=ep) as robot_s, session(connect=ep) as stack_s:
        robot = RobotPeer(robot_s, live_config())
        running = start_node(stack_s, two_worker_mission(), live_config(), out)
        script = Script(keypoints, depths)
        found["followed"] = play_until(robot, script, moving(robot), timeout=25.0)
        found["states"] = [s for _, s in robot.states]
        # odometry stops, the camera goes on
        last = time.monotonic()
        play_until(robot, script, lambda: False, timeout=0.8, odom=False)
        found["odom_zero"] = first_zero_after(robot, last)
        found["odom_state"] = robot.last_state()
        found["resumed"] = play_until(robot, script, moving(robot), timeout=5.0)
        # the camera stops, odometry goes on
        last = time.monotonic()
        script.publish(robot)  # one last full frame
        play_until(robot, script, lambda: False, timeout=0.8, camera=False)
        found["camera_zero"] = first_zero_after(robot, last)
        found["camera_state"] = robot.last_state()
        found["diagnostics"] = list(robot.diagnostics)
        found["moving_again"] = play_until(robot, script, moving(robot), timeout=5.0)
        play_until(robot, script, lambda: script.index >= 95, timeout=5.0)  # Ben's gestures, up to 9.5 s
        found["moving_before_exit"] = moving(robot)()
        t_exit = time.monotonic()
        found["code"] = running.stop()
        time.sleep(0.3)
        found["after_exit"] = robot.commands_since(t_exit)
        found["summary"] = running.node.summary()
        robot.close()
    found["events"] = _events(out)
    return found


def test_the_stack_answers_a_wave_and_a_beckon_with_cmd_vel(followed: dict[str, Any]) -> None:
    assert followed["followed"], "the robot never got a forward command"
    modes = [s["mode"] for s in followed["states"]]
    assert "locked" in modes and modes[-1] == "follow"
    events = followed["events"]
    locks = [e for e in events if e["type"] == "command_accepted" and e["command"] == "lock"]
    assert locks and locks[0]["gesture"] == "left_hand_wave"
    assert any(e["type"] == "mode_change" and e["to"] == "follow" for e in events)
    ticks = [e for e in events if e["type"] == "tick"]
    seen = [p["depth"] for e in ticks for p in e["people"]]
    assert seen and seen.count("measured") >= 0.9 * len(seen)  # the aligned depth images were used


def test_a_gesture_of_someone_not_locked_is_never_obeyed(followed: dict[str, Any]) -> None:
    events = followed["events"]
    lock = next(e for e in events if e["type"] == "command_accepted" and e["command"] == "lock")
    accepted = [e for e in events if e["type"] == "command_accepted"]
    assert all(e["track"] == lock["track"] for e in accepted)
    ignored = [e for e in events if e["type"] == "command_ignored" and e["track"] != lock["track"]]
    assert {e["command"] for e in ignored} & {"pause", "unlock"}, "Ben's gestures were not even recognised"
    follows = [e for e in events if e["type"] == "mode_change"]
    assert follows[-1]["to"] == "follow"


def test_odometry_stopping_stops_the_robot_within_the_limit(followed: dict[str, Any]) -> None:
    assert followed["odom_zero"] is not None and followed["odom_zero"] <= TEST_STALE + LIMIT
    assert "odometry stale" in followed["odom_state"]["faults"]
    assert followed["resumed"], "commands did not pass again once odometry came back"


def test_camera_stopping_stops_the_robot_within_the_limit(followed: dict[str, Any]) -> None:
    assert followed["camera_zero"] is not None and followed["camera_zero"] <= LIMIT
    assert "camera stale" in followed["camera_state"]["faults"]
    watchdog = [e for e in followed["events"] if e["type"] == "watchdog"]
    assert any("camera stale" in e["faults"] for e in watchdog)
    assert any("odometry stale" in e["faults"] for e in watchdog)
    stale = [d for _, d in followed["diagnostics"] if "camera stale" in d.status[0].message]
    assert stale and stale[0].status[0].level == 2  # ERROR


def test_stopping_the_node_sends_zero_last(followed: dict[str, Any]) -> None:
    assert followed["moving_before_exit"] and followed["code"] == 0
    after = followed["after_exit"]
    assert after and (after[-1].v, after[-1].w) == (0.0, 0.0)
    assert followed["events"][-1]["type"] == "stop"
    s = followed["summary"]
    assert s["steps"] > 50 and s["latency_excluding_pose"]["n"] == s["steps"]
