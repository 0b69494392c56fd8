"""The live node end to end over real Zenoh peers on 127.0.0.1: a scripted robot publishes CDR
frames of a simulated worker (the fake pose backend reads the frame index from the image and
returns her keypoints) with aligned depth and odometry; the real stack -- tracker, neural
gesture and activity recognisers, gate, tree, controllers, governor -- answers on cmd_vel.

Each fault is injected while the robot is being driven forward, so a zero that follows it is
the watchdog's doing, not the stack idling. Timings: the tests' stale limit is 0.3 s; the issue
allows 0.1 s beyond it for the zero to go out. Every check waits generously for what it expects,
and no latency is asserted.
"""

from __future__ import annotations

import contextlib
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

from agribot.live.brain import BrainStep, StackBrain
from agribot.live.messages import Fix
from agribot.live.robot_peer import RobotPeer
from agribot.live.session import SessionOptions, open_session
from agribot.pose.base import PoseDetection
from agribot.sources.base import Frame

pytest.importorskip("zenoh")

LIMIT = TEST_STALE + 0.1  # [s] the bound: zero velocity within 0.1 s after the stale limit


@pytest.fixture(scope="module")
def wave() -> tuple[list, list]:
    """Ana locks and has the robot follow; Ben beside her gestures too: 16 s of frames."""
    return simulated_people(two_worker_mission())


def _events(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


class FaultyBrain:
    """The real stack, raising on the first step after ``armed`` is set (a bug in a tick)."""

    def __init__(self, brain: StackBrain) -> None:
        self.brain, self.armed = brain, False

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool,
             fix: Fix | None = None) -> BrainStep:  # fmt: skip
        if self.armed:
            raise RuntimeError("injected fault in the tick")
        return self.brain.step(frame, detections, operator_reset, fix)


@pytest.fixture(scope="module")
def followed(wave: tuple[list, list], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One run, each fault injected while the robot is driven forward: lock and follow; odometry
    stops and comes back; the camera stops and comes back; Ben gestures; the robot's peer is lost
    (an observer peer on the stack's other endpoint watches cmd_vel) and restarts on the same
    endpoint; the stack answers again; then a tick raises.

    Topology: the robot listens (as zenoh-bridge-ros2dds on a robot does), the stack connects to
    it and listens for the observer."""
    keypoints, depths = wave
    register(keypoints)
    out = tmp_path_factory.mktemp("live")
    robot_ep, watch_ep = free_endpoint(), free_endpoint()
    cfg = live_config()
    found: dict[str, Any] = {"out": out}
    faulty: list[FaultyBrain] = []

    def wrap(brain: StackBrain) -> FaultyBrain:
        faulty.append(FaultyBrain(brain))
        return faulty[0]

    with session(listen=robot_ep) as robot_s, stack_session(robot_ep, watch_ep) as stack_s, \
            session(connect=watch_ep) as watch_s:  # fmt: skip
        watcher = RobotPeer(watch_s, cfg)
        robot = RobotPeer(robot_s, cfg)
        with start_node(stack_s, two_worker_mission(), cfg, out, wrap) as running:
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
            # one pose frame takes 1 s: the watchdog goes on checking and stops the robot meanwhile
            found["moving_before_slow"] = play_until(robot, script, moving(robot), timeout=5.0)
            checks = running.node.watchdog.checks
            running.backend.arm(1.0)
            play_until(robot, script, lambda: False, timeout=1.2)
            slow = running.backend.slow_started
            found["slow_zero"] = None if slow is None else first_zero_after(robot, slow)
            found["checks_during_slow"] = running.node.watchdog.checks - checks
            # the robot's peer is lost while the robot is driven
            found["moving_before_loss"] = play_until(robot, script, moving(robot), timeout=5.0)
            robot.close()
            last = time.monotonic()
            robot_s.close()
            found["loss_zero"] = first_zero_after(watcher, last)
            found["loss_faults"] = wait_for(lambda: "camera stale" in (watcher.last_state() or {}).get("faults", ()))
            # ... and comes back on the same endpoint: the stack reconnects by itself
            with session(listen=robot_ep) as robot_s2:
                robot2 = RobotPeer(robot_s2, cfg)
                steps = running.node.stats.steps
                found["answered"] = play_until(robot2, script, lambda: running.node.stats.steps > steps + 5
                                               and bool(robot2.states), timeout=15.0)  # fmt: skip
                found["moving_after_reconnect"] = play_until(robot2, script, moving(robot2), timeout=10.0)
                # a tick raises
                faulty[0].armed = True
                armed = time.monotonic()
                found["ended"] = play_until(robot2, script, lambda: not running.thread.is_alive(), timeout=10.0)
                time.sleep(0.2)
                found["after_fault"] = robot2.commands_since(armed)
                found["code"] = running.result.get("code")
                robot2.close()
            found["summary"] = running.node.summary()
        watcher.close()
    delays = {k: found[k] for k in ("odom_zero", "camera_zero", "slow_zero", "loss_zero")}
    print(f"\nwatchdog: first zero after the fault [s] (limit 0.3 + 0.1): {delays}")  # pytest -s shows it
    found["events"] = _events(out)
    return found


def wait_for(condition: Any, timeout: float = 2.0) -> bool:
    """Poll ``condition()`` until true or ``timeout`` [s]."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.01)
    return False


def stack_session(robot_ep: str, watch_ep: str) -> Any:
    """The stack's session: connects to the robot, listens for an observer."""
    return contextlib.closing(open_session(SessionOptions(connect=(robot_ep,), listen=(watch_ep,))))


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
    assert followed["odom_zero"] is not None and followed["odom_zero"] <= LIMIT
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


def test_a_slow_pose_frame_never_delays_the_watchdog(followed: dict[str, Any]) -> None:
    assert followed["moving_before_slow"]
    assert followed["slow_zero"] is not None and followed["slow_zero"] <= LIMIT  # tick_overrun 0.3 s + 0.1 s
    assert followed["checks_during_slow"] >= 20  # every 20 ms while the pose thread slept for 1 s
    assert any("pose overrun" in e["faults"] for e in followed["events"] if e["type"] == "watchdog")


def test_losing_the_robots_peer_stops_the_robot_and_the_stack_reconnects(followed: dict[str, Any]) -> None:
    assert followed["moving_before_loss"]
    assert followed["loss_zero"] is not None and followed["loss_zero"] <= LIMIT
    assert followed["loss_faults"], "the state never said the camera was stale"
    assert followed["answered"], "no answer after the robot's peer came back"
    assert followed["moving_after_reconnect"]


def test_an_exception_in_a_tick_stops_the_robot_and_ends_the_run_with_3(followed: dict[str, Any]) -> None:
    assert followed["ended"] and followed["code"] == 3
    after = followed["after_fault"]
    assert after and (after[-1].v, after[-1].w) == (0.0, 0.0)
    failures = [e for e in followed["events"] if e["type"] == "failure"]
    assert failures and "injected fault" in failures[0]["error"]
    assert followed["events"][-1]["type"] == "stop"
    s = followed["summary"]
    assert s["steps"] > 50 and s["latency_excluding_pose"]["n"] == s["steps"]
