"""The safety governor: the one choke point every motion command passes.

The envelope (``mission.Safety``, README "Safety envelope"):
- overall speed and turn-rate caps (the robot's limits) and ``near_speed`` (seed 002:
  0.2 m/s) whenever a person is within ``near_radius`` of the robot's outline (unless the robot
  is driving away from them; outside the radius the cap rises as the braking profile
  :func:`near_cap`, so the robot reaches the radius at that speed) or a solid
  obstacle within ``obstacle_margin``; for the locked worker the robot is following the cap
  is ``follow_near_speed`` (0.5 m/s, seed 000 Fig. 8's approach before loading) plus her own
  speed away from the robot (:func:`near_speed_for`);
- gaps, measured from the robot's outline to a person's following point: nothing may close
  a gap below ``min_gap`` (seed 002: 0.5 m) -- except the locked worker while near-following
  for loading, who may be approached to ``loading_gap`` (seed 000: 0.4 m, Eq 15's stand-off
  itself: the band down to ``hard_gap`` is that slow final approach's margin for tracking
  error, where everyone else keeps ``perception_margin`` of braking room); below
  ``hard_gap`` only motion that opens the gap passes;
- stale perception (older than ``stale_after``), a lost follow target, and the latched
  emergency stop (only the retreat, at ``retreat_speed``, away from people) -> stop;
- no motion whose next half-second would put the outline into a solid box, and approaching one
  no speed from which braking would not stop ``OBSTACLE_STOP_MARGIN`` short of it along the
  approach (:func:`obstacle_braking_speed`);
- turning is governed like driving: a person within ``near_radius`` of the outline is not
  approached by the outline's rotation faster than the near-people cap, nor by more than the
  gap leaves above its limit in the next half-second (:func:`turn_closing_rate`, a swept-outline
  check: rotating the robot by ``a`` is rotating the person by ``-a`` in the robot frame), and
  with anyone within ``hard_gap`` of the outline it does not turn at all: her perceived point
  errs by up to ``perception_margin``, so which way a corner sweeps relative to her is not
  known (fuzz seed 3683: a worker walking into the robot's front corner while it backed off
  and turned towards her point, 0.1 m off, was swept by the corner);
- the governor cannot be fooled: a non-finite command, pose, perception age or person position
  stops the robot (counted in :attr:`SafetyGovernor.refusals`), and every command is clamped to
  the robot's physical limits (``max_speed``, ``max_reverse``, ``max_yaw_rate``). Stopping is
  always allowed: (0, 0) passes every rule.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from agribot.config.robot import Robot, Safety
from agribot.core import frames
from agribot.core.world import Box, Occluders, outline_points

LOOKAHEAD = 0.5  # [s] of motion checked against obstacles
SWEEP_STEPS = 8  # angles checked along a turn's sweep


@dataclass(frozen=True)
class PersonGap:
    """A person near the robot: robot-frame position (X, Y) [m] and whether it is the locked
    worker being approached for loading (who gets ``loading_gap``)."""

    x: float
    y: float
    loading_approach: bool = False
    followed: bool = False  # the locked worker the robot is following
    receding: float = 0.0  # [m/s] the followed worker's own speed away from the robot (Kalman track)
    approach: float = 0.0  # [m/s] the person's own speed towards the robot (Kalman track; the plan allows for it)


@dataclass(frozen=True)
class SafeCommand:
    """The command that reaches the actuator, and every rule that changed it."""

    v: float
    w: float
    interventions: tuple[str, ...]


def outline_distance(x: float, y: float, length: float, width: float) -> float:
    """Distance [m] from a robot-frame point to the robot's rectangle (0 inside)."""
    dx = max(abs(x) - length / 2.0, 0.0)
    dy = max(abs(y) - width / 2.0, 0.0)
    return math.hypot(dx, dy)


def moving_away(v: float, x: float, length: float) -> bool:
    """Whether driving at ``v`` [m/s] takes the robot away from a person at robot-frame ``x``
    [m]: the person is clearly ahead or behind (not beside) and on the other side of the
    motion. The near-people speed cap does not hold the robot back from leaving someone."""
    return abs(x) > length / 2.0 and v * x < 0.0


