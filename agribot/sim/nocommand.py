"""A library of arm movements that are *not* commands, for the gesture class ``other``.

A worker in a field moves her arms all day: throwing, catching, swiping, clapping, pointing,
stretching, reaching and picking at every height, drawing in the air while explaining,
knocking, boxing, curling, pushing, and the mirror images of the one-handed commands (in the
default vocabulary a *right*-hand raise or beckon is not a command). Each entry is a
:data:`agribot.gestures.GestureMotion` (time since onset [s], style, body) -> hand targets in
the trunk frame, offsets [m] from each shoulder (x forward, y left, z up; see
:class:`agribot.core.body.Posture`), written for the left arm and mirrored for the right.

The gesture training data (:mod:`models.gesture.synth`) and the idle streams of the
evaluation sample them with :func:`sample_non_command`; the class they are labelled with is
``other`` (:data:`agribot.gestures.NON_COMMAND`). Real non-command motion (UTD-MHAD subjects
s1-s5) is added to training separately (:mod:`models.gesture.realtrain`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agribot.core.body import BodyDims
from agribot.gestures import GESTURES, GestureMotion, GestureStyle, HandTargets, Vec3, come_hand, raise_hand

ArmMotion = Callable[[float, GestureStyle, BodyDims], Vec3]


@dataclass(frozen=True)
class NonCommandMotion:
    """One non-command movement: ``motion`` gives both hands' targets; ``weight`` its share."""

    name: str
    motion: GestureMotion
    weight: float = 1.0
    elbow_pole_left: Vec3 = (-0.3, 1.0, -0.8)
    elbow_pole_right: Vec3 = (-0.3, -1.0, -0.8)


def _cycle(t: float, period: float, style: GestureStyle) -> float:
    """Phase in [0, 1) of a movement repeated every ``period`` [s] at the style's tempo."""
    return (t * style.tempo / period + style.phase / (2.0 * math.pi)) % 1.0


def _lerp(a: Vec3, b: Vec3, w: float) -> Vec3:
    return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]))


