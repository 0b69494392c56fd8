"""Controller and safety governor against hand-computed values."""

from __future__ import annotations

import math

import pytest

from agribot.commands import CommandGateFilter
from agribot.control.follow import PID, follow_distance_goal, pure_pursuit_omega
from agribot.control.safety import PersonGap, SafetyGovernor
from agribot.core.world import Box, Occluders
from agribot.mission import CommandGate, Following, Robot, Safety
from agribot.recognisers.base import Estimate


def test_eq15_distance_goals() -> None:
    cfg = Following()
    assert follow_distance_goal("harvest_semi_squat", 1.2, cfg) == pytest.approx(2.0)
    assert follow_distance_goal("loading", 1.2, cfg) == pytest.approx(1.0)
    assert follow_distance_goal("transition", 1.2, cfg) == pytest.approx(1.0)
    assert follow_distance_goal(None, 1.2, cfg) == pytest.approx(2.0)


def test_eq16_pid_step_by_hand() -> None:
    pid = PID(0.8, 1e-5, 0.1, -1.0, 1.0)
    assert pid.step(0.5, 0.1) == pytest.approx(0.8 * 0.5 + 1e-5 * 0.05)
    # second step: derivative (0.3 - 0.5) / 0.1 = -2
    assert pid.step(0.3, 0.1) == pytest.approx(0.8 * 0.3 + 1e-5 * 0.08 + 0.1 * -2.0)


def test_pid_anti_windup_holds_the_integral_while_saturated() -> None:
    pid = PID(0.8, 1.0, 0.0, -0.5, 0.5)
    for _ in range(50):
        assert pid.step(10.0, 0.1) == 0.5
    assert pid.integral == 0.0


def test_eq17_pure_pursuit_and_its_guards() -> None:
    # v/eta = Kp when v = Kp eta: omega = 2 Kp sin(theta)
    th = math.atan2(0.5, 2.0)
    assert pure_pursuit_omega(0.8 * 0.5, 0.5, 2.0, 0.5, 0.8) == pytest.approx(2 * 0.8 * math.sin(th))
    assert math.isfinite(pure_pursuit_omega(0.3, 0.0, 2.0, 0.5, 0.8))  # eta -> 0
    # too close (eta < 0, reversing) still turns towards the target
    assert pure_pursuit_omega(-0.2, -0.25, 1.0, -0.4, 0.8) < 0


def _gov(boxes: list[Box] | None = None) -> SafetyGovernor:
    return SafetyGovernor(Safety(), Robot(), Occluders(boxes or []))


def test_speed_is_capped_near_people() -> None:
    out = _gov().govern(1.0, 0.0, pose=(0, 0, 0), people=[PersonGap(1.8, 0.0)], perception_age=0, estop=False)
    assert out.v == pytest.approx(0.2)


def test_no_approach_below_min_gap() -> None:
    out = _gov().govern(0.2, 0.0, pose=(0, 0, 0), people=[PersonGap(0.6 + 0.45, 0.0)], perception_age=0,
                        estop=False)  # fmt: skip
    assert out.v == 0.0
    back = _gov().govern(-0.2, 0.0, pose=(0, 0, 0), people=[PersonGap(1.05, 0.0)], perception_age=0, estop=False)
    assert back.v == pytest.approx(-0.2)  # opening the gap is allowed


def test_stale_perception_stops() -> None:
    out = _gov().govern(0.5, 0.3, pose=(0, 0, 0), people=[], perception_age=0.5, estop=False)
    assert (out.v, out.w) == (0.0, 0.0)


def test_estop_allows_only_the_slow_retreat() -> None:
    out = _gov().govern(-0.8, 0.5, pose=(0, 0, 0), people=[], perception_age=0, estop=True)
    assert out.v == pytest.approx(-0.2) and out.w == 0.0


def test_no_motion_into_an_obstacle() -> None:
    wall = Box(0.8, 0.0, 0.2, 4.0, 1.0)  # 0.1 m ahead of the front
    out = _gov([wall]).govern(0.5, 0.0, pose=(0, 0, 0), people=[], perception_age=0, estop=False)
    assert out.v == 0.0


def test_command_gate_fires_once_after_the_hold_and_rearms() -> None:
    gate = CommandGateFilter(CommandGate(hold=0.3, rearm=0.5), {"left_hand_wave": "lock"})
    fired = []
    for i in range(30):
        t = i * 0.1
        label = "left_hand_wave" if i < 10 or i >= 20 else "standing"
        ev = gate.update(1, Estimate(label, 0.9, t), t)
        if ev:
            fired.append(round(t, 1))
    assert fired == [0.3, 2.3]


def test_command_gate_ignores_low_confidence_and_uses_short_estop_window() -> None:
    gate = CommandGateFilter(CommandGate(hold=0.3, emergency_hold=0.1), {"both_hands_wave": "emergency_stop"})
    assert gate.update(1, Estimate("both_hands_wave", 0.5, 0.0), 0.0) is None
    assert gate.update(2, Estimate("both_hands_wave", 0.9, 0.0), 0.0) is None
    assert gate.update(2, Estimate("both_hands_wave", 0.9, 0.1), 0.1) is not None