def near_speed_for(p: PersonGap, s: Safety, max_speed: float) -> float:
    """The near-people speed cap [m/s] for ``p``: ``near_speed``, or for the followed worker
    ``follow_near_speed`` plus her own speed away from the robot (``p.receding``, at least 0, at
    most ``max_speed``): a robot following a worker who walks on is not held behind her by a cap
    meant for approaching her; the braking envelope still holds in case she stops dead. A
    non-finite ``receding`` gives no allowance."""
    if not p.followed:
        return s.near_speed
    away = p.receding if math.isfinite(p.receding) else 0.0
    return min(s.follow_near_speed + min(max(away, 0.0), max_speed), max_speed)


BYSTANDER_DECEL_SHARE = 0.5  # share of max_accel in the near-people cap's profile for anyone not followed


def profile_decel(p: PersonGap, max_accel: float) -> float:
    """The deceleration [m/s²] of the near-people cap's profile outside the radius for ``p``.

    On the profile the cap falls at decel·(v + u)/v while the robot drives at v and the person
    walks towards it at u: the full ``max_accel`` for the followed worker (she walks ahead of the
    robot, away from it), half of it for everyone else, so that someone walking towards the
    robot as fast as it drives still leaves a cap the robot can brake down to at its limit
    instead of one that cuts the command past it."""
    return max_accel if p.followed else BYSTANDER_DECEL_SHARE * max_accel


def near_cap(gap: float, radius: float, cap: float, decel: float) -> float:
    """The speed cap [m/s] for a person at outline ``gap`` [m]: ``cap`` inside ``radius`` [m], and
    outside it the speed from which braking at ``decel`` [m/s²] comes down to ``cap`` by the
    radius, sqrt(cap² + 2 decel (gap - radius)). A continuous cap: the robot arrives at the near
    radius already at the near-people speed instead of being cut from full speed to it in one
    tick (a step the robot cannot drive, and a surge-and-cut cycle while following someone who
    walks just beyond the radius)."""
    if gap < radius:
        return cap
    return math.sqrt(cap * cap + 2.0 * decel * (gap - radius))


def turn_closing_rate(x: float, y: float, w: float, length: float, width: float) -> float:
    """How fast [m/s] turning at ``w`` [rad/s] closes the gap from the robot's outline to a person
    at robot-frame (``x``, ``y``) [m] over the next ``LOOKAHEAD`` seconds: the gap now less the
    smallest gap anywhere along the sweep (``SWEEP_STEPS`` angles, so a corner that sweeps through
    the person and out again counts), per second; negative when the turn only opens the gap.
    Turning the robot by ``a`` about its centre moves the person to R(-a)(x, y) in the robot
    frame, so the swept outline needs no outline points."""
    now = outline_distance(x, y, length, width)
    least = math.inf
    for k in range(1, SWEEP_STEPS + 1):
        a = -w * LOOKAHEAD * k / SWEEP_STEPS
        least = min(least, outline_distance(*frames.rotate(x, y, a), length, width))
    return (now - least) / LOOKAHEAD


def turn_allowance(gap: float, limit: float, cap: float) -> float:
    """The fastest [m/s] a turn may close a gap [m] to a person: the near-people ``cap`` [m/s],
    and no more than the room above ``limit`` [m] in ``LOOKAHEAD`` seconds (the swept outline
    never comes closer than the limit; a turn has no braking distance to keep, it stops at once)."""
    return max(min(cap, (gap - limit) / LOOKAHEAD), 0.0)


OBSTACLE_STOP_MARGIN = 0.05  # [m] of clearance to a solid box the braking rule keeps at the standstill


def obstacle_braking_speed(here: float, after: float, v: float, decel: float, tick: float) -> float:
    """The speed [m/s] from which the robot, braking at ``decel`` [m/s²] after one ``tick`` [s] of
    latency, stops before its clearance to a solid box (``here`` [m] now, ``after`` [m] after
    ``LOOKAHEAD`` seconds of the command at speed ``v`` [m/s]) falls below ``OBSTACLE_STOP_MARGIN``.

    The clearance is consumed at ``share`` = (here − after) / (|v| LOOKAHEAD) per metre driven (1
    driving straight at the box, about 0 driving along it), so the stopping path v tau + v²/(2a)
    may be ``(here − margin) / share`` long. Driving beside a box at constant clearance therefore
    keeps its speed instead of being cut whenever a millimetre of heading noise makes the next
    half-second approach it (a cut from 1.0 to 0.78 m/s in a tick beside a crop row, then back:
    behaviour eval seed 117103), while driving at it is braked as before. A turn on the spot
    (v = 0) counts as driving straight at it."""
    room = max(here - OBSTACLE_STOP_MARGIN, 0.0)
    share = min(max(here - after, 0.0) / (abs(v) * LOOKAHEAD), 1.0) if abs(v) > 1e-9 else 1.0
    if share <= 0.0:
        return math.inf
    room /= share
    return -decel * tick + math.sqrt((decel * tick) ** 2 + 2.0 * decel * room)