def _ease(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _path(points: list[tuple[float, Vec3]], s: float) -> Vec3:
    """A closed piecewise-eased path through (phase, point) keys, phase ``s`` in [0, 1)."""
    keys = [*points, (1.0, points[0][1])]
    for (s0, p0), (s1, p1) in itertools.pairwise(keys):
        if s0 <= s <= s1:
            return _lerp(p0, p1, _ease((s - s0) / max(s1 - s0, 1e-9)))
    return points[0][1]


def _scale(v: Vec3, a: float, style: GestureStyle) -> Vec3:
    """Arm-length units -> metres, with the style's hand-height shift."""
    return (v[0] * a, v[1] * a, v[2] * a + style.hand_height)


def _throw(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Overarm throw: hand back above the shoulder, fast forward and down, back to the side."""
    k = _path([(0.0, (0.1, 0.15, -0.8)), (0.35, (-0.35, 0.2, 0.35 * s.amplitude)),
               (0.5, (0.85, 0.05, 0.05)), (0.7, (0.35, 0.1, -0.55))], _cycle(t, 1.6, s))  # fmt: skip
    return _scale(k, d.arm_length, s)


def _underarm(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Underarm toss or bowling: the hand swings back low and forward to chest height."""
    k = _path([(0.0, (0.0, 0.1, -0.95)), (0.4, (-0.55, 0.12, -0.7)),
               (0.65, (0.8, 0.05, -0.25 + 0.2 * s.amplitude)), (0.85, (0.3, 0.1, -0.7))],
              _cycle(t, 1.8, s))  # fmt: skip
    return _scale(k, d.arm_length, s)


def _swipe(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Swipe across the body at chest height, out and back."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 1.4, s)))
    return _scale((0.65, 0.55 - (1.1 * s.amplitude) * w, -0.15 + 0.1 * s.reach), d.arm_length, s)


def _point(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Pointing forward or out to the side at shoulder height, held."""
    ang = math.radians(70.0 * (s.phase / (2.0 * math.pi)))  # 0-70° out from straight ahead
    tremor = s.tremor * math.sin(2.0 * math.pi * 3.0 * t)
    return _scale((0.95 * math.cos(ang), 0.1 + 0.85 * math.sin(ang), -0.05 + 0.2 * s.reach + tremor),
                  d.arm_length, s)  # fmt: skip


def _draw(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Drawing a circle, a cross or a triangle in the air in front of the chest or face."""
    ph = 2.0 * math.pi * _cycle(t, 1.3, s)
    r = 0.25 * s.amplitude
    return _scale((0.7, 0.05 + r * math.cos(ph), -0.05 + 0.3 * s.reach + r * math.sin(ph)), d.arm_length, s)


def _knock(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Knocking on a door: the fist taps forward at face height, about 3 Hz."""
    tap = 0.5 * (1.0 + math.sin(2.0 * math.pi * 3.0 * s.tempo * t + s.phase))
    return _scale((0.45 + 0.12 * tap, 0.0, 0.05 + 0.15 * s.reach), d.arm_length, s)


def _curl(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Arm curl: the forearm flexes up and down, the upper arm hanging."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 1.5, s)))
    ang = math.radians(10.0 + 130.0 * w)
    fa = d.forearm / d.arm_length
    return _scale((fa * math.sin(ang), 0.05, -(1.0 - fa) - fa * math.cos(ang)), d.arm_length, s)


def _reach_high(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Reaching up and forward to pick at a high branch, and back to the chest."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 2.2, s)))
    return _lerp(_scale((0.3, 0.0, -0.5), d.arm_length, s), _scale((0.65, 0.1, 0.55 * s.amplitude), d.arm_length, s), w)


def _reach_low(t: float, s: GestureStyle, d: BodyDims) -> Vec3:
    """Reaching forward and down to pick low, and back."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 2.0, s)))
    return _lerp(_scale((0.1, 0.05, -0.9), d.arm_length, s), _scale((0.8, 0.0, -0.6), d.arm_length, s), w)


def _mirror(v: Vec3 | None) -> Vec3 | None:
    return None if v is None else (v[0], -v[1], v[2])


def _one(arm: ArmMotion, side: str) -> GestureMotion:
    if side == "left":
        return lambda t, s, d: (arm(t, s, d), None)
    return lambda t, s, d: (None, _mirror(arm(t, s, d)))


def _clap(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Clapping in front of the chest, about 2 Hz."""
    mid = -0.5 * d.shoulder_width / d.arm_length  # the midline, from the left shoulder
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * 2.0 * s.tempo * t + s.phase))
    left = _scale((0.55, mid + 0.03 + 0.3 * s.amplitude * w, -0.25 + 0.2 * s.reach), d.arm_length, s)
    return left, _mirror(left)


def _arms_out(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Both arms stretched out to the sides or forward (a squat with arms out, balancing)."""
    ang = math.radians(90.0 * (s.phase / (2.0 * math.pi)))  # 0: forward, 90°: to the side
    bob = 0.04 * math.sin(2.0 * math.pi * 0.5 * t)
    left = _scale((0.95 * math.cos(ang), 0.1 + 0.85 * math.sin(ang), -0.05 + bob), d.arm_length, s)
    return left, _mirror(left)


def _stretch(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Stretching: both hands pushed slowly up above the head and held, or behind the neck."""
    w = _ease(t / 1.2)
    top = (0.05, 0.05, 0.85) if s.reach < 0.25 else (-0.25, -0.3, 0.25)
    left = _lerp(_scale((0.05, 0.05, -0.95), d.arm_length, s), _scale(top, d.arm_length, s), w)
    return left, _mirror(left)


def _push(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Two-hand push (or pulling a rope): both hands from the chest to arm's length and back."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 1.6, s)))
    left = _lerp(_scale((0.25, -0.1, -0.35), d.arm_length, s), _scale((0.95, -0.15, -0.2), d.arm_length, s), w)
    return left, _mirror(left)


def _catch(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Catching: both hands reach forward and up, then draw the catch to the chest."""
    k = _path([(0.0, (0.25, -0.1, -0.6)), (0.35, (0.85, -0.1, 0.1 * s.amplitude)),
               (0.6, (0.35, -0.2, -0.35))], _cycle(t, 1.8, s))  # fmt: skip
    left = _scale(k, d.arm_length, s)
    return left, _mirror(left)


def _swing(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """A two-handed swing (bat, tennis, scythe): hands together sweep from one side, high,
    across to the other side, low."""
    w = 0.5 * (1.0 + math.sin(2.0 * math.pi * _cycle(t, 1.8, s)))
    mid = -0.5 * d.shoulder_width / d.arm_length
    hands = _lerp((0.35, mid + 0.6, 0.25 * s.amplitude), (0.6, mid - 0.6, -0.6), w)
    left = _scale(hands, d.arm_length, s)
    # the same point seen from the right shoulder (one shoulder width to the left), a hand apart
    right = _scale((hands[0], hands[1] - 2.0 * mid - 0.12, hands[2] - 0.05), d.arm_length, s)
    return left, right


def _box(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Boxing: alternating straight punches at face height."""
    ph = _cycle(t, 0.9, s)
    guard, punch = (0.25, -0.15, -0.25), (0.95, -0.25, -0.05)
    left = _scale(_lerp(guard, punch, math.sin(math.pi * min(1.0, 2.0 * ph))), d.arm_length, s)
    ph_r = (ph + 0.5) % 1.0
    right = _scale(_lerp(guard, punch, math.sin(math.pi * min(1.0, 2.0 * ph_r))), d.arm_length, s)
    return left, _mirror(right)


def _jacks(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Jumping jacks: both arms sweep in the frontal plane from the hips to overhead."""
    w = 0.5 * (1.0 - math.cos(2.0 * math.pi * _cycle(t, 1.1, s)))
    ang = math.radians(-80.0 + 245.0 * w)  # from hanging (-90°) to overhead (about +165°)
    left = _scale((0.1, 0.95 * math.cos(ang), 0.95 * math.sin(ang)), d.arm_length, s)
    return left, _mirror(left)


def _serve(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
    """Tennis serve: toss hand up, racket arm back over the head and down across."""
    ph = _cycle(t, 2.0, s)
    toss = _scale(_path([(0.0, (0.2, 0.0, -0.8)), (0.3, (0.3, -0.05, 0.8)), (0.6, (0.2, 0.0, -0.4))], ph),
                  d.arm_length, s)  # fmt: skip
    racket = _scale(_path([(0.0, (0.0, 0.15, -0.9)), (0.4, (-0.3, 0.1, 0.6)), (0.55, (0.6, 0.0, 0.5)),
                           (0.75, (0.5, -0.5, -0.6))], ph), d.arm_length, s)  # fmt: skip
    return toss, _mirror(racket)


def _mirror_of(arm: ArmMotion) -> GestureMotion:
    """A left-hand command's movement made with the *right* hand (not a command)."""
    return lambda t, s, d: (None, _mirror(arm(t, s, d)))


def _register() -> dict[str, NonCommandMotion]:
    lib: dict[str, NonCommandMotion] = {}
    one_armed = {"throw": _throw, "underarm": _underarm, "swipe": _swipe, "point": _point, "draw": _draw,
                 "knock": _knock, "curl": _curl, "reach_high": _reach_high, "reach_low": _reach_low}  # fmt: skip
    for name, arm in one_armed.items():
        for side in ("left", "right"):
            lib[f"{name}_{side}"] = NonCommandMotion(f"{name}_{side}", _one(arm, side), 0.5)
    for name, motion in {"clap": _clap, "arms_out": _arms_out, "stretch": _stretch, "push": _push, "catch": _catch,
                         "swing": _swing, "box": _box, "jacks": _jacks, "serve": _serve}.items():  # fmt: skip
        lib[name] = NonCommandMotion(name, motion)
    lib["right_hand_raise"] = NonCommandMotion("right_hand_raise", _mirror_of(raise_hand), 1.5)
    lib["right_hand_come"] = NonCommandMotion("right_hand_come", _mirror_of(come_hand), 1.5,
                                              elbow_pole_right=(-0.3, -1.0, -1.0))  # fmt: skip
    return lib


#: Every non-command movement by name.
NON_COMMAND_MOTIONS: dict[str, NonCommandMotion] = _register()


def sample_non_command(rng: np.random.Generator) -> NonCommandMotion:
    """A movement of the library, drawn by weight. A movement whose name is a registered
    gesture (say a vocabulary that makes ``right_hand_raise`` a command) is left out: it is a
    command there, not a negative."""
    names = [n for n in NON_COMMAND_MOTIONS if n not in GESTURES]
    w = np.array([NON_COMMAND_MOTIONS[n].weight for n in names])
    return NON_COMMAND_MOTIONS[names[int(rng.choice(len(names), p=w / w.sum()))]]
