"""The robot stack's own API (agribot.stack): built from the stack configuration alone, stepped
on sensor frames, one tree state per stack."""

from __future__ import annotations

import math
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


def test_the_end_of_a_loading_approach_is_braked_not_cut(wave: Wave) -> None:
    """She stops loading 0.46 m from the robot's front (inside ``min_gap``) while it creeps towards
    her at 0.12 m/s: her gap keeps the loading approach (the governor still enforces
    ``loading_gap``) and the ceiling falls at the deceleration limit, 0.08 m/s per tick, to the
    standstill; once the robot stands, the hold is over and ``min_gap`` is hers again. Nothing is
    held where losing the approach cuts nothing: from 0.08 m/s (a stop within the limit) or 3 m
    away (a one-tick "loading" while following her)."""
    from agribot.control.safety import PersonGap

    config, _ = wave
    stack = RobotStack(config)
    front, dt = config.robot.length / 2.0, 0.1
    loading = PersonGap(front + 0.46, 0.0, loading_approach=True, followed=True)
    done = PersonGap(front + 0.46, 0.0, followed=True)
    stack._last_gaps = [loading]
    stack.smoother.v = 0.12
    gaps, ceiling = stack._hold_standoff([done], dt)
    assert gaps[0].loading_approach and ceiling == pytest.approx(0.12 - config.robot.max_accel * dt)
    assert stack.ceiling_cut(0.05, gaps, held=ceiling) == "ceiling: loading approach ended"
    stack._last_gaps = gaps
    stack.smoother.v = 0.0  # the robot stands: the hold is over
    gaps, ceiling = stack._hold_standoff([done], dt)
    assert not gaps[0].loading_approach and ceiling == float("inf")
    stack.smoother.v = -0.1  # backing off from her never holds it
    stack._last_gaps = [loading]
    assert stack._hold_standoff([done], dt) == ([done], float("inf"))
    stack.smoother.v = 0.08
    assert stack._hold_standoff([done], dt) == ([done], float("inf"))
    far = PersonGap(front + 3.0, 0.0, followed=True)
    stack._last_gaps, stack.smoother.v = [PersonGap(front + 3.0, 0.0, loading_approach=True, followed=True)], 1.0
    assert stack._hold_standoff([far], dt) == ([far], float("inf"))


def test_a_person_who_left_the_image_is_kept_clear_of_where_he_was_seen_and_where_he_is_predicted() -> None:
    """A bystander last detected 1 s ago 2.4 m ahead, 1.46 m to the left, whose track has since
    coasted 0.4 m on (a velocity from his last partial views at the image's edge): the governor's
    people include both places, as for a track whose prediction has barely moved from its last
    detection (kept from the first undetected tick, so it parts from the prediction gradually);
    the locked worker's coasting (planned for by the stack itself) adds nothing."""
    from types import SimpleNamespace

    from agribot.core.contracts import Person
    from agribot.navigation.localisation import PoseEstimate
    from agribot.stack.glue import remembered_people

    def track(tid: int, seen: tuple[float, float], now: tuple[float, float], last_seen: float) -> SimpleNamespace:
        return SimpleNamespace(id=tid, last_seen=last_seen, position=np.array(now), seen_at=np.array(seen))

    him = track(3, (2.4, 1.46), (2.8, 1.46), 9.0)
    her = track(1, (2.0, 0.0), (2.5, 0.0), 9.0)
    still = track(4, (4.0, -1.0), (4.05, -1.0), 9.0)
    tracker = SimpleNamespace(confirmed=lambda: [him, her, still])
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.0)
    seen = [Person(3, 2.8, 1.46, True), Person(1, 2.5, 0.0, True), Person(4, 4.05, -1.0, True)]
    nearby = remembered_people(tracker, pose, 10.0, seen, exclude=1)  # type: ignore[arg-type]
    assert nearby == [pytest.approx((2.4, 1.46)), pytest.approx((4.0, -1.0))]
    lost = remembered_people(tracker, pose, 10.0, [], exclude=1)  # type: ignore[arg-type]
    assert lost == [pytest.approx((2.8, 1.46)), pytest.approx((2.4, 1.46)), pytest.approx((2.5, 0.0)),
                    pytest.approx((4.05, -1.0)), pytest.approx((4.0, -1.0))]  # fmt: skip
    him.last_seen = 10.0  # detected this tick: nothing but the track itself
    assert remembered_people(tracker, pose, 10.0, seen, exclude=1) == [pytest.approx((4.0, -1.0))]  # type: ignore[arg-type]


