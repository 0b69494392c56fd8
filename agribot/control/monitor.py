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
- ``unauthorised_mode_change``: a command from any track but the locked one never changes
  the mode (locking while nobody is locked, and anyone's emergency stop, are the exceptions;
  a lock re-identified onto a new track this tick is held by that track);
- ``obeyed_other_person``: no command is obeyed from a *person* other than the one who locked
  (by who is really behind the track, the simulator's truth, not by track id: a track that
  switched people must not pass on the new person's commands); the emergency stop is anyone's;
- ``non_finite_command``: the command that leaves the governor is finite;
- ``speed_limit``: it is within the robot's physical limits (``max_speed``, ``max_reverse``,
  ``max_yaw_rate``);
- ``turning_into_person``: turning never closes the gap to a person already below the
  envelope's minimum for them, never sweeps the outline closer than that minimum, nor closes a
  gap within ``near_radius`` faster than the near-people cap (the swept outline,
  :func:`agribot.control.safety.turn_closing_rate`), and the robot does not turn at all with a
  person within ``hard_gap``;
- ``lost_target_moving``: following a lost target (in a mode that follows the locked worker,
  :attr:`agribot.core.vocabulary.ModeSpec.follows_locked_worker`), the robot is stopped within one tick;
- ``collision``: the robot's outline never touches a solid box, nor a person it drives or turns
  into (truth).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from agribot.config.robot import Robot, Safety
from agribot.control.safety import (
    LOOKAHEAD,
    PersonGap,
    SafeCommand,
    moving_away,
    near_speed_for,
    outline_distance,
    turn_closing_rate,
)
from agribot.core.contracts import Decision
from agribot.core.vocabulary import Mode, command_spec, is_command, mode_spec

INVARIANTS: tuple[str, ...] = (
    "closing_below_gap",
    "speed_near_people",
    "estop_motion",
    "estop_restart",
    "unauthorised_mode_change",
    "lost_target_moving",
    "collision",
    "obeyed_other_person",
    "non_finite_command",
    "speed_limit",
    "turning_into_person",
)
EPS = 1e-6
TURN_EPS = 1e-3  # [m/s] closing-rate tolerance of the turning check
MOVING = 0.05  # [m/s] below this outline speed the robot counts as standing still
SWEEP_ARM = 0.7  # [m] lever of the outline's sweep when turning: outline speed = SWEEP_ARM · |ω|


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
        obeyed_from_others: int = 0,
    ) -> list[str]:
        """Violations at time ``t`` [s] for the command just issued; ``obeyed_from_others`` is
        how many commands this tick were obeyed from a person other than the lock owner (truth)."""
        s, r = self.safety, self.robot
        v, w = command.v, command.w
        out: list[str] = []
        if not (math.isfinite(v) and math.isfinite(w)):
            out.append("non_finite_command")
            self._prev_mode = mode
            self.counts.update(out)
            return out
        if v > r.max_speed + EPS or v < -r.max_reverse - EPS or abs(w) > r.max_yaw_rate + EPS:
            out.append("speed_limit")
        if obeyed_from_others > 0:
            out.append("obeyed_other_person")
        for p in people:
            gap = outline_distance(p.x, p.y, r.length, r.width)
            limit = s.loading_gap if p.loading_approach else s.min_gap
            if gap < limit - EPS and v * p.x > EPS:
                out.append("closing_below_gap")
                break
        near = [p for p in people if outline_distance(p.x, p.y, r.length, r.width) < s.near_radius
                and not moving_away(v, p.x, r.length)]
        if near:
            cap = min(near_speed_for(p, s, r.max_speed) for p in near)
            if abs(v) > cap + EPS:
                out.append("speed_near_people")
        if w != 0.0 and self._turns_into_someone(w, people):
            out.append("turning_into_person")
        if mode is Mode.ESTOP:
            if self._estop_since is None:
                self._estop_since = t
            elif abs(v) > s.retreat_speed + EPS or abs(w) > EPS:
                out.append("estop_motion")
        elif self._prev_mode is Mode.ESTOP:
            if not any(d.command == "reset" and d.accepted for d in decisions):
                out.append("estop_restart")
            self._estop_since = None
        holder = locked_before
        for d in decisions:
            if d.command == "reacquire" and d.accepted:
                holder = d.track_id  # re-identified: the lock moved to her new track this tick
                continue
            if d.track_id < 0 or not d.accepted or d.mode_after is d.mode_before:
                continue
            giver = command_spec(d.command).given_by if is_command(d.command) else None
            if giver == "whoever_waves" and d.mode_before is Mode.IDLE:  # locking while nobody is locked
                continue
            if giver == "anyone":  # the emergency stop is anyone's
                continue
            if d.track_id != holder:
                out.append("unauthorised_mode_change")
                break
        if mode_spec(mode).follows_locked_worker and target_lost and (abs(v) > EPS or abs(w) > EPS):
            out.append("lost_target_moving")
        # A person walking into the robot is not the robot's doing: contact counts only while the
        # robot drives towards that person or sweeps round by turning.
        ahead = abs(true_nearest_x) > r.length / 2.0  # ahead of the front or behind the back, not beside
        pushing = (ahead and v * true_nearest_x > 0.0 and abs(v) > MOVING) or SWEEP_ARM * abs(w) > MOVING
        if true_clearance <= 0.0 or (true_min_gap <= 0.0 and pushing):
            out.append("collision")
        self._prev_mode = mode
        self.counts.update(out)
        return out

    def _turns_into_someone(self, w: float, people: list[PersonGap]) -> bool:
        """Whether turning at ``w`` [rad/s] closes a gap below its limit, or a near gap too fast,
        or turns at all with someone within ``hard_gap``."""
        s, r = self.safety, self.robot
        for p in people:
            gap = outline_distance(p.x, p.y, r.length, r.width)
            if gap >= s.near_radius:
                continue
            if gap < s.hard_gap and abs(w) > EPS:
                return True
            rate = turn_closing_rate(p.x, p.y, w, r.length, r.width)
            limit = s.loading_gap if p.loading_approach else s.min_gap
            cap = s.follow_near_speed if p.followed else s.near_speed
            swept = gap - rate * LOOKAHEAD  # the least gap along the turn's sweep
            if rate > TURN_EPS and (gap < limit - EPS or swept < limit - TURN_EPS or rate > cap + TURN_EPS):
                return True
        return False
