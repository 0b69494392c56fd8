"""The robot stack's own API (agribot.stack): built from the stack configuration alone, stepped
on sensor frames, one tree state per stack."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agribot.core.vocabulary import Mode
from agribot.stack import Detection, Odometry, RobotStack, SensorFrame, StackConfig
from tests.replay_fakes import simulated_people, wave_mission

Wave = tuple[StackConfig, list[tuple[Detection, ...]]]


@pytest.fixture(scope="module")
def wave() -> Wave:
    """The stack config of a static robot and the detections of a worker who waves, then beckons."""
    mission = wave_mission()
    keypoints, depths = simulated_people(mission)
    frames = [tuple(Detection(k, d) for k, d in zip(ks, ds, strict=True)) for ks, ds in zip(keypoints, depths,
                                                                                             strict=True)]  # fmt: skip
    return mission.stack_config(), frames


def test_a_stack_from_the_stack_config_alone_locks_and_follows_the_waving_worker(wave: Wave) -> None:
    config, frames = wave
    stack = RobotStack(config)
    outs = [stack.step(SensorFrame(t=0.1 * i, detections=dets)) for i, dets in enumerate(frames)]
    accepted = [d.command for o in outs for d in o.decisions if d.accepted]
    assert accepted[:2] == ["lock", "follow"]
    assert outs[-1].mode is Mode.FOLLOW and outs[-1].locked is not None
    assert all(np.isfinite([o.v, o.w]).all() for o in outs)
    kinds = [r["type"] for r in stack.events.records]
    assert "command_accepted" in kinds and "mode_change" in kinds  # the stack writes the event log
    assert outs[-1].detections[0].track == outs[-1].locked and outs[-1].detections[0].depth == "measured"


def test_two_stacks_in_one_process_keep_their_own_mode(wave: Wave) -> None:
    config, frames = wave
    watching, empty = RobotStack(config), RobotStack(config)
    for i, dets in enumerate(frames):
        a = watching.step(SensorFrame(t=0.1 * i, detections=dets))
        b = empty.step(SensorFrame(t=0.1 * i, detections=()))
    assert a.mode is Mode.FOLLOW and b.mode is Mode.IDLE
    RobotStack(config)  # building a third stack resets neither
    assert watching.mode is Mode.FOLLOW and empty.mode is Mode.IDLE


def test_odometry_moves_the_pose_and_a_given_pose_replaces_it(wave: Wave) -> None:
    config, _ = wave
    stack = RobotStack(config, start_pose=(0.0, 0.0, 0.0))
    out = None
    for i in range(10):
        out = stack.step(SensorFrame(t=0.1 * i, detections=(), odometry=Odometry(v=1.0, heading=0.0, dt=0.1)))
    assert out is not None and out.pose.x == pytest.approx(1.0, abs=0.05) and abs(out.pose.y) < 0.05
    out = stack.step(SensorFrame(t=1.0, detections=(), pose=(5.0, 2.0, 1.0)))
    assert (out.pose.x, out.pose.y, out.pose.heading) == (5.0, 2.0, 1.0)


def test_a_frame_carries_detections_or_an_image_not_both() -> None:
    from agribot.stack import CameraImage

    with pytest.raises(ValueError, match="not both"):
        SensorFrame(t=0.0, detections=(), image=CameraImage(np.zeros((4, 4, 3), np.uint8)))


def test_a_robot_configuration_file_has_the_stack_sections_and_no_scenario(tmp_path: Path) -> None:
    from agribot.mission import MissionError, load_stack_config

    path = tmp_path / "robot.yaml"
    path.write_text("robot: {length: 1.0}\nsafety: {min_gap: 0.6}\ngestures: {left_fist: unlock}\n")
    config = load_stack_config(path)
    assert config.robot.length == 1.0 and config.safety.min_gap == 0.6 and config.command_map["left_fist"] == "unlock"
    RobotStack(config).step(SensorFrame(t=0.0, detections=()))
    path.write_text("robot: {length: 1.0}\nworkers: []\n")
    with pytest.raises(MissionError, match="workers: a robot configuration has no scenario"):
        load_stack_config(path)


def test_a_ceiling_cut_is_named_with_who_came_into_view(wave: Wave) -> None:
    """The ride figures' cause of a ceiling cut: the rule that set it, and whether someone was
    first seen that tick (inside the near radius or not) -- nothing could have planned for her."""
    from agribot.control.safety import PersonGap

    config, _ = wave
    stack = RobotStack(config)
    front = config.robot.length / 2.0
    worker = PersonGap(front + 1.6, 0.0, followed=True)
    stack._last_gaps = [worker]
    assert stack.ceiling_cut(1.0, [worker]) == "ceiling: near-people cap"  # her profile, nobody new
    seen = PersonGap(front + config.safety.near_radius + 0.1, -1.4)
    assert stack.ceiling_cut(1.0, [worker, seen]) == "ceiling: near-people cap, someone newly seen"
    inside = PersonGap(front + 1.0, -1.0)
    assert stack.ceiling_cut(1.0, [worker, inside]) == "ceiling: near-people cap, someone newly inside the near radius"
