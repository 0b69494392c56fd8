"""Following in the loop: the velocity smoother, no backing away from a working worker, the held
near goal, and the intent/ride figures that score them (hand-computed values)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from agribot.control.follow import RETREAT_DWELL, FollowController
from agribot.control.smoother import VelocitySmoother
from agribot.core.contracts import CommandEvent, Person, Snapshot
from agribot.mission import Following, Robot, Smoothing
from behaviours.keys import tree_namespace
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, snapshot_writer, tree_reader

ROBOT = Robot()


def test_smoother_respects_acceleration_and_jerk_and_lands_on_the_target() -> None:
    sm = VelocitySmoother(Smoothing(max_jerk=4.0), ROBOT)
    vs, accs = [], []
    for _ in range(40):
        v, _ = sm.smooth(1.0, 0.0, 0.1)
        accs.append((v - sm.v) / 0.1)
        sm.sent(v, 0.0)
        vs.append(v)
    assert vs[-1] == pytest.approx(1.0)
    assert max(accs) <= ROBOT.max_accel + 1e-9
    assert max(abs(b - a) for a, b in itertools.pairwise(accs)) <= 4.0 * 0.1 + 1e-9  # jerk * dt
    assert all(b >= a for a, b in itertools.pairwise(vs))  # no overshoot, no oscillation


def test_smoother_deadband_and_governor_feedback() -> None:
    sm = VelocitySmoother(Smoothing(deadband=0.02), ROBOT)
    assert sm.smooth(0.015, 0.0, 0.1) == (0.0, 0.0)
    sm.sent(0.5, 0.0)
    sm.sent(0.0, 0.0)  # the governor stopped the robot: the smoother continues from 0
    v, _ = sm.smooth(0.5, 0.0, 0.1)
    assert 0.0 <= v <= ROBOT.max_accel * 0.1 + 1e-9


def test_smoother_passes_what_it_cannot_smooth_to_the_governor() -> None:
    v, w = VelocitySmoother(Smoothing(), ROBOT).smooth(math.nan, 0.0, 0.1)
    assert math.isnan(v) and w == 0.0


def test_follow_controller_never_backs_away_from_a_worker_outside_the_stand_off() -> None:
    ctl = FollowController(Following(), 1.0, 0.3, 1.2)
    v, _, eta = ctl.command(1.3, 0.0, 2.0, 0.1)  # far goal, she is at 1.3 m: too close, but outside 1.0 m
    assert eta < 0 and v == 0.0
    ctl.reset()
    v, _, _ = ctl.command(0.8, 0.0, 1.0, 0.1)  # she stepped inside the near stand-off: give her room
    assert v < 0.0
    ctl.reset()
    ctl.command(1.3, 0.0, 0.85, 0.1)  # near goal while she loads ...
    v, _, _ = ctl.command(1.3, 0.0, 2.0, 0.1, may_reverse=True)  # ... surely back at work: back off to far
    assert v < 0.0
    ctl.reset()  # her track lost (crouched behind the row) and found again: its first goal never backs off
    vs = [ctl.command(1.3, 0.0, 2.0, 0.1, may_reverse=True)[0] for _ in range(3 * round(RETREAT_DWELL / 0.1))]
    assert min(vs) >= 0.0
    ctl.command(1.3, 0.0, 0.85, 0.1)  # until the goal changes (she loads, then picks again)
    assert ctl.command(1.3, 0.0, 2.0, 0.1, may_reverse=True)[0] < 0.0
    ctl.reset()
    ctl.command(1.8, 0.0, 0.85, 0.1)
    # waiting at the far goal, her target point jumps closer for a moment (she turns to load): no back-off
    vs = [ctl.command(x, 0.0, 2.0, 0.1, may_reverse=True)[0] for x in [1.8] * 5 + [1.6] * 5 + [1.8] * 5]
    assert min(vs) >= 0.0
    # ... held for RETREAT_DWELL it is a back-off
    vs = [ctl.command(1.6, 0.0, 2.0, 0.1, may_reverse=True)[0] for _ in range(round(RETREAT_DWELL / 0.1))]
    assert max(vs[:-1]) >= 0.0 and vs[-1] < 0.0
    ctl.reset()
    v, _, _ = ctl.command(1.9, 0.0, 2.0, 0.1, may_reverse=True)  # noise around the goal never reverses
    assert v == 0.0


class _Follow:
    """A tree in follow mode; ``tick`` sets her distance and the recognised activity."""

    def __init__(self) -> None:
        ns = tree_namespace()
        self.tree, self.w, self.r = create_tree(TreeConfig(namespace=ns)), snapshot_writer(ns), tree_reader(ns)
        self.t = 0.0
        for cmd in ("lock", "follow"):
            self.tick(3.0, None, cmd)

    def tick(self, d: float, activity: str | None, cmd: str | None = None, radial: float = 0.0) -> float:
        cmds = (CommandEvent(1, "g", cmd, self.t, 0.95),) if cmd else ()
        self.w.snapshot = Snapshot(t=self.t, pose=(0.0, 0.0, 0.0), commands=cmds, known_tracks=frozenset({1}),
                                   people=(Person(1, d, 0.0, True, radial),), locked_activity=activity)  # fmt: skip
        self.tree.tick()
        self.t = round(self.t + 0.1, 6)
        return self.r.goal.d_goal


def test_near_goal_is_held_at_the_stand_off_until_she_turns_back_or_walks_away() -> None:
    f = _Follow()
    assert f.tick(2.0, "loading") == pytest.approx(2.0)  # no harvest before it: not seed 000's cycle
    for _ in range(11):
        assert f.tick(2.0, "harvest_crouch") == pytest.approx(2.0)
    assert f.tick(1.5, "loading") == pytest.approx(1.0)
    for _ in range(30):  # at the stand-off the recogniser loses her hands: "standing", or nothing
        assert f.tick(1.05, "standing") == pytest.approx(1.0)
        assert f.tick(1.05, None) == pytest.approx(1.0)
    for _ in range(9):  # a short harvest flicker does not release it
        assert f.tick(1.05, "harvest_standing") == pytest.approx(1.0)
    assert f.tick(1.05, "standing") == pytest.approx(1.0)
    for _ in range(11):
        d_goal = f.tick(1.05, "harvest_standing")
    assert d_goal == pytest.approx(2.0)  # she turned back to the crop for 1 s
    f.tick(1.5, "loading")
    assert f.tick(1.2, "standing", radial=0.5) == pytest.approx(2.0)  # she walks away


def test_walking_on_after_picking_cancels_the_harvest_evidence() -> None:
    """A worker who picked, then walked on to a new spot and stands: a transition/loading label
    there is not seed 000's harvest -> transition -> load (issue 14's standing worker read as
    loading); a short walking flicker while she picks does not cancel it."""
    f = _Follow()
    for _ in range(11):
        f.tick(2.0, "harvest_crouch")
    for _ in range(5):  # half a second of "walking": a flicker
        f.tick(2.0, "walking")
    assert f.tick(2.0, "transition") == pytest.approx(1.0)
    f = _Follow()
    for _ in range(11):
        f.tick(2.0, "harvest_crouch")
    for _ in range(11):  # she walked on for a second
        f.tick(2.0, "walking")
    assert f.tick(2.0, "standing") == pytest.approx(2.0)
    assert f.tick(2.0, "transition") == pytest.approx(2.0)
    assert f.tick(2.0, "loading") == pytest.approx(2.0)
    for _ in range(11):  # picking again at the new spot: the cycle starts over
        f.tick(2.0, "harvest_standing")
    assert f.tick(2.0, "transition") == pytest.approx(1.0)
    f = _Follow()
    for _ in range(11):
        f.tick(2.0, "harvest_crouch")
    for _ in range(11):  # the recogniser read her walk on as "standing"; her track walked at 0.5 m/s
        f.tick(2.0, "standing", radial=0.5)
    assert f.tick(2.0, "transition") == pytest.approx(2.0)


def _reversals(vs: list[float], dt: float = 0.1) -> int:
    acc = [(b - a) / dt for a, b in itertools.pairwise(vs)]
    signs = [math.copysign(1.0, a) for a in acc if abs(a) > 0.05]
    return sum(1 for a, b in itertools.pairwise(signs) if a != b)


def test_smoother_holds_a_steady_speed_through_noise_in_the_wanted_one() -> None:
    """Following a walking worker: Eq 16's output is her speed plus a few cm/s of noise every tick.
    The smoothed command does not surge and ease with it (issue 14: <= 0.5 reversals per second),
    and a real change (a stop, a large speed-up) still passes at once."""
    rng = np.random.default_rng(3)
    sm = VelocitySmoother(Smoothing(), ROBOT)
    vs = []
    for k in range(300):  # 30 s
        wanted = min(0.08 * k, 0.7) + rng.normal(0.0, 0.03)
        v, _ = sm.smooth(wanted, 0.0, 0.1)
        sm.sent(v, 0.0)
        vs.append(v)
    assert abs(vs[-1] - 0.7) < 0.06
    assert _reversals(vs) / 30.0 <= 0.5
    raw = [min(0.08 * k, 0.7) + rng.normal(0.0, 0.03) for k in range(300)]
    assert _reversals(raw) / 30.0 > 3.0  # the noise itself would reverse every other tick
    for _ in range(3):
        v, _ = sm.smooth(0.0, 0.0, 0.1)  # a stop: decelerates from the first tick
        sm.sent(v, 0.0)
    assert v == pytest.approx(0.7 - 3 * ROBOT.max_accel * 0.1, abs=0.1) and v < 0.7 - 0.1


def test_smoother_ceiling_cuts_the_wanted_speed_before_smoothing() -> None:
    sm = VelocitySmoother(Smoothing(), ROBOT)
    for _ in range(40):
        v, _ = sm.smooth(1.0, 0.0, 0.1, ceiling=0.5)
        sm.sent(v, 0.0)
    assert v == pytest.approx(0.5)
    v, _ = sm.smooth(-1.0, 0.0, 0.1, ceiling=0.2)  # the ceiling bounds |v| in either direction
    assert -0.2 - 1e-9 <= v <= 0.5


def test_the_reversing_ceiling_does_not_cut_a_robot_still_driving_forward() -> None:
    """She stops dead closer than the goal: the controller wants to back off (-0.3 m/s, the
    reversing limit) while the robot still drives forward at 0.64 m/s. The ceiling for reversing
    (0.3 m/s) is not the forward one (1 m/s): the robot brakes on its ramp within the limit, not
    cut to 0.3 m/s in one tick (issue 14: a step of 3.4 m/s² on a tuning seed)."""
    sm = VelocitySmoother(Smoothing(), ROBOT)
    sm.v = sm.target = sm.wanted = 0.64
    v, dt = 0.64, 0.1
    for _ in range(15):
        cmd, _ = sm.smooth(-0.3, 0.0, dt, ceiling=1.0, reverse_ceiling=0.3)
        sm.sent(cmd, 0.0)
        assert abs(cmd - v) / dt <= ROBOT.max_accel + 1e-9
        v = cmd
    assert v < 0.0  # ... and it does back off in the end, within the reversing ceiling
    assert v >= -0.3 - 1e-9


def test_intent_figures_by_hand() -> None:
    from agribot.mission import parse_mission
    from agribot.report.intent import goal_figures, ride_figures
    from agribot.runtime import MissionRunner

    text = ("name: x\nduration: 0.5\nrecognisers: {gesture: oracle, activity: oracle}\n"
            "perception: {leg_prediction: false}\nworkers: [{id: ana, pose: [3, 0, 0]}]\n")
    runner = MissionRunner(parse_mission(text))
    rec = runner.run()
    s = rec.series
    n = 30
    s.t = np.arange(n) * 0.1
    s.mode = ["follow"] * n
    s.locked_worker = ["ana"] * n
    s.activity_true = ["harvest_crouch"] * 10 + ["loading"] * 20  # loading from 1.0 s: judged from 2.0 s
    s.d_goal = np.r_[np.full(10, 2.0), np.full(15, 1.0), np.full(5, 2.0)]  # near lost for the last 5
    s.distance = np.r_[np.full(10, 2.0), np.full(20, 1.1)]
    s.v = np.r_[np.zeros(25), np.full(5, -0.3)]  # backing away for the last 5 ticks
    s.workers = {"ana": [(3.0, 0.0)] * n}  # she stands still
    g = goal_figures(rec)
    assert g["near_goal_loading"] == {"share": 5 / 10, "n": 10}  # ticks 20..29: 20-24 near, 25-29 far
    assert g["away_from_still"] == {"ticks": 5, "of": 30, "loading": 5, "harvest": 0}
    assert g["standoff_error_m"]["loading"]["median"] == pytest.approx(0.1)
    s.governed = [""] * 25 + ["target lost"] + [""] * 4
    ride = ride_figures(rec)
    assert ride["accel_reversals_per_s"] == pytest.approx(0.0)  # one deceleration step only
    assert ride["max_accel"] == pytest.approx(3.0)
    assert ride["accel_steps"] == 1 and ride["accel_steps_by"] == {"target lost": 1}  # the step at tick 25


def test_a_cut_never_makes_the_ramp_reverse() -> None:
    """The ceiling cuts 0.1 m/s to 0 in one tick (she is at the loading stand-off); the next
    tick the controller wants +0.04 again. The ramp's memory of the cut's slope must not carry
    the command through zero: the robot never backs away from the worker it was only slowing
    for (issue 14: 3 reversing ticks at the stand-off on an evaluation seed)."""
    sm = VelocitySmoother(Smoothing(), ROBOT)
    for _ in range(20):
        v, _ = sm.smooth(0.1, 0.0, 0.1)
        sm.sent(v, 0.0)
    v, _ = sm.smooth(0.1, 0.0, 0.1, ceiling=0.0)
    assert v == 0.0
    sm.sent(v, 0.0)
    for _ in range(10):
        v, _ = sm.smooth(0.04, 0.0, 0.1, ceiling=0.5)
        sm.sent(v, 0.0)
        assert v >= 0.0


def test_a_bystander_walking_towards_the_robot_is_braked_for_within_the_limit() -> None:
    """A bystander 4 m ahead walks towards the robot at 0.2 m/s (no faster than the near-people
    speed) while it follows at 1 m/s: the governor's ceiling (near-people cap) falls as the gap
    closes from both sides. The smoothed, governed command slows within the acceleration limit
    all the way into the near radius and on inside it."""
    from agribot.control.safety import PersonGap, SafetyGovernor
    from agribot.core.world import Occluders
    from agribot.mission import Safety

    gov = SafetyGovernor(Safety(), ROBOT, Occluders([]))
    sm = VelocitySmoother(Smoothing(), ROBOT)
    v, x, dt = 1.0, 4.0 + ROBOT.length / 2.0, 0.1
    sm.v, sm.target, sm.wanted = v, v, v
    steps = []
    inside = 0
    while inside < 10:
        inside += x - ROBOT.length / 2.0 < Safety().near_radius
        people = [PersonGap(x, 0.0)]
        cmd, _ = sm.smooth(1.0, 0.0, dt, ceiling=gov.speed_limit(1.0, people))
        out = gov.govern(cmd, 0.0, pose=(0.0, 0.0, 0.0), people=people, perception_age=0.0, estop=False)
        sm.sent(out.v, 0.0)
        steps.append(abs(out.v - v) / dt)
        v = out.v
        x -= (v + 0.2) * dt
    assert v <= Safety().near_speed + 1e-9  # inside the radius at most the near-people speed
    assert max(steps) <= ROBOT.max_accel + 0.01


def _ride(v: float, x: float, ticks: int, seen: Callable[[int, float], list[Any]], gap_margin: float = 0.0,
          dock_noise: float = 0.0) -> tuple[float, float]:
    """The robot wants ``v`` [m/s] towards the people ``seen(tick, x)`` perceives (robot frame; ``x``
    [m] the true distance ahead, shrinking as it drives) for ``ticks`` ticks: the stack's plan
    (decel share, jerk, ``gap_margin``, ``dock_noise``) is the smoother's ceiling and the governor
    governs. Returns the largest speed step [m/s²] and the final ``x``."""
    from agribot.control.safety import SafetyGovernor
    from agribot.core.world import Occluders
    from agribot.mission import Safety

    gov, cfg = SafetyGovernor(Safety(), ROBOT, Occluders([])), Smoothing()
    sm = VelocitySmoother(cfg, ROBOT)
    wanted, dt = v, 0.1
    sm.v = sm.target = sm.wanted = v
    worst = 0.0
    for k in range(ticks):
        people = seen(k, x)
        ceiling = gov.speed_limit(1.0, people, cfg.plan_decel_share, cfg.max_jerk, gap_margin, dock_noise)
        cmd, _ = sm.smooth(wanted, 0.0, dt, ceiling=ceiling)
        out = gov.govern(cmd, 0.0, pose=(0.0, 0.0, 0.0), people=people, perception_age=0.0, estop=False)
        sm.sent(out.v, 0.0)
        worst = max(worst, abs(out.v - v) / dt)
        v = out.v
        x -= v * dt
    return worst, x


def _pass_a_bystander(margin: float, jump_every: int = 7, jump: float = 0.08) -> float:
    """The robot follows at 0.5 m/s past a bystander standing 1 m aside, 3.5 m ahead; every
    ``jump_every`` ticks his perceived position jumps ``jump`` (8 cm) nearer for a tick (range noise while he
    waves, the e-stop family's missions). The stack's plan (decel share, jerk, gap ``margin``) is the
    smoother's ceiling and the governor governs. Returns the largest speed step [m/s²]."""
    from agribot.control.safety import PersonGap

    def seen(k: int, x: float) -> list[Any]:
        return [PersonGap(x - (jump if k % jump_every == 0 else 0.0), -1.0)]

    return _ride(0.5, 3.5, 60, seen, gap_margin=margin)[0]


def test_a_plan_margin_brakes_for_a_jumping_gap_within_the_limit() -> None:
    """With ``plan_gap_margin`` (0.05 m by default, or 0.1 m) the smoother brakes for the near-people
    cap at its limit although the perceived gap jumps 7-8 cm; planned on the perceived gap alone, the
    governor's cap (at the full deceleration) cuts such a jump past the limit."""
    for jump in (0.07, 0.08):
        assert _pass_a_bystander(Smoothing().plan_gap_margin, jump=jump) <= ROBOT.max_accel + 0.01
        assert _pass_a_bystander(0.1, jump=jump) <= ROBOT.max_accel + 0.01
        assert _pass_a_bystander(0.0, jump=jump) > ROBOT.max_accel + 0.01


def test_the_plan_margin_moves_the_near_cap_but_not_the_braking_envelope() -> None:
    """By hand: a bystander 0.3 m outside the near radius (1.5 m): cap sqrt(0.2² + 2·0.4·0.3) = 0.529
    m/s; planned 0.1 m nearer sqrt(0.2² + 2·0.4·0.2) = 0.447. The loading stand-off's braking envelope
    for the followed worker is the same with and without the margin."""
    from agribot.control.safety import PersonGap, SafetyGovernor
    from agribot.core.world import Occluders
    from agribot.mission import Safety

    gov, half = SafetyGovernor(Safety(), ROBOT, Occluders([])), ROBOT.length / 2.0
    him = [PersonGap(half + 1.8, 0.0)]
    assert gov.speed_limit(1.0, him) == pytest.approx(math.sqrt(0.04 + 0.8 * 0.3), abs=1e-6)
    assert gov.speed_limit(1.0, him, gap_margin=0.1) == pytest.approx(math.sqrt(0.04 + 0.8 * 0.2), abs=1e-6)
    her = [PersonGap(0.09 + half + Safety().loading_gap, 0.0, loading_approach=True, followed=True)]
    assert gov.speed_limit(1.0, her, 0.9, 4.0, 0.1) == gov.speed_limit(1.0, her, 0.9, 4.0)
    assert gov.speed_limit(1.0, him, gap_margin=math.nan) == 0.0  # a non-finite plan is refused


def test_a_stop_ceiling_is_followed_at_once_and_a_falling_one_at_the_limit() -> None:
    """A ceiling of zero stops the smoothed command in one tick; a positive ceiling that falls from
    above 0.5 to 0.2 m/s in one tick is followed at the deceleration limit (0.08 m/s per tick)."""
    for ceiling, expected in ((0.0, 0.0), (0.2, 0.5 - ROBOT.max_accel * 0.1)):
        sm = VelocitySmoother(Smoothing(), ROBOT)
        sm.v = sm.target = sm.wanted = 0.5
        v, _ = sm.smooth(0.5, 0.0, 0.1, ceiling=1.0)
        sm.sent(v, 0.0)
        v, _ = sm.smooth(0.5, 0.0, 0.1, ceiling=ceiling)
        assert v == pytest.approx(expected, abs=1e-9)


def test_receding_allowance_rises_at_once_and_falls_at_the_deceleration_limit() -> None:
    """The near cap's allowance for the followed worker's own speed: she walks on at 0.7 m/s, then
    stops dead; the allowance comes down at 0.8 m/s² (the robot can follow that), never below her
    speed now, and is gone when nobody is followed or her speed is not a number."""
    from agribot.stack.glue import RecedingAllowance

    a = RecedingAllowance(decel=0.8)
    assert a.update(0.7, 0.1) == pytest.approx(0.7)
    assert a.update(0.0, 0.1) == pytest.approx(0.62)
    assert a.update(-0.3, 0.1) == pytest.approx(0.54)  # walking towards the robot allows nothing more
    assert a.update(0.6, 0.1) == pytest.approx(0.6)
    assert a.update(None, 0.1) == 0.0
    a.update(0.5, 0.1)
    assert a.update(math.nan, 0.1) == 0.0


def test_the_loading_approach_is_planned_within_the_limit() -> None:
    """She stands still, loading, 0.15 m beyond the loading gap; the robot drives 0.35 m/s towards her.
    On the plan the stack hands the smoother (``plan_decel_share`` of the deceleration, the jerk
    ramp's build-up allowed) every step stays within the limit and the robot still closes to the
    loading gap (issue 14: on the governor's own envelope, jerk-free at the full limit, a ramp
    10 cm from the stand-off was cut past the limit on evaluation seeds)."""
    from agribot.control.safety import PersonGap, SafetyGovernor
    from agribot.core.world import Occluders
    from agribot.mission import Safety

    for dock in (0.0, Smoothing().plan_dock_noise):  # without and with the stack's docking shift
        worst, gap = _loading_approach(0.15, 60, jitter=0.0, dock_noise=dock, seed=0)
        assert worst <= ROBOT.max_accel + 0.01
        assert Safety().loading_gap - 0.01 <= gap <= Safety().loading_gap + 0.06
    # the plan by hand, 0.09 m of room: a = 0.9 * 0.8 = 0.72, tau = 0.1 + 0.72 / (2 * 4) = 0.19 s,
    # v = -a tau + sqrt((a tau)^2 + 2 a room) = 0.248 m/s (the governor's own envelope: 0.307)
    gov = SafetyGovernor(Safety(), ROBOT, Occluders([]))
    her = [PersonGap(0.09 + ROBOT.length / 2.0 + Safety().loading_gap, 0.0, loading_approach=True, followed=True)]
    assert gov.speed_limit(1.0, her, 0.9, 4.0) == pytest.approx(0.2483, abs=1e-3)
    assert gov.speed_limit(1.0, her) == pytest.approx(-0.08 + math.sqrt(0.08**2 + 2 * 0.8 * 0.09), abs=1e-6)


def test_the_ride_figures_can_name_the_ceiling_behind_a_step() -> None:
    """The smoother flags a tick whose command the ceiling cut below its ramp, and the governor
    names the rule that set that ceiling: the near-people cap for someone inside the near
    radius, the braking envelope for the loading approach, nothing for an empty road."""
    from agribot.control.safety import PersonGap, SafetyGovernor
    from agribot.core.world import Occluders
    from agribot.mission import Safety

    gov = SafetyGovernor(Safety(), ROBOT, Occluders([]))
    front = ROBOT.length / 2.0
    assert gov.limiting(1.0, [])[1] == ""
    assert gov.limiting(1.0, [PersonGap(front + 1.0, 0.0)]) == (pytest.approx(Safety().near_speed), "near-people cap")
    her = [PersonGap(front + Safety().loading_gap + 0.05, 0.0, loading_approach=True, followed=True, receding=0.0)]
    assert gov.limiting(1.0, her)[1] == "braking envelope"
    assert gov.limiting(math.nan, her) == (0.0, "refused")
    sm = VelocitySmoother(Smoothing(), ROBOT)
    sm.v = sm.target = sm.wanted = 0.6
    sm.smooth(0.6, 0.0, 0.1, ceiling=0.6)
    assert not sm.cut
    sm.smooth(0.6, 0.0, 0.1, ceiling=0.2)  # someone first seen inside the radius: the cap holds at once
    assert sm.cut



def _loading_approach(room: float, ticks: int, jitter: float, dock_noise: float, seed: int) -> tuple[float, float]:
    """She stands still, loading, ``room`` [m] beyond the loading gap; the robot drives 0.35 m/s
    towards her (:func:`_ride`, ``dock_noise`` [m] the plan's docking shift), her perceived
    position jittering by up to ±``jitter`` [m] a tick. Returns the worst speed step [m/s²] and
    her true final gap [m] after ``ticks`` ticks."""
    from agribot.control.safety import PersonGap
    from agribot.mission import Safety

    rng = np.random.default_rng(seed)

    def seen(k: int, x: float) -> list[Any]:
        return [PersonGap(x + rng.uniform(-jitter, jitter), 0.0, loading_approach=True, followed=True)]

    worst, x = _ride(0.35, room + ROBOT.length / 2.0 + Safety().loading_gap, ticks, seen, dock_noise=dock_noise)
    return worst, x - ROBOT.length / 2.0


def _noisy_loading_approach(dock_noise: float, seed: int) -> tuple[float, float]:
    """:func:`_loading_approach` from 0.3 m of room with ±2 cm of jitter (a jump of up to 4 cm)."""
    return _loading_approach(0.3, 80, jitter=0.02, dock_noise=dock_noise, seed=seed)


def test_a_noisy_stand_off_is_reached_at_a_creep_not_stopped_from_a_drive() -> None:
    """Behaviour eval seeds 122130, 122190: the braking envelope rises at 1/tick from zero room, so
    a perceived gap jumping by a few centimetres at the loading stand-off cut 0.1 m/s to a stop in
    one tick. With ``plan_dock_noise`` (the envelope at most one tick of braking above itself that
    much nearer) no jitter of up to that much cuts past the limit, and she is still reached."""
    from agribot.mission import Safety

    noise = Smoothing().plan_dock_noise
    assert noise == pytest.approx(0.04)
    plain = [_noisy_loading_approach(0.0, seed)[0] for seed in range(20)]
    assert max(plain) > ROBOT.max_accel + 0.01  # without the shift some jitter cuts a drive
    for seed in range(20):
        worst, gap = _noisy_loading_approach(noise, seed)
        assert worst <= ROBOT.max_accel + 0.01, seed
        assert Safety().loading_gap - 0.03 <= gap <= Safety().loading_gap + 0.06, seed
    # by hand: one tick of braking (0.8 * 0.1) above the plan 0.04 m nearer, and nothing below it
    from agribot.control.safety import PersonGap, SafetyGovernor
    from agribot.core.world import Occluders

    gov = SafetyGovernor(Safety(), ROBOT, Occluders([]))
    her = [PersonGap(0.09 + ROBOT.length / 2.0 + Safety().loading_gap, 0.0, loading_approach=True, followed=True)]
    a, tau = 0.72, 0.19
    shifted = 0.08 + (-a * tau + math.sqrt((a * tau) ** 2 + 2 * a * 0.05))
    assert gov.speed_limit(1.0, her, 0.9, 4.0, 0.0, noise) == pytest.approx(min(0.2483, shifted), abs=1e-3)
    near = [PersonGap(0.02 + ROBOT.length / 2.0 + Safety().loading_gap, 0.0, loading_approach=True, followed=True)]
    assert gov.speed_limit(1.0, near, 0.9, 4.0, 0.0, noise) <= 0.08 + 1e-9
    assert gov.speed_limit(1.0, her, 0.9, 4.0, 0.0, math.nan) == 0.0  # a non-finite plan is refused