#: [m/s] the planned braking envelope where only the person's own approach leaves it no room: a
#: positive ceiling, which the smoother brakes down to at its limit, where a ceiling of 0 stops the
#: robot in one tick (a plan that foresaw her closing the room cut 0.11 m/s to 0: eval seed 137202).
BRAKE_HARD = 1e-3


def finite(*values: float) -> bool:
    """Whether every value is a finite number."""
    return all(math.isfinite(v) for v in values)


@dataclass
class SafetyGovernor:
    """Applies the envelope to a desired (v, w); ``refusals`` counts the inputs it refused."""

    safety: Safety
    robot: Robot
    solid: Occluders
    tick: float = 0.1
    refusals: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        self._outline = outline_points(self.robot.length, self.robot.width)

    def _outline_at(self, pose: tuple[float, float, float], v: float, w: float) -> np.ndarray:
        """The robot outline (N, 2) after ``LOOKAHEAD`` seconds of (v, w) from ``pose``."""
        x, y, h = pose
        h2 = h + w * LOOKAHEAD
        x2 = x + v * LOOKAHEAD * math.cos(h + 0.5 * w * LOOKAHEAD)
        y2 = y + v * LOOKAHEAD * math.sin(h + 0.5 * w * LOOKAHEAD)
        o = self._outline
        return np.stack(frames.robot_to_world(o[:, 0], o[:, 1], (x2, y2, h2)), 1)

    def _clearance_after(self, pose: tuple[float, float, float], v: float, w: float,
                         solid: Occluders | None = None) -> float:  # fmt: skip
        """Clearance [m] of the outline to solid boxes (``solid``, default the map) after half a
        second of (v, w) from ``pose``."""
        solid = self.solid if solid is None else solid
        if not solid.boxes:
            return math.inf
        return solid.clearance(self._outline_at(pose, v, w))

    def govern(
        self,
        v: float,
        w: float,
        *,
        pose: tuple[float, float, float],
        people: list[PersonGap],
        perception_age: float,
        estop: bool,
        follow_target_lost: bool = False,
        obstacles: Sequence[Box] | None = None,
    ) -> SafeCommand:
        """The safe version of command (v [m/s], w [rad/s]) in the current situation.

        ``obstacles``: solid boxes sensed in the robot frame (range sensors). Given, the obstacle
        rules check them from the robot's own origin, and the map at the estimated ``pose`` is
        not used: a localisation error (a standard GNSS fix metres off while its filter reports
        decimetres) cannot steer the robot into a box it can sense. None: the map at ``pose``.
        """
        s, r = self.safety, self.robot
        why: list[str] = []
        refused = self._refuse(v, w, pose, people, perception_age)
        if refused is not None:
            self.refusals[refused] += 1
            return SafeCommand(0.0, 0.0, (refused,))
        if perception_age > s.stale_after:
            return SafeCommand(0.0, 0.0, ("stale perception",))
        if follow_target_lost:
            return SafeCommand(0.0, 0.0, ("target lost",))
        v, w = min(max(v, -r.max_reverse), r.max_speed), min(max(w, -r.max_yaw_rate), r.max_yaw_rate)
        if estop:
            if abs(v) > s.retreat_speed or abs(w) > 0.0:
                why.append("emergency stop: retreat speed only")
            v = max(-s.retreat_speed, min(s.retreat_speed, v))
            w = 0.0
        cap = r.max_speed
        for p in people:
            gap = outline_distance(p.x, p.y, r.length, r.width)
            limit = s.loading_gap if p.loading_approach else s.min_gap
            closing = v * p.x > 0.0  # moving towards the side the person is on
            near = gap < s.near_radius
            if not moving_away(v, p.x, self.robot.length):
                cap = min(cap, near_cap(gap, s.near_radius, near_speed_for(p, s, r.max_speed),
                                         profile_decel(p, r.max_accel)))
            if near and w != 0.0 and gap < s.hard_gap:  # the sweep's side of her is unknowable here
                why.append(f"gap {gap:.2f} m: no turning beside a person")
                w = 0.0
            elif near and w != 0.0:
                w = self._turn_limited(w, p, gap, limit, why)
            if closing:
                v_ok = self._braking_speed(p, gap, limit)
                if abs(v) > v_ok:
                    why.append(f"gap {gap:.2f} m: approach limited to {limit:.2f} m")
                    v = math.copysign(v_ok, v) if v_ok > 1e-3 else 0.0
        if obstacles is not None:
            solid, check_pose = Occluders(list(obstacles)), (0.0, 0.0, 0.0)
        else:
            solid, check_pose = self.solid, pose
        here = self._clearance_after(check_pose, 0.0, 0.0, solid)
        if here < s.obstacle_margin:
            cap = min(cap, s.near_speed)
        if abs(v) > cap:
            why.append(f"speed capped at {cap:.1f} m/s")
            v = math.copysign(cap, v)
        moving = v != 0.0 or w != 0.0
        after = self._clearance_after(check_pose, v, w, solid) if moving else math.inf
        if after < here:  # approaching a solid box: keep the speed from which it can still brake
            v_ok = obstacle_braking_speed(here, after, v, r.max_accel, self.tick)
            if abs(v) > v_ok:
                why.append(f"obstacle {here:.2f} m: braking")
                v = math.copysign(v_ok, v) if v_ok > 1e-3 else 0.0
            if after <= 0.02:
                why.append("obstacle ahead")
                v, w = 0.0, 0.0
        return SafeCommand(v, w, tuple(why))

    def _braking_speed(self, p: PersonGap, gap: float, limit: float, decel: float | None = None,
                       build_up: float = 0.0, approach: float = 0.0) -> float:  # fmt: skip
        """Braking envelope [m/s]: the speed from which the robot still stops (at ``decel``
        [m/s²], default max_accel, after one tick of latency plus ``build_up`` [s]) before the
        outline ``gap`` [m] to ``p`` shrinks below ``limit`` [m]: v tau + v² / (2 a) <= room.

        ``approach`` [m/s] (the plan only, :meth:`limiting`): the person walks towards the robot
        at that speed while it stops, v tau + v² / (2 a) + u (tau + v / a) <= room, so
        v = a (-b + sqrt(b² + 2 (room - u tau) / a)) with b = tau + u / a (0 when she closes the
        room within the latency alone); u = 0 is the formula above."""
        a, tau = self.robot.max_accel if decel is None else decel, self.tick + max(build_up, 0.0)
        room = self._room(p, gap, limit)
        u = approach if math.isfinite(approach) and approach > 0.0 else 0.0
        if u == 0.0:
            return -a * tau + math.sqrt((a * tau) ** 2 + 2.0 * a * room)
        left = room - u * tau
        if left <= 0.0:
            return 0.0
        b = tau + u / a
        return a * (-b + math.sqrt(b * b + 2.0 * left / a))

    def _room(self, p: PersonGap, gap: float, limit: float) -> float:
        """The braking envelope's room [m]: ``gap`` less ``limit``, less ``perception_margin``
        unless ``p`` is the loading approach (it parks at ``loading_gap`` itself); at least 0."""
        return max(gap - limit - (0.0 if p.loading_approach else self.safety.perception_margin), 0.0)

    def speed_limit(self, v: float, people: list[PersonGap], decel_share: float = 1.0,
                    jerk: float = math.inf, gap_margin: float = 0.0, dock_noise: float = 0.0) -> float:  # fmt: skip
        """The fastest |v| [m/s] the people rules of :meth:`govern` let through for a command in
        ``v``'s direction: the near-people cap (:func:`near_cap`) and the braking envelope. The
        stack hands it to the velocity smoother as a ceiling, so the smoothed command already
        respects the envelope and the governor's cut (noisy with the perceived gaps) seldom acts.
        ``decel_share`` (0-1]: both profiles computed at that share of the deceleration they
        assume -- a plan with margin (``Smoothing.plan_decel_share``): a robot that brakes along
        the governor's own envelope brakes at exactly its limit, and a centimetre of gap noise
        then cuts it past the limit. Advisory only: :meth:`govern` still applies every rule
        itself, at the full deceleration. ``jerk`` [m/s³]: the rate at which the smoother builds
        its deceleration; the envelope's plan then allows the build-up, a / (2 jerk) seconds at
        the speed it brakes from (a robot on the jerk-free envelope 10 cm from the loading
        stand-off cannot brake in time and is cut past its limit). ``gap_margin`` [m]: the near-people
        cap computed for each person that much nearer (``Smoothing.plan_gap_margin``; the braking
        envelope keeps the true gap, so the loading approach still parks at the stand-off).
        ``dock_noise`` [m]: the braking envelope's ceiling is also at most one tick of braking
        (``max_accel·tick``) above the same envelope for the person ``dock_noise`` nearer
        (``Smoothing.plan_dock_noise``). The envelope rises at 1/tick from zero room, so a perceived
        gap that jumped by 3 cm at the stand-off cut 0.1 m/s to a stop in one tick (behaviour eval
        seeds 122130, 122190); with the shift the last ``dock_noise`` of room is a creep of one
        tick's braking, and a jump of up to ``dock_noise`` anywhere on the profile leaves a ceiling
        the smoother can brake to at its limit. Each person's ``approach`` (her own speed towards the
        robot) is allowed for in the braking envelope's plan: a worker who steps in to load while
        the robot docks closes the room herself, and an envelope planned as if she stood still fell
        to a stop from 0.14 m/s in one tick at the stand-off (behaviour eval seed 137202)."""
        return self.limiting(v, people, decel_share, jerk, gap_margin, dock_noise)[0]

    def limiting(self, v: float, people: list[PersonGap], decel_share: float = 1.0,
                 jerk: float = math.inf, gap_margin: float = 0.0,
                 dock_noise: float = 0.0) -> tuple[float, str]:  # fmt: skip
        """:meth:`speed_limit` [m/s] and the rule that sets it: ``"near-people cap"``,
        ``"braking envelope"``, ``"refused"`` (a non-finite input: 0) or ``""`` (the robot's own
        speed limit)."""
        s, r = self.safety, self.robot
        out, why = (r.max_reverse if v < 0.0 else r.max_speed), ""
        if not (finite(v, decel_share, gap_margin, dock_noise) and all(finite(p.x, p.y) for p in people)):
            return 0.0, "refused"
        k = min(max(decel_share, 1e-3), 1.0)
        a = k * r.max_accel
        build = a / (2.0 * jerk) if jerk > 0.0 and math.isfinite(jerk) else 0.0
        for p in people:
            gap = outline_distance(p.x, p.y, r.length, r.width)
            if not moving_away(v, p.x, r.length):
                cap = near_cap(gap - max(gap_margin, 0.0), s.near_radius, near_speed_for(p, s, r.max_speed),
                               k * profile_decel(p, r.max_accel))  # fmt: skip
                if cap < out:
                    out, why = cap, "near-people cap"
            if v * p.x > 0.0:
                limit = s.loading_gap if p.loading_approach else s.min_gap
                brake = self._braking_speed(p, gap, limit, a, build, p.approach)
                if brake <= 0.0 < self._braking_speed(p, gap, limit, a, build):
                    brake = BRAKE_HARD  # her approach alone leaves no room: brake at the limit, not stop at once
                if dock_noise > 0.0:  # the same profile dock_noise nearer, plus one tick of braking
                    brake = min(brake, r.max_accel * self.tick
                                + self._braking_speed(p, gap - dock_noise, limit, a, build, p.approach))
                if brake < out:
                    out, why = brake, "braking envelope"
        return max(out, 0.0), why

    def _refuse(self, v: float, w: float, pose: tuple[float, float, float], people: list[PersonGap],
                perception_age: float) -> str | None:  # fmt: skip
        """Why the inputs cannot be governed at all (then the robot stops), or None."""
        if not finite(v, w):
            return "non-finite command refused"
        if not finite(*pose) or not finite(perception_age):
            return "non-finite pose or perception age refused"
        if not all(finite(p.x, p.y) for p in people):
            return "non-finite person position refused"
        return None

    def _turn_limited(self, w: float, p: PersonGap, gap: float, limit: float, why: list[str]) -> float:
        """``w`` [rad/s] limited so the turning outline closes the gap to ``p`` no faster than
        :func:`turn_allowance` allows (scaled down, halved while still too fast, else 0)."""
        s, r = self.safety, self.robot
        allowed = turn_allowance(gap, limit, s.follow_near_speed if p.followed else s.near_speed)
        rate = turn_closing_rate(p.x, p.y, w, r.length, r.width)
        if rate <= allowed:
            return w
        scaled = w * allowed / rate
        for _ in range(4):
            if abs(scaled) < 1e-3:
                break
            if turn_closing_rate(p.x, p.y, scaled, r.length, r.width) <= allowed:
                why.append(f"gap {gap:.2f} m: turning limited")
                return scaled
            scaled *= 0.5
        why.append(f"gap {gap:.2f} m: no turning into a person")
        return 0.0
