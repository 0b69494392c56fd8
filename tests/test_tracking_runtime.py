"""The runtime with leg prediction: the robot follows through short occlusion and stops when the
predictor cannot bridge a long one (seed 001 Eq 1-2 wired through PersonTracker)."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest

from agribot.mission import parse_mission
from agribot.runtime import MissionRunner

# ana walks into tall weeds that hide her hips and knees (not her upper body) and stays there.
WEEDS = """name: weeds
duration: 24
seed: 2
world:
  size: [20, 8]
  occlusion_zones:
    - {center: [9.0, 3.5], size: [6.0, 3.0], height: 1.1}
robot:
  pose: [1.0, 3.5, 0.0]
perception: {following_point: hips_knees, leg_prediction: true}
workers:
  - id: ana
    pose: [4.0, 3.5, 3.14159]
    script:
      - {at: 1, gesture: left_hand_wave}
      - {gesture: left_hand_come}
      - {turn: 0}
      - {walk_to: [8.5, 3.5], speed: 0.5}
      - {stand: 20}
recognisers: {gesture: oracle, activity: oracle}
"""


def test_long_lower_body_occlusion_loses_the_target_and_the_robot_stops() -> None:
    runner = MissionRunner(parse_mission(WEEDS))
    assert runner.tracker.fuser_factory is not None
    lost_at, goals_after, speeds_after = None, [], []
    for _ in range(round(24 / 0.1)):
        t = runner.sim.t
        safe = runner.tick()
        locked = runner.reader.locked_id
        if lost_at is not None and t > lost_at + 2.0:
            goals_after.append(runner.reader.goal.kind)
            speeds_after.append(abs(safe.v))
        if locked is None or runner.reader.mode.value != "follow":
            continue
        tr = runner.tracker.tracks.get(locked)
        ok = runner.tracker.target_ok(locked, t)
        if tr is not None and tr.fused is not None and tr.fused.status == "bridged":
            assert ok and tr.fused.point is not None and np.isfinite(tr.fused.point).all()
        if not ok and lost_at is None and t > 8.0:  # walking into the weeds, not the start-up
            lost_at = t
    assert lost_at is not None, "the predictor bridged a 10 s occlusion: it invented a point"
    assert goals_after and "follow" not in goals_after
    assert max(speeds_after) < 0.05  # stopped


def _speeds_round(mission: str, plan: bool, event: Callable[[MissionRunner, int, float], bool],
                  duration: float = 24.0) -> tuple[list[float], int]:  # fmt: skip
    """Governed speeds [m/s] of ``mission`` with ``plan_target_loss`` set to ``plan``, and the first
    tick after 8 s on which ``event(runner, locked, t)`` holds for the locked worker."""
    runner = MissionRunner(parse_mission(mission + f"smoothing: {{plan_target_loss: {str(plan).lower()}}}\n"))
    speeds, at = [], None
    for k in range(round(duration / 0.1)):
        t = runner.sim.t
        speeds.append(runner.tick().v)
        locked = runner.reader.locked_id
        if at is None and t > 8.0 and locked is not None and event(runner, locked, t):
            at = k
    assert at is not None
    return speeds, at


def _speeds_round_the_loss(plan: bool) -> tuple[list[float], int]:
    """Governed speeds [m/s] of WEEDS and the tick on which the target was first lost."""
    return _speeds_round(WEEDS, plan, lambda runner, locked, t: not runner.tracker.target_ok(locked, t))


def test_the_robot_slows_while_her_point_is_bridged_and_stops_on_the_loss_within_the_limit() -> None:
    limit = 0.1 * parse_mission(WEEDS).robot.max_accel + 1e-6  # [m/s] per tick
    planned, k = _speeds_round_the_loss(plan=True)
    assert abs(planned[k - 1]) <= limit and planned[k] == 0.0  # no step: it had braked in time
    unplanned, k = _speeds_round_the_loss(plan=False)
    assert abs(unplanned[k - 1]) > limit and unplanned[k] == 0.0  # without the plan: a step to a stop


def test_the_coasting_ceiling_brakes_to_a_stand_by_the_tick_of_the_loss() -> None:
    """Her target is lost on the first tick after ``left`` runs out; braking one tick of
    ``decel·dt`` at a time from the ceiling stands the robot on that tick, also when ``left`` falls
    between ticks (behaviour eval seed 122100: the old decel·(left + dt) left 0.139 m/s at 0.074 s,
    cut to 0 on the loss)."""
    import math

    from agribot.control.smoother import coast_ceiling

    assert coast_ceiling(0.074, 0.1, 0.8) == pytest.approx(0.08)  # one fresh tick left: this one
    assert coast_ceiling(0.3, 0.1, 0.8) == pytest.approx(0.32)  # fresh 0.1, 0.2, 0.3 s on: 4 steps
    assert coast_ceiling(0.0, 0.1, 0.8) == pytest.approx(0.08)
    assert coast_ceiling(math.inf, 0.1, 0.8) == math.inf
    assert coast_ceiling(-0.1, 0.1, 0.8) == 0.0
    for left in np.linspace(0.0, 1.0, 101) + 0.0037:
        v, t = coast_ceiling(left, 0.1, 0.8), 0.0  # driving at the ceiling
        while left - (t + 0.1) >= -1e-9:  # the next tick is still fresh: brake one step to it
            t += 0.1
            v = max(v - 0.08, 0.0)
            assert v <= coast_ceiling(left - t, 0.1, 0.8) + 1e-9, left  # the ramp keeps under the ceiling
        assert v <= 0.08 + 1e-9, left  # the last fresh tick: the stop on the loss is one step



# ana walks on behind a hedge that hides all of her: undetected, she leaves the people in view
# (SEEN_RECENTLY) before the fuser's bridge runs out.
HEDGE = WEEDS.replace("height: 1.1", "height: 2.5")


def _speeds_round_leaving(plan: bool) -> tuple[list[float], int]:
    """Governed speeds [m/s] of HEDGE and the tick on which ana left the people in view."""
    from agribot.stack.glue import SEEN_RECENTLY

    def gone(runner: MissionRunner, locked: int, t: float) -> bool:
        tr = runner.tracker.tracks.get(locked)
        return tr is not None and t - tr.last_seen > SEEN_RECENTLY

    return _speeds_round(HEDGE, plan, gone, duration=14.0)


def test_the_robot_brakes_within_the_limit_as_she_leaves_the_people_in_view() -> None:
    """Behaviour eval seed 134544: undetected, the followed worker leaves the people in view 0.5 s
    after her last detection while her bridged point is still 0.5 s from lost; her gap then becomes
    a bystander's (a lower near-people cap, no loading approach). The plan brakes to that by the
    tick she leaves; without it the ceiling fell past the acceleration limit in one tick."""
    limit = 0.1 * parse_mission(HEDGE).robot.max_accel + 1e-6  # [m/s] per tick

    def steps(speeds: list[float], gone: int) -> float:
        window = speeds[gone - 10:gone + 10]
        return max(abs(b - a) for a, b in itertools.pairwise(window))

    planned, gone = _speeds_round_leaving(plan=True)
    assert max(abs(v) for v in planned[gone - 10:gone]) > 0.4  # following at speed when she went
    assert steps(planned, gone) <= limit
    unplanned, gone = _speeds_round_leaving(plan=False)
    assert steps(unplanned, gone) > limit
