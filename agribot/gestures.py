"""The gesture vocabulary: one registry naming each movement, its command and its motion.

Seed 002 §2.2 defines seven dynamic gestures plus standing and walking (situation
awareness). Each :class:`GestureSpec` says which robot command the gesture maps to by
default (a mission may remap) and how the movement is synthesised: a function from time
since the movement began to hand targets in the trunk frame (see
:class:`agribot.core.body.Posture`). The simulator animates workers with it and the
training-data generator samples it, so a new gesture is one :func:`register_gesture` call.

A fist cannot be seen in 17 COCO body joints. We define it as seed 002 Fig. 7b shows it:
the forearm is raised in front of the body and held still at about chest height, the upper
arm hanging; ``hand_shape="fist"`` records the hand keypoint a future hand model would add.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agribot.core.body import BodyDims, Posture
from agribot.core.vocabulary import COMMANDS, VocabularyError, is_command

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class GestureStyle:
    """How one person performs one repetition of a movement.

    ``tempo`` scales the gesture's nominal frequency (1.0 nominal), ``amplitude`` its
    excursion, ``hand_height`` shifts the hand up or down [m], ``phase`` [rad] offsets the
    oscillation, ``tremor`` [m] adds small hand jitter amplitude and ``reach`` (a fraction
    of the arm length) brings a waving hand forward towards the camera and down towards
    shoulder height, as many real people wave (UTD-MHAD a3 "right hand wave").
    """

    tempo: float = 1.0
    amplitude: float = 1.0
    hand_height: float = 0.0
    phase: float = 0.0
    tremor: float = 0.0
    reach: float = 0.0


def sample_gesture_style(
    rng: np.random.Generator, tempo: float = 1.0, amplitude: float = 1.0, hand_height: float = 0.0
) -> GestureStyle:
    """A random repetition's style around one person's habits.

    ``tempo``, ``amplitude`` and ``hand_height`` [m] are the person's own biases (1, 1, 0 for
    an average person); the repetition varies tempo ×0.6-1.7 (log-normal, σ 0.25),
    amplitude ×0.6-1.6, hand height by σ 6 cm, a forward reach of 0-0.5 arm lengths
    (a third of repetitions keep the hand in the body plane), and adds a random phase and
    tremor up to 1 cm. Real people differ in speed, height and amplitude by large factors
    (design.md); the reach follows the real UTD-MHAD waves (hand about shoulder height and
    0.6 arm lengths forward).
    """
    return GestureStyle(
        tempo=float(np.clip(tempo * np.exp(rng.normal(0.0, 0.25)), 0.55, 1.7)),
        amplitude=float(np.clip(amplitude * rng.uniform(0.6, 1.6), 0.45, 1.9)),
        hand_height=float(hand_height + rng.normal(0.0, 0.06)),
        phase=float(rng.uniform(0.0, 2.0 * math.pi)),
        tremor=float(rng.uniform(0.0, 0.01)),
        reach=float(0.0 if rng.random() < 0.33 else rng.uniform(0.0, 0.5)),
    )


HandTargets = tuple["Vec3 | None", "Vec3 | None"]
#: (t since movement onset [s], style, body dims) -> (left hand, right hand) trunk-frame targets
GestureMotion = Callable[[float, GestureStyle, BodyDims], HandTargets]


@dataclass(frozen=True)
class GestureSpec:
    """One movement of the vocabulary."""

    name: str
    command: str | None  # default robot command, None for situation-awareness classes
    motion: GestureMotion | None  # None: the class is produced by whole-body motion (walking)
    description: str
    hand_shape: str | None = None  # reserved for hand keypoints ("fist", "open")
    elbow_pole_left: Vec3 = (0.0, 1.0, -0.6)
    elbow_pole_right: Vec3 = (0.0, -1.0, -0.6)
    #: The arm ("left"/"right") whose wrist must swing side to side for a window to vote for this
    #: gesture (the swing check, :mod:`models.gesture.swing`); None: no such check.
    swing: str | None = None
    #: Both hands raised, one waving: read by rule where the network cannot read the window (an
    #: arm hidden behind someone: :func:`models.gesture.swing.overhead_wave`); the stop's gesture.
    overhead: bool = False


GESTURES: dict[str, GestureSpec] = {}
_SHIPPED: set[str] = set()  # the gestures registered below (seed 002's vocabulary)


def register_gesture(spec: GestureSpec) -> GestureSpec:
    """Add ``spec`` to the vocabulary; names are unique and its command must be registered
    (:func:`agribot.core.vocabulary.register_command`), else :class:`VocabularyError` names it."""
    if spec.name in GESTURES:
        raise ValueError(f"gesture {spec.name!r} is already registered")
    if spec.swing not in (None, "left", "right"):
        raise ValueError(f"gesture {spec.name!r}: swing must be 'left', 'right' or None, got {spec.swing!r}")
    if spec.command is not None and not is_command(spec.command):
        raise VocabularyError(f"gesture {spec.name!r} gives command {spec.command!r}, which is not registered "
                              f"(agribot.core.vocabulary.register_command first); registered: {', '.join(COMMANDS)}")
    GESTURES[spec.name] = spec
    return spec


def unregister_gesture(name: str) -> None:
    """Remove a gesture that a plugin or test registered (the shipped ones stay)."""
    if name in _SHIPPED:
        raise ValueError(f"gesture {name!r} is part of the shipped vocabulary and cannot be removed")
    if GESTURES.pop(name, None) is None:
        raise ValueError(f"gesture {name!r} is not registered")


def gesture(name: str) -> GestureSpec:
    """Look up a gesture by name, with a clear error listing the known ones."""
    try:
        return GESTURES[name]
    except KeyError:
        raise KeyError(
            f"unknown gesture {name!r}; known gestures: {', '.join(sorted(GESTURES))}"
        ) from None


def _osc(t: float, hz: float, style: GestureStyle) -> float:
    return math.sin(2.0 * math.pi * hz * style.tempo * t + style.phase)


def _mirror(v: Vec3 | None) -> Vec3 | None:
    return None if v is None else (v[0], -v[1], v[2])


def wave_hand(t: float, style: GestureStyle, d: BodyDims) -> Vec3:
    """A hand at or above the head swinging side to side at about 2 Hz (left side +y).

    ``style.reach`` moves the hand forward and down to about shoulder height (an arm held
    out towards the camera), the other common way of waving.
    """
    a = d.arm_length
    side = 0.22 * a + 0.16 * a * style.amplitude * _osc(t, 2.0, style)
    up = (0.72 - 1.3 * style.reach) * a + style.hand_height + 0.03 * a * _osc(t, 4.0, style)
    return ((0.12 + style.reach) * a, side, up)


def come_hand(t: float, style: GestureStyle, d: BodyDims) -> Vec3:
    """Beckoning: the forearm swings up towards the body about the elbow at about 1.4 Hz.

    The upper arm points forward and down, the elbow stays in front of the trunk, and the
    forearm sweeps from pointing forward (-10°) up towards the chest and face (about +60°,
    scaled by ``style.amplitude``), so the hand travels an arc in front of the chest.
    """
    a = d.arm_length
    s = 0.5 * (1.0 + _osc(t, 1.4, style))  # 0 .. 1
    elbow = (0.25 * a + style.reach * 0.3 * a, -0.08 * a, -0.42 * a + style.hand_height)
    phi = math.radians(-10.0 + 70.0 * min(style.amplitude, 1.4) * s)
    return (elbow[0] + d.forearm * math.cos(phi), elbow[1], elbow[2] + d.forearm * math.sin(phi))


def fist_hand(t: float, style: GestureStyle, d: BodyDims) -> Vec3:
    """Forearm raised in front and held still, fist at chest height (seed 002 Fig. 7b)."""
    a = d.arm_length
    jitter = style.tremor * _osc(t, 3.0, style)
    return (0.36 * a, 0.02 * a, -0.18 * a + style.hand_height + jitter)


def raise_hand(t: float, style: GestureStyle, d: BodyDims) -> Vec3:
    """Hand lifted above shoulder level and held, no side-to-side swing."""
    a = d.arm_length
    lift = min(1.0, t / 0.35)  # the upward motion itself takes about a third of a second
    up = -0.9 * a + lift * (1.75 * a * style.amplitude ** 0.3 + style.hand_height)
    return (0.18 * a, 0.10 * a, up)


def _left(motion: Callable[[float, GestureStyle, BodyDims], Vec3]) -> GestureMotion:
    return lambda t, s, d: (motion(t, s, d), None)


def _right(motion: Callable[[float, GestureStyle, BodyDims], Vec3]) -> GestureMotion:
    return lambda t, s, d: (None, _mirror(motion(t, s, d)))


def _both(motion: Callable[[float, GestureStyle, BodyDims], Vec3]) -> GestureMotion:
    def both(t: float, s: GestureStyle, d: BodyDims) -> HandTargets:
        left = motion(t, s, d)
        return left, _mirror(motion(t + 0.11, s, d))

    return both


register_gesture(GestureSpec("left_hand_wave", "lock", _left(wave_hand),
                             "left hand waved side to side at or above the head", swing="left"))
register_gesture(GestureSpec("left_hand_raise", "unlock", _left(raise_hand),
                             "left hand lifted above shoulder level and held"))
register_gesture(GestureSpec("left_hand_come", "follow", _left(come_hand),
                             "left forearm beckoning towards the chest",
                             elbow_pole_left=(-0.3, 1.0, -1.0)))
register_gesture(GestureSpec("left_fist", "pause", _left(fist_hand),
                             "left forearm raised in front and held still (fist)",
                             hand_shape="fist", elbow_pole_left=(-0.5, 0.4, -1.0)))
register_gesture(GestureSpec("right_hand_wave", "navigate", _right(wave_hand),
                             "right hand waved side to side at or above the head", swing="right"))
register_gesture(GestureSpec("right_fist", "return", _right(fist_hand),
                             "right forearm raised in front and held still (fist)",
                             hand_shape="fist", elbow_pole_right=(-0.5, -0.4, -1.0)))
register_gesture(GestureSpec("both_hands_wave", "emergency_stop", _both(wave_hand),
                             "both hands waved above the head", overhead=True))
register_gesture(GestureSpec("standing", None, None, "standing still, arms relaxed"))
register_gesture(GestureSpec("walking", None, None, "walking, arms swinging"))
#: The open-set class: any arm movement outside the vocabulary (throws, swipes, claps, pointing,
#: stretching, picking, the right-hand mirrors of left-hand commands, ...). Its motions are a
#: library of their own (:mod:`agribot.sim.nocommand`) plus real non-command motion in training.
NON_COMMAND = "other"
register_gesture(GestureSpec(NON_COMMAND, None, None, "an arm movement that is not a command"))

_SHIPPED.update(GESTURES)

#: Classes that carry no command: what a person does when not signalling.
IDLE_CLASSES: frozenset[str] = frozenset({"standing", "walking", NON_COMMAND})


def gesture_posture(
    name: str | GestureSpec, t: float, style: GestureStyle, dims: BodyDims, envelope: float, base: Posture
) -> Posture:
    """The posture ``t`` seconds into gesture ``name`` (or an unregistered movement's spec,
    such as a non-command motion) blended over ``base``.

    ``envelope`` in [0, 1] blends from the relaxed arm (0) to the full movement (1): the
    onset and release of a real gesture (idle -> movement -> idle).
    """
    spec = name if isinstance(name, GestureSpec) else gesture(name)
    if spec.motion is None:
        return base
    left, right = spec.motion(t, style, dims)
    hang: Vec3 = (0.0, 0.0, -0.97 * dims.arm_length)

    def blend(target: Vec3 | None) -> Vec3 | None:
        if target is None:
            return None
        w = min(max(envelope, 0.0), 1.0)
        return tuple(h + w * (g - h) for h, g in zip(hang, target, strict=True))  # type: ignore[return-value]

    return base.with_(
        left_hand=blend(left) if left is not None else base.left_hand,
        right_hand=blend(right) if right is not None else base.right_hand,
        elbow_pole_left=spec.elbow_pole_left if left is not None else base.elbow_pole_left,
        elbow_pole_right=spec.elbow_pole_right if right is not None else base.elbow_pole_right,
    )


def default_command_map() -> dict[str, str]:
    """Gesture name -> command for every registered gesture that carries one (seed 002)."""
    return {name: spec.command for name, spec in GESTURES.items() if spec.command is not None}