def test_a_safety_ring_return_at_the_followed_workers_detected_body_is_her_not_a_bystander() -> None:
    """Eval seed 132702: turning to load, her track's point ran 0.51 m ahead of her body (1.59 m
    ahead, her detected body and the ring's return of her legs 2.03 and 2.10 m): the return is
    her, not a bystander 2.1 m ahead (which cut the robot from 0.44 to 0.2 m/s in a tick). A
    return at her body while her track's point is farther from the robot than it is kept (the
    governor keeps clear of the nearer place); one 0.6 m from both is someone else."""
    from types import SimpleNamespace

    from agribot.core.contracts import Person
    from agribot.navigation.localisation import PoseEstimate
    from agribot.stack.glue import remembered_people

    her = SimpleNamespace(id=1, last_seen=10.0, position=np.array([1.59, -0.06]), seen_at=np.array([1.59, -0.06]),
                          anchor=np.array([2.03, 0.01]))  # fmt: skip
    tracker = SimpleNamespace(confirmed=lambda: [her], tracks={1: her})
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.0)
    seen = [Person(1, 1.59, -0.06, True)]
    assert remembered_people(tracker, pose, 10.0, seen, ((2.10, 0.015),), exclude=1) == []  # type: ignore[arg-type]
    other = (2.10, 0.62)  # 0.61 m from her body, 0.94 m from her point
    assert remembered_people(tracker, pose, 10.0, seen, (other,), exclude=1) == [other]  # type: ignore[arg-type]
    her.position = np.array([2.5, 0.0])  # her point beyond the return: the return is the nearer place
    seen = [Person(1, 2.5, 0.0, True)]
    assert remembered_people(tracker, pose, 10.0, seen, ((1.95, 0.0),), exclude=1) == [(1.95, 0.0)]  # type: ignore[arg-type]
    her.position, her.last_seen = np.array([1.59, -0.06]), 9.9  # not detected this tick: no body seen now
    assert remembered_people(tracker, pose, 10.0, [Person(1, 1.59, -0.06, True)], ((2.10, 0.015),),
                             exclude=1) == [(2.10, 0.015)]  # type: ignore[arg-type]  # fmt: skip


def test_a_safety_ring_return_nearer_than_a_remembered_place_is_kept() -> None:
    """Tune seed 88: a bystander beside the robot's front, out of the camera's view since 3 s; the
    ring's return of his legs 0.1 m nearer than where he was remembered. The governor keeps clear of
    both (the nearer decides), so the return does not appear only when his memory runs out; a
    return beyond the remembered place is that place (nothing added)."""
    from types import SimpleNamespace

    from agribot.navigation.localisation import PoseEstimate
    from agribot.stack.glue import remembered_people

    him = SimpleNamespace(id=2, last_seen=7.5, position=np.array([1.05, 1.29]), seen_at=np.array([0.96, 0.96]))
    tracker = SimpleNamespace(confirmed=lambda: [him], tracks={2: him})
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.0)
    nearer = (0.86, 0.95)
    assert remembered_people(tracker, pose, 10.0, [], (nearer,), exclude=1)[-1] == nearer  # type: ignore[arg-type]
    beyond = (1.0, 1.05)
    assert len(remembered_people(tracker, pose, 10.0, [], (beyond,), exclude=1)) == 2  # type: ignore[arg-type]


def test_the_followed_workers_allowance_falls_no_faster_than_the_robot_can_brake_to_her_cap() -> None:
    """Eval seed 135198: her receding allowance fell at its own rate while the cap's profile fell
    with the closing gap too, cutting the robot from 0.78 to 0.63 m/s in a tick. The least allowance
    whose cap is still the speed one tick of braking reaches, by hand (near radius 1.5 m, follow
    cap 0.5 m/s, profile 0.72 m/s²): 1.0 m/s braked to at 2.0 m needs sqrt(1 - 2·0.72·0.5) = 0.529
    m/s of cap, an allowance of 0.029; inside the radius the cap is flat; a cap already above the
    floor needs none."""
    from agribot.config.robot import Safety
    from agribot.control.safety import near_cap
    from agribot.stack.glue import RecedingAllowance, brakeable_allowance

    s = Safety()
    assert brakeable_allowance(2.0, 1.0, s, 0.72) == pytest.approx(math.sqrt(1.0 - 0.72) - 0.5)
    assert brakeable_allowance(1.0, 0.7, s, 0.72) == pytest.approx(0.2)
    assert brakeable_allowance(2.0, 0.9, s, 0.72) == 0.0  # sqrt(0.81 - 0.72) = 0.3 < 0.5
    assert brakeable_allowance(2.0, 0.0, s, 0.72) == 0.0
    assert brakeable_allowance(math.nan, 1.0, s, 0.72) == 0.0
    for gap, floor in ((1.7, 0.70), (2.4, 1.1), (3.0, 1.2), (0.8, 0.6)):
        allow = brakeable_allowance(gap, floor, s, 0.72)
        assert near_cap(gap, s.near_radius, s.follow_near_speed + allow, 0.72) >= floor - 1e-9
    held = RecedingAllowance(0.72, 0.1)
    assert held.at_least(0.029) == pytest.approx(0.1)  # never lowered
    assert held.at_least(0.3) == pytest.approx(0.3)
    assert held.at_least(math.nan) == pytest.approx(0.3)
