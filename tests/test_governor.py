"""The safety governor is the last word: property tests over any (v, w) and any people layout,
and one test per stop reason it has. The invariant monitor is the referee."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agribot.control.monitor import InvariantMonitor
from agribot.control.safety import (
    BRAKE_HARD,
    PersonGap,
    SafeCommand,
    SafetyGovernor,
    near_cap,
    near_speed_for,
    outline_distance,
    profile_decel,
    turn_closing_rate,
)
from agribot.core.contracts import Person
from agribot.core.vocabulary import Mode
from agribot.core.world import Box, Occluders, boxes_in_robot_frame
from agribot.mission import Robot, Safety
from agribot.stack.glue import APPROACH_NOISE, person_gaps

SAFETY, ROBOT = Safety(), Robot()
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True) | st.floats(-5.0, 5.0)


def _gov(boxes: list[Box] | None = None) -> SafetyGovernor:
    return SafetyGovernor(SAFETY, ROBOT, Occluders(boxes or []))


def _govern(v: float, w: float, people: list[PersonGap], **kw: object) -> SafeCommand:
    args: dict[str, object] = {"pose": (0.0, 0.0, 0.0), "perception_age": 0.0, "estop": False, **kw}
    return _gov().govern(v, w, people=people, **args)  # type: ignore[arg-type]


people_st = st.lists(st.builds(PersonGap, x=st.floats(-3.0, 3.0), y=st.floats(-2.5, 2.5),
                               loading_approach=st.booleans(), followed=st.booleans(),
                               receding=ANY_FLOAT, approach=ANY_FLOAT), max_size=4)  # fmt: skip


@settings(max_examples=400, deadline=None, derandomize=True)
@given(v=ANY_FLOAT, w=ANY_FLOAT, people=people_st, estop=st.booleans())
def test_any_command_comes_out_finite_within_limits_and_never_into_a_person(v, w, people, estop) -> None:  # type: ignore[no-untyped-def]
    out = _govern(v, w, people, estop=estop)
    assert math.isfinite(out.v) and math.isfinite(out.w)
    assert -ROBOT.max_reverse - 1e-9 <= out.v <= ROBOT.max_speed + 1e-9
    assert abs(out.w) <= ROBOT.max_yaw_rate + 1e-9
    broken = InvariantMonitor(SAFETY, ROBOT).check(0.0, Mode.ESTOP if estop else Mode.FOLLOW, [], out, people, 1,
                                                   False)  # fmt: skip
    assert not broken, broken


@pytest.mark.parametrize(("v", "w"), [(math.nan, 0.0), (0.3, math.inf), (-math.inf, -math.inf), (math.nan, math.nan)])
def test_non_finite_command_is_refused_and_counted(v: float, w: float) -> None:
    gov = _gov()
    out = gov.govern(v, w, pose=(0.0, 0.0, 0.0), people=[], perception_age=0.0, estop=False)
    assert (out.v, out.w) == (0.0, 0.0) and out.interventions == ("non-finite command refused",)
    assert gov.refusals["non-finite command refused"] == 1


@pytest.mark.parametrize(("kw", "reason"), [
    ({"pose": (math.nan, 0.0, 0.0)}, "non-finite pose or perception age refused"),
    ({"perception_age": math.nan}, "non-finite pose or perception age refused"),
    ({"people": [PersonGap(math.inf, 0.0)]}, "non-finite person position refused"),
    ({"perception_age": 1.0}, "stale perception"),
    ({"follow_target_lost": True}, "target lost"),
])  # fmt: skip
def test_every_stop_reason_stops(kw: dict[str, object], reason: str) -> None:
    args: dict[str, object] = {"pose": (0.0, 0.0, 0.0), "people": [], "perception_age": 0.0, "estop": False, **kw}
    out = _gov().govern(0.5, 0.4, **args)  # type: ignore[arg-type]
    assert (out.v, out.w) == (0.0, 0.0) and out.interventions == (reason,)


def test_commands_are_clamped_to_the_robots_physical_limits() -> None:
    out = _govern(1e9, -1e9, [])
    assert out.v == ROBOT.max_speed and out.w == -ROBOT.max_yaw_rate
    assert _govern(-1e9, 0.0, []).v == -ROBOT.max_reverse


def test_emergency_stop_allows_only_the_straight_retreat() -> None:
    out = _govern(-0.8, 0.5, [], estop=True)
    assert out.v == -SAFETY.retreat_speed and out.w == 0.0


def test_obstacle_ahead_stops() -> None:
    wall = Box(0.8, 0.0, 0.2, 4.0, 1.0)  # 0.1 m ahead of the front
    out = _gov([wall]).govern(0.5, 0.0, pose=(0.0, 0.0, 0.0), people=[], perception_age=0.0, estop=False)
    assert out.v == 0.0 and "obstacle ahead" in out.interventions


def test_a_sensed_wall_stops_the_robot_whatever_its_localisation_believes() -> None:
    # The map's wall is 0.1 m ahead of where the robot really is; a standard GNSS fix has put the
    # estimate 2.9 m to the side, where the map is clear (navigate_return eval seed 100647).
    wall = Box(10.8, 0.0, 0.2, 4.0, 1.0)
    true_pose, believed = (10.0, 0.0, 0.0), (10.0, 2.9, 0.0)
    gov = _gov([wall])
    blind = gov.govern(0.5, 0.0, pose=believed, people=[], perception_age=0.0, estop=False)
    assert blind.v == 0.5  # the map at the believed pose says nothing is there
    sensed = boxes_in_robot_frame([wall], true_pose, reach=6.0)
    assert len(sensed) == 1 and sensed[0].cx == pytest.approx(0.8) and sensed[0].cy == pytest.approx(0.0)
    out = gov.govern(0.5, 0.0, pose=believed, people=[], perception_age=0.0, estop=False, obstacles=sensed)
    assert out.v == 0.0 and "obstacle ahead" in out.interventions
    far = boxes_in_robot_frame([wall], (0.0, 0.0, 0.0), reach=6.0)
    assert far == ()  # beyond the sensors' reach
    turned = boxes_in_robot_frame([wall], (10.8, -2.0, math.pi / 2), reach=6.0)[0]
    assert (turned.cx, turned.cy) == pytest.approx((2.0, 0.0)) and turned.yaw == pytest.approx(-math.pi / 2)


def test_turning_is_refused_with_a_person_by_the_front_corner() -> None:
    # 5 cm beside the front-left corner (the case): turning left sweeps the corner into her.
    corner = PersonGap(ROBOT.length / 2 - 0.05, ROBOT.width / 2 + 0.05)
    assert turn_closing_rate(corner.x, corner.y, 1.2, ROBOT.length, ROBOT.width) > 0.0
    out = _govern(0.0, 1.2, [corner])
    assert out.w == 0.0 and "gap 0.05 m: no turning beside a person" in out.interventions
    # Within hard_gap the robot does not turn either way: her perceived point may be
    # perception_margin off, so the corner may be on either side of her (fuzz seed 3683).
    away = _govern(0.0, -1.2, [corner])
    assert away.w == 0.0 and "gap 0.05 m: no turning beside a person" in away.interventions
    farther = PersonGap(ROBOT.length / 2 - 0.05, ROBOT.width / 2 + 0.35)  # 0.35 m: beyond hard_gap
    out = _govern(0.0, 1.2, [farther])
    assert out.w == 0.0 and "gap 0.35 m: no turning into a person" in out.interventions
    assert _govern(0.0, -1.2, [farther]).w == pytest.approx(-1.2)  # the corner swings away from her


def test_a_worker_walking_into_the_robots_corner_is_not_swept_by_it() -> None:
    """Fuzz seed 3683: a worker walked into the robot at 1 m/s while it backed off and turned
    towards her perceived point, in front of its face 0.03 m away; her hips were beyond the
    corner, which swept into her. Within hard_gap no turn passes, so backing straight off does."""
    from agribot.fuzz import run_one

    out = _govern(-0.26, -0.64, [PersonGap(0.61, -0.25, followed=True)])
    assert out.w == 0.0 and out.v == pytest.approx(-0.26)
    assert run_one(3683)["violations"] == {}


def test_turning_near_a_person_is_slowed_to_the_near_speed() -> None:
    p = PersonGap(0.3, 1.0)  # 0.65 m beside the robot's left side, level with its front half
    assert turn_closing_rate(p.x, p.y, 1.2, ROBOT.length, ROBOT.width) > SAFETY.near_speed
    out = _govern(0.0, 1.2, [p])  # turning left swings the front-left corner towards her
    assert 0.0 < abs(out.w) < 1.2
    assert turn_closing_rate(p.x, p.y, out.w, ROBOT.length, ROBOT.width) <= SAFETY.near_speed + 1e-6


def test_monitor_flags_the_new_invariants() -> None:
    def check(cmd: SafeCommand, people: tuple[PersonGap, ...] = (), others: int = 0) -> list[str]:
        return InvariantMonitor(SAFETY, ROBOT).check(0.0, Mode.FOLLOW, [], cmd, list(people), 1, False,
                                                     obeyed_from_others=others)  # fmt: skip

    assert check(SafeCommand(math.nan, 0.0, ())) == ["non_finite_command"]
    assert "speed_limit" in check(SafeCommand(2.0, 0.0, ()))
    assert "speed_limit" in check(SafeCommand(0.0, -2.0, ()))
    corner = PersonGap(ROBOT.length / 2 - 0.05, ROBOT.width / 2 + 0.05)
    assert "turning_into_person" in check(SafeCommand(0.0, 1.2, ()), (corner,))
    assert "turning_into_person" in check(SafeCommand(0.0, -1.2, ()), (corner,))  # within hard_gap: no turn
    farther = PersonGap(ROBOT.length / 2 - 0.05, ROBOT.width / 2 + 0.35)
    assert "turning_into_person" not in check(SafeCommand(0.0, -1.2, ()), (farther,))
    assert "obeyed_other_person" in check(SafeCommand(0.0, 0.0, ()), others=1)


def test_a_command_from_her_re_identified_track_is_authorised() -> None:
    from agribot.core.contracts import Decision

    reacquire = Decision(0.0, 12, "reacquire", "", True, "re-identified", Mode.LOCKED, Mode.LOCKED)
    come = Decision(0.0, 12, "follow", "left_hand_come", True, "", Mode.LOCKED, Mode.FOLLOW)
    mon = InvariantMonitor(SAFETY, ROBOT)
    assert mon.check(0.0, Mode.FOLLOW, [reacquire, come], SafeCommand(0.0, 0.0, ()), [], 5, False) == []
    stranger = Decision(0.0, 12, "follow", "left_hand_come", True, "", Mode.LOCKED, Mode.FOLLOW)
    assert "unauthorised_mode_change" in InvariantMonitor(SAFETY, ROBOT).check(
        0.0, Mode.FOLLOW, [stranger], SafeCommand(0.0, 0.0, ()), [], 5, False)


def test_the_near_people_cap_is_a_braking_profile_outside_the_radius() -> None:
    """Inside ``near_radius`` the cap is the near speed; outside it rises as sqrt(cap² + 2 a (gap - r)),
    continuous at the radius (no one-tick cut from full speed to the near speed)."""
    r, cap, a = SAFETY.near_radius, SAFETY.follow_near_speed, ROBOT.max_accel
    assert near_cap(r - 0.2, r, cap, a) == cap
    assert near_cap(r, r, cap, a) == pytest.approx(cap)
    assert near_cap(r + 0.3, r, cap, a) == pytest.approx(math.sqrt(0.25 + 2 * 0.8 * 0.3))  # 0.84 m/s
    # her own speed away from the robot adds to the followed worker's cap; bystanders get none
    def for_(receding: float, followed: bool = True) -> float:
        return near_speed_for(PersonGap(2.0, 0.0, followed=followed, receding=receding), SAFETY, ROBOT.max_speed)

    assert for_(0.3) == pytest.approx(0.8)
    assert for_(-0.4) == cap and for_(math.nan) == cap and for_(math.inf) == cap and for_(5.0) == ROBOT.max_speed
    assert for_(0.5, followed=False) == SAFETY.near_speed


@settings(max_examples=300, deadline=None, derandomize=True)
@given(v=st.floats(-1.0, 1.0), people=people_st)
def test_a_command_within_the_speed_limit_passes_the_people_rules_uncut(v: float, people: list[PersonGap]) -> None:
    """``speed_limit`` is the governor's own people rules: the smoother's command cut to it is not
    cut again (so the governor's noisy cut seldom reaches the ride), and it never exceeds it."""
    gov = _gov()
    limit = gov.speed_limit(v, people)
    assert 0.0 <= limit <= max(ROBOT.max_speed, ROBOT.max_reverse)
    cut = math.copysign(min(abs(v), limit), v)
    out = gov.govern(cut, 0.0, pose=(0.0, 0.0, 0.0), people=people, perception_age=0.0, estop=False)
    if all(math.isfinite(p.x) and math.isfinite(p.y) for p in people):
        assert abs(out.v) == pytest.approx(abs(cut), abs=1e-9) or (limit <= 1e-3 and out.v == 0.0)


def test_driving_beside_a_box_keeps_its_speed_and_driving_at_it_is_braked() -> None:
    """By hand, 0.51 m of clearance, 1.0 m/s: straight at the box the half-second consumes 0.5 m of
    it (share 1) and the speed from which the robot stops 5 cm short is -0.08 + sqrt(0.0064 + 1.6 *
    0.46) = 0.782 m/s; driving along it, a millimetre of heading noise (share 0.002) does not brake
    (eval seed 117103: a cut from 1.0 to 0.78 m/s in one tick, then back, beside a crop row)."""
    from agribot.control.safety import obstacle_braking_speed

    at = obstacle_braking_speed(0.51, 0.01, 1.0, 0.8, 0.1)
    assert at == pytest.approx(-0.08 + math.sqrt(0.0064 + 1.6 * 0.46), abs=1e-6)
    assert obstacle_braking_speed(0.51, 0.509, 1.0, 0.8, 0.1) > ROBOT.max_speed
    assert obstacle_braking_speed(0.51, 0.52, 1.0, 0.8, 0.1) == math.inf  # opening: no limit
    assert obstacle_braking_speed(0.51, 0.40, 0.0, 0.8, 0.1) == pytest.approx(at)  # turning on the spot
    beside = Box(0.0, ROBOT.width / 2.0 + 0.51 + 0.5, 8.0, 1.0, 1.0)  # a wall 0.51 m to the left, along the path
    out = _gov([beside]).govern(1.0, 0.02, pose=(0.0, 0.0, 0.0), people=[], perception_age=0.0, estop=False)
    assert out.v == 1.0 and out.interventions == ()  # turning towards it at 0.02 rad/s
    ahead = Box(ROBOT.length / 2.0 + 0.51 + 0.1, 0.0, 0.2, 4.0, 1.0)  # a wall 0.51 m ahead
    out = _gov([ahead]).govern(0.9, 0.0, pose=(0.0, 0.0, 0.0), people=[], perception_age=0.0, estop=False)
    assert out.v == pytest.approx(at, abs=1e-3) and "obstacle 0.51 m: braking" in out.interventions


def test_the_default_safety_ring_sees_a_bystander_before_his_near_people_cap_falls_below_top_speed() -> None:
    """The 360° ring must reach past the outline gap at which the near-people cap for a bystander
    (seed 002's near_speed inside near_radius, the braking profile outside) falls below the robot's
    top speed: otherwise someone walking into the ring from outside the camera's view cuts the
    robot past its deceleration limit (eval seeds 131669, 132035, 132215, 132629 with a 2.5 m
    ring). Checked for the default robot at every bearing of the ring's edge."""
    robot, safety = Robot(), Safety()
    reach = robot.proximity_range
    for deg in range(0, 181, 5):
        a = math.radians(deg)
        x, y = reach * math.cos(a), reach * math.sin(a)
        gap = outline_distance(x, y, robot.length, robot.width)
        cap = near_cap(gap, safety.near_radius, safety.near_speed, profile_decel(PersonGap(x, y), robot.max_accel))
        assert cap >= robot.max_speed, f"at {deg}°: cap {cap:.2f} m/s below the top speed {robot.max_speed} m/s"


def test_the_planned_braking_envelope_allows_for_her_own_approach() -> None:
    """v tau + v² / (2 a) + u (tau + v / a) <= room (eval seeds 137202, 137850: she stepped in to
    load while the robot docked); hand-computed at a = 0.8 m/s², tau = 0.1 s, room 0.2 m. Only the
    plan (the smoother's ceiling) allows for it: the governor's own cut is unchanged."""
    gov = _gov()

    def her(room: float, u: float) -> PersonGap:
        return PersonGap(ROBOT.length / 2 + SAFETY.loading_gap + room, 0.0, loading_approach=True,
                         followed=True, approach=u)  # fmt: skip

    assert gov.speed_limit(1.0, [her(0.2, 0.0)]) == pytest.approx(-0.08 + math.sqrt(0.0064 + 0.32))  # 0.491
    # b = 0.1 + 0.3 / 0.8 = 0.475; v = 0.8 (-b + sqrt(b² + 2 (0.2 - 0.03) / 0.8)) = 0.2653
    v = gov.speed_limit(1.0, [her(0.2, 0.3)])
    assert v == pytest.approx(0.8 * (-0.475 + math.sqrt(0.475**2 + 2 * 0.17 / 0.8)))
    assert v * 0.1 + v * v / 1.6 + 0.3 * (0.1 + v / 0.8) == pytest.approx(0.2)
    # she closes the room within the latency: brake at the limit (a positive ceiling), not a stop in a tick
    assert gov.speed_limit(1.0, [her(0.02, 0.3)]) == BRAKE_HARD
    assert gov.speed_limit(1.0, [her(0.0, 0.3)]) == 0.0  # no room at all: stop
    for u in (-0.5, math.nan, math.inf):  # walking away, or no finite speed: as if she stood
        assert gov.speed_limit(1.0, [her(0.2, u)]) == pytest.approx(0.4913, abs=1e-4)
    out = gov.govern(0.45, 0.0, pose=(0.0, 0.0, 0.0), people=[her(0.2, 0.3)], perception_age=0.0, estop=False)
    assert out.v == 0.45 and out.interventions == ()


def test_a_tracks_radial_speed_is_an_approach_only_beyond_its_noise() -> None:
    """``person_gaps``: her speed towards the robot less ``APPROACH_NOISE`` (0.1 m/s), never
    negative; walking away or a non-finite speed is none."""
    def approach(radial: float) -> float:
        return person_gaps([Person(1, 1.2, 0.0, True, radial)], [], Mode.FOLLOW, 1, "loading")[0].approach

    assert approach(-0.05) == 0.0 and approach(-APPROACH_NOISE) == 0.0
    assert approach(-0.3) == pytest.approx(0.3 - APPROACH_NOISE)
    assert approach(0.4) == 0.0 and approach(math.nan) == 0.0
