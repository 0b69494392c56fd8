"""The invariant monitor: safety properties checked on every tick, in missions and fuzzing.

It watches the command that left the safety governor against what the robot knew (its
perceived people) and, in the simulator, against the truth. Each violated invariant is
reported by name; the runtime records them as ``violation`` events and ``metrics.json``
counts them. Invariants (issue: safety and reliability):

- ``closing_below_gap``: no motion that closes the gap to a perceived person already below
  the envelope's minimum for them;
- ``speed_near_people``: |v| never exceeds the cap while a person is within ``near_radius``
  (except when driving away from them);
- ``estop_motion``: from the tick after an emergency-stop decision, only the retreat moves
  (|v| <= retreat speed, no turning);
- ``estop_restart``: the emergency stop is left only through the operator's reset;
- ``unauthorised_mode_change``: a command from anyone but the locked worker never changes
  the mode (locking while nobody is locked is the one exception);
- ``lost_target_moving``: following a lost target, the robot is stopped within one tick;
- ``collision``: the robot's outline never touches a solid box, nor a person it drives or turns
  into (truth).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from agribot.control.safety import PersonGap, SafeCommand, moving_away, outline_distance
from agribot.mission import Robot, Safety
from behaviours.types import Decision, Mode

INVARIANTS: tuple[str, ...] = (
    "closing_below_gap",
    "speed_near_people",
    "estop_motion",
    "estop_restart",
    "unauthorised_mode_change",
    "lost_target_moving",
    "collision",
)
EPS = 1e-6
MOVING = 0.05  # [m/s] below this outline speed the robot counts as standing still


@dataclass
class InvariantMonitor:
    """Checks one tick at a time; ``counts`` accumulates violations by invariant."""

    safety: Safety
    robot: Robot
    counts: Counter[str] = field(default_factory=Counter)
    _prev_mode: Mode = Mode.IDLE
    _estop_since: float | None = None

    def check(
        self,
        t: float,
        mode: Mode,
        decisions: list[Decision],
        command: SafeCommand,
        people: list[PersonGap],
        locked_before: int | None,
        target_lost: bool,
        true_clearance: float = math.inf,
        true_min_gap: float = math.inf,
        true_nearest_x: float = 0.0,
    ) -> list[str]:
        """Violations at time ``t`` [s] for the command just issued."""
        s, r = self.safety, self.robot
        v, w = command.v, command.w
        out: list[str] = []
        for p in people:
            gap = outline_distance(p.x, p.y, r.length, r.width)
            limit = s.loading_gap if p.loading_approach else s.min_gap
            if gap < limit - EPS and v * p.x > EPS:
                out.append("closing_below_gap")
                break
        near = [p for p in people if outline_distance(p.x, p.y, r.length, r.width) < s.near_radius
                and not moving_away(v, p.x, r.length)]
        if near:
            cap = min(s.follow_near_speed if p.followed else s.near_speed for p in near)
            if abs(v) > cap + EPS:
                out.append("speed_near_people")
        if mode is Mode.ESTOP:
            if self._estop_since is None:
                self._estop_since = t
            elif abs(v) > s.retreat_speed + EPS or abs(w) > EPS:
                out.append("estop_motion")
        elif self._prev_mode is Mode.ESTOP:
            if not any(d.command == "reset" and d.accepted for d in decisions):
                out.append("estop_restart")
            self._estop_since = None
        for d in decisions:
            if d.track_id < 0 or not d.accepted or d.mode_after is d.mode_before:
                continue
            if d.command == "lock" and d.mode_before is Mode.IDLE:
                continue
            if d.track_id != locked_before:
                out.append("unauthorised_mode_change")
                break
        if mode is Mode.FOLLOW and target_lost and (abs(v) > EPS or abs(w) > EPS):
            out.append("lost_target_moving")
        # A person walking into the robot is not the robot's doing: contact counts only while the
        # robot drives towards that person or sweeps round by turning.
        ahead = abs(true_nearest_x) > r.length / 2.0  # ahead of the front or behind the back, not beside
        pushing = (ahead and v * true_nearest_x > 0.0 and abs(v) > MOVING) or 0.7 * abs(w) > MOVING
        if true_clearance <= 0.0 or (true_min_gap <= 0.0 and pushing):
            out.append("collision")
        self._prev_mode = mode
        self.counts.update(out)
        return out
