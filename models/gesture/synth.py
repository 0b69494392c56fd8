"""Labelled training clips for the gesture vocabulary, varied the way real people vary.

A *clip* is one person in front of the robot for a few seconds, at the runtime's 10 Hz,
seen through the simulated RGB-D camera (:func:`agribot.sim.camera.view_through_camera`:
pixel and depth noise, dropouts, out-of-frame joints, crop occlusion) and deprojected into
the robot frame, exactly as the runtime's recogniser receives it.

What varies (per *subject*, fixed for a person): body height 1.50-1.95 m and limb ratios
(±4 %), build, personal tempo, amplitude and hand-height habits, gait and postural sway.
Per *clip*: tempo (×0.6-1.7), amplitude, hand height, phase, tremor, facing angle to the
camera (±70°), distance (half the clips 1.2-4.5 m, where workers signal a following robot
and hands leave the image, half 1.5-10 m), bearing inside the field of view, camera height
(1.0-1.8 m), pitch (0-28°) and lens (a third of clips wide-angle, fx 380-615 px),
perception noise (pixel 0.5-3 px, depth 0.4-2 cm at 1 m, dropout 0-8 %), a foliage box
hiding the lower body in 30 % of clips, and the real onset: idle -> movement -> idle.

Classes: every registered gesture with a motion is synthesised by
:func:`agribot.gestures.gesture_posture`; ``walking`` by the gait model; ``standing`` is
every stationary non-signalling behaviour: relaxed standing with sway, hands on hips,
arms crossed, hands behind the back, touching the face, a hand to the head or hat
(scratching, wiping the brow), reaching forward to a crate or branch at chest height,
holding a crate, turning on the spot, and the harvest and loading postures of seed 000
(a worker at work is not signalling): the hard negatives of the command classes.

Windows (1 s at 10 Hz) are labelled from the gesture envelope: the gesture when at least
half its samples are in the movement, the idle class when at most a fifth are or when the
movement has been released before the window's last ``RELEASED_SAMPLES`` samples (the tail
of a gesture is not another gesture), and left out of training otherwise (an onset is
neither).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from agribot.core.body import Body, BodyDims, Posture, body_to_world
from agribot.core.world import Box, Occluders
from agribot.gestures import (
    GESTURES,
    IDLE_CLASSES,
    NON_COMMAND,
    GestureSpec,
    gesture_posture,
    sample_gesture_style,
)
from agribot.mission import Camera, Perception
from agribot.sim.activities import (
    ActivityStyle,
    blend_postures,
    carry_posture,
    harvest_posture,
    loading_posture,
)
from agribot.sim.camera import view_through_camera
from agribot.sim.locomotion import GaitStyle, idle_posture, walking_posture
from agribot.sim.nocommand import NonCommandMotion, sample_non_command
from models.gesture.features import RATE_HZ, WINDOW_SAMPLES

POSITIVE_FRACTION = 0.5  # window samples in the movement needed to call it the gesture
IDLE_FRACTION = 0.2  # at most this many and the window is the idle class
RELEASED_SAMPLES = 3  # a window whose last samples are all out of the movement is idle
NEAR_FRACTION = 0.5  # clips placed near the robot (1.2-4.5 m)
WIDE_LENS_FRACTION = 0.33  # clips seen through a wide-angle lens
IDLE_BALANCE = {"standing": 6, "walking": 2, "other": 2}  # idle windows kept per window of a command class
HFOV_MARGIN = 0.8  # keep people inside this fraction of the horizontal half field of view


@dataclass(frozen=True)
class Subject:
    """One synthetic person: body and personal habits."""

    dims: BodyDims
    tempo: float  # personal tempo factor
    amplitude: float  # personal amplitude factor
    hand_height: float  # personal hand-height offset [m]
    gait: GaitStyle
    sway: float


def sample_subject(rng: np.random.Generator) -> Subject:
    """A random adult (design.md "Facts for believable synthetic people")."""
    height = float(rng.uniform(1.50, 1.95))
    dims = BodyDims.from_height(height, float(rng.uniform(0.85, 1.2)), rng, jitter=0.04)
    return Subject(
        dims=dims,
        tempo=float(np.exp(rng.normal(0.0, 0.15))),
        amplitude=float(np.exp(rng.normal(0.0, 0.15))),
        hand_height=float(rng.normal(0.0, 0.05)),
        gait=GaitStyle(cadence=float(rng.uniform(1.6, 2.0)), arm_swing=float(rng.uniform(0.4, 1.4)),
                       lift=float(rng.uniform(0.04, 0.1))),
        sway=float(rng.uniform(0.3, 2.0)),
    )


@dataclass(frozen=True)
class Clip:
    """A perceived clip: ``frames`` (T, 17, 4) robot frame, ``times`` (T,) [s], the class
    performed (``label``), the idle class around it (``idle_label``) and the movement
    envelope per frame (T,) in [0, 1] (1 throughout for idle classes)."""

    frames: np.ndarray
    times: np.ndarray
    label: str
    idle_label: str
    envelope: np.ndarray
    subject: int


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _placement(rng: np.random.Generator, camera: Camera, walking: bool) -> tuple[float, float, float]:
    """(x, y, heading) in the robot frame: 1.2-10 m away, in view, facing the camera ±70°."""
    dist = float(rng.uniform(1.2, 4.5) if rng.random() < NEAR_FRACTION else rng.uniform(1.5, 10.0))
    half_fov = math.atan(camera.cx / camera.fx) * HFOV_MARGIN
    bearing = float(rng.uniform(-half_fov, half_fov))
    if walking:
        heading = float(rng.uniform(-math.pi, math.pi))
    else:
        heading = bearing + math.pi + math.radians(float(rng.uniform(-70.0, 70.0)))
    return dist * math.cos(bearing), dist * math.sin(bearing), heading


def _camera_and_perception(rng: np.random.Generator) -> tuple[Camera, Perception]:
    f = float(rng.uniform(380.0, 615.0)) if rng.random() < WIDE_LENS_FRACTION else 615.0
    camera = Camera(height=float(rng.uniform(1.0, 1.8)), pitch_deg=float(rng.uniform(0.0, 28.0)), fx=f, fy=f)
    perception = Perception(
        pixel_sigma=float(rng.uniform(0.5, 3.0)),
        depth_sigma=float(rng.uniform(0.004, 0.02)),
        joint_dropout=float(rng.uniform(0.0, 0.08)),
    )
    return camera, perception


def _foliage(rng: np.random.Generator, x: float, y: float) -> Occluders | None:
    """A foliage box between the robot and the person hiding the lower body, or None."""
    if rng.random() >= 0.3:
        return None
    dist = math.hypot(x, y)
    gap = float(rng.uniform(0.3, 1.0))
    cx, cy = x * (1 - gap / dist), y * (1 - gap / dist)
    yaw = math.atan2(y, x) + math.pi / 2
    box = Box(cx, cy, float(rng.uniform(1.0, 3.0)), 0.4, float(rng.uniform(0.5, 1.2)), yaw, solid=False)
    return Occluders([box])


STANDING_KINDS = ("relaxed", "hips", "crossed", "behind", "face", "carry", "harvest", "loading",
                  "head", "reach", "turn")
STANDING_WEIGHTS = (0.2, 0.06, 0.06, 0.05, 0.08, 0.08, 0.2, 0.08, 0.07, 0.07, 0.05)


def _standing_posture(kind: str, t: float, subj: Subject, rng_vals: dict[str, float]) -> Posture:
    d = subj.dims
    a = d.arm_length
    base = idle_posture(t, d, subj.sway)
    if kind == "relaxed":
        return base
    if kind == "hips":
        return base.with_(left_hand=(-0.05 * a, 0.22 * a, -0.62 * a),
                          right_hand=(-0.05 * a, -0.22 * a, -0.62 * a),
                          elbow_pole_left=(-0.3, 1.0, 0.0), elbow_pole_right=(-0.3, -1.0, 0.0))  # fmt: skip
    if kind == "crossed":
        return base.with_(left_hand=(0.3 * a, -0.35 * a, -0.45 * a),
                          right_hand=(0.3 * a, 0.35 * a, -0.5 * a),
                          elbow_pole_left=(0.2, 1.0, -0.5), elbow_pole_right=(0.2, -1.0, -0.5))  # fmt: skip
    if kind == "behind":
        return base.with_(left_hand=(-0.3 * a, -0.15 * a, -0.75 * a),
                          right_hand=(-0.3 * a, 0.15 * a, -0.75 * a))  # fmt: skip
    if kind == "face":  # one hand briefly to the face or hat, then back
        w = float(_smoothstep(np.array((t - rng_vals["t0"]) / 0.4)))
        w *= float(_smoothstep(np.array((rng_vals["t0"] + rng_vals["dur"] - t) / 0.4)))
        inward = -0.25 * a  # towards the midline, from the left shoulder
        target = (0.22 * a, inward, 0.25 * a)
        hang = (0.0, 0.0, -0.97 * a)
        hand = (hang[0] + w * (target[0] - hang[0]), w * target[1], hang[2] + w * (target[2] - hang[2]))
        if rng_vals["side"] > 0:
            return base.with_(left_hand=hand, elbow_pole_left=(-0.2, 1.0, -0.8))
        return base.with_(right_hand=(hand[0], -hand[1], hand[2]), elbow_pole_right=(-0.2, -1.0, -0.8))
    if kind in ("head", "reach"):  # one hand briefly to the head / forward to a crate, then back
        w = float(_smoothstep(np.array((t - rng_vals["t0"]) / 0.4)))
        w *= float(_smoothstep(np.array((rng_vals["t0"] + rng_vals["dur"] - t) / 0.4)))
        if kind == "head":  # top or side of the head, scratching: small fast rubbing
            rub = 0.03 * a * math.sin(2.0 * math.pi * 3.0 * t)
            target = (0.1 * a, -0.15 * a + rub, 0.55 * a + 0.1 * a * rng_vals["crop"])
        else:  # forward at waist to chest height, as if taking a crate or a branch
            target = (0.75 * a, 0.05 * a, -0.35 * a + 0.6 * a * rng_vals["crop"])
        hang = (0.0, 0.0, -0.97 * a)
        hand = tuple(h + w * (g - h) for h, g in zip(hang, target, strict=True))
        pole = (-0.2, 1.0, -0.8) if kind == "head" else (-0.3, 1.0, -1.0)
        if rng_vals["side"] > 0:
            return base.with_(left_hand=hand, elbow_pole_left=pole)
        return base.with_(right_hand=(hand[0], -hand[1], hand[2]), elbow_pole_right=(pole[0], -pole[1], pole[2]))
    if kind == "turn":  # turning on the spot is a heading change (see ``_heading_offset``)
        return base
    if kind == "carry":
        return blend_postures(base, carry_posture(d), 1.0, d)
    style = ActivityStyle(tempo=rng_vals["tempo"], reach=rng_vals["reach"],
                          crop_height=rng_vals["crop"], phase=rng_vals["phase"])  # fmt: skip
    if kind == "harvest":
        posture = ("standing", "semi_squat", "crouch")[int(rng_vals["posture"])]
        return harvest_posture(posture, rng_vals["side"], t, d, style)
    if kind == "loading":
        return loading_posture(t, d, style)
    raise ValueError(f"unknown standing kind {kind!r}")


def _heading_offset(t: float, vals: dict[str, float]) -> float:
    """Turning on the spot: 90-180° to ``side`` over ``dur`` seconds from ``t0`` [rad]."""
    w = float(_smoothstep(np.array((t - vals["t0"]) / max(vals["dur"], 0.3))))
    return vals["side"] * math.radians(90.0 + 225.0 * (vals["reach"] - 0.8)) * w


def make_clip(label: str, rng: np.random.Generator, subject: Subject, subject_id: int = 0,
              perception: Perception | None = None, camera: Camera | None = None,
              standing_kind: str | None = None, hold_s: float | None = None,
              facing_deg: float | None = None) -> Clip:  # fmt: skip
    """One perceived clip of class ``label`` performed by ``subject``.

    ``label`` ``other`` (:data:`agribot.gestures.NON_COMMAND`) performs a movement drawn from
    the non-command library (:mod:`agribot.sim.nocommand`). ``hold_s`` [s] fixes how long a
    movement is held (default 0.8-3 s drawn); ``facing_deg`` fixes the person's facing
    relative to the camera (0: facing it; default ±70° drawn).

    ``perception``/``camera`` fix the sensor (evaluation at default noise); by default both
    are sampled per clip. ``standing_kind`` (one of :data:`STANDING_KINDS`, ``standing``
    only) fixes the behaviour instead of drawing it with :data:`STANDING_WEIGHTS`.
    Shape of ``frames``: (T, 17, 4), T = duration x 10 Hz.
    """
    if standing_kind is not None and (label != "standing" or standing_kind not in STANDING_KINDS):
        raise ValueError(f"standing_kind {standing_kind!r} needs label 'standing' and one of {STANDING_KINDS}")
    spec = GESTURES[label]
    cam_s, per_s = _camera_and_perception(rng)
    camera = camera or cam_s
    perception = perception or per_s
    body = Body(subject.dims)
    walking = label == "walking"
    x, y, heading = _placement(rng, camera, walking)
    if facing_deg is not None and not walking:
        heading = math.atan2(y, x) + math.pi + math.radians(facing_deg)
    dt = 1.0 / RATE_HZ
    t_offset = float(rng.uniform(0.0, 5.0))

    motion_spec: GestureSpec | None = spec if spec.motion is not None else None
    if label == NON_COMMAND:
        motion_spec = _motion_spec(sample_non_command(rng))
    if motion_spec is not None:
        pre, onset = float(rng.uniform(0.3, 1.5)), float(rng.uniform(0.15, 0.45))
        hold, release = float(rng.uniform(0.8, 3.0)), float(rng.uniform(0.15, 0.45))
        if hold_s is not None:
            hold = hold_s
        post = float(rng.uniform(0.2, 1.2))
        duration = pre + onset + hold + release + post
        times = np.arange(0.0, duration, dt)
        env = _smoothstep((times - pre) / onset) * _smoothstep((pre + onset + hold + release - times) / release)
        style = sample_gesture_style(rng, subject.tempo, subject.amplitude, subject.hand_height)
        postures = [
            gesture_posture(motion_spec, max(0.0, float(t) - pre), style, subject.dims, float(e),
                            idle_posture(float(t) + t_offset, subject.dims, subject.sway))
            for t, e in zip(times, env, strict=True)
        ]
        world = np.stack([body_to_world(body.joints(p), x, y, heading) for p in postures])
        idle_label = "standing"
    elif walking:
        duration = float(rng.uniform(2.0, 5.0))
        times = np.arange(0.0, duration, dt)
        speed = float(rng.uniform(0.35, 1.5))
        carrying = rng.random() < 0.2
        rate = 2.0 * math.pi * subject.gait.cadence / 2.0
        phase0 = float(rng.uniform(0.0, 2.0 * math.pi))
        frames = []
        for t in times:
            p = walking_posture(phase0 + rate * float(t), speed, subject.dims, subject.gait)
            if carrying:
                c = carry_posture(subject.dims)
                p = p.with_(left_hand=c.left_hand, right_hand=c.right_hand,
                            elbow_pole_left=c.elbow_pole_left, elbow_pole_right=c.elbow_pole_right)  # fmt: skip
            px = x + speed * float(t) * math.cos(heading)
            py = y + speed * float(t) * math.sin(heading)
            frames.append(body_to_world(body.joints(p), px, py, heading))
        world = np.stack(frames)
        env = np.ones(len(times))
        idle_label = "walking"
    elif label == "standing":
        duration = float(rng.uniform(2.0, 5.0))
        times = np.arange(0.0, duration, dt)
        kind = standing_kind or STANDING_KINDS[int(rng.choice(len(STANDING_KINDS), p=STANDING_WEIGHTS))]
        vals = {
            "t0": float(rng.uniform(0.0, duration - 0.8)), "dur": float(rng.uniform(0.8, 2.0)),
            "side": float(rng.choice([-1.0, 1.0])), "tempo": float(rng.uniform(0.5, 1.3)),
            "reach": float(rng.uniform(0.8, 1.2)), "crop": float(rng.normal(0.0, 0.12)),
            "phase": float(rng.uniform(0.0, 2.0 * math.pi)), "posture": float(rng.integers(0, 3)),
        }  # fmt: skip
        world = np.stack([
            body_to_world(body.joints(_standing_posture(kind, float(t) + t_offset, subject, vals)),
                          x, y, heading + (_heading_offset(float(t), vals) if kind == "turn" else 0.0))
            for t in times
        ])  # fmt: skip
        env = np.ones(len(times))
        idle_label = "standing"
    else:
        raise ValueError(f"gesture {label!r} has no motion and is not a known idle class")

    occluders = _foliage(rng, x, y)
    frames = view_through_camera(world, camera, perception, rng, occluders)
    return Clip(frames, times, label, idle_label, env, subject_id)


def _motion_spec(m: NonCommandMotion) -> GestureSpec:
    """A non-command movement as an (unregistered) gesture spec for :func:`gesture_posture`."""
    return GestureSpec(m.name, None, m.motion, m.name, elbow_pole_left=m.elbow_pole_left,
                       elbow_pole_right=m.elbow_pole_right)  # fmt: skip


def clip_windows(clip: Clip, stride: int = 2) -> tuple[np.ndarray, list[str | None]]:
    """Every ``stride``-th 1 s window of a clip and its label (None: ambiguous onset).

    Shape: (W, T, 17, 4) windows at 10 Hz, T = ``WINDOW_SAMPLES``.
    """
    T = WINDOW_SAMPLES
    n = len(clip.times) - T + 1
    if n <= 0:
        return np.empty((0, T, 17, 4)), []
    starts = np.arange(0, n, stride)
    windows = np.stack([clip.frames[s:s + T] for s in starts])
    labels: list[str | None] = []
    for s in starts:
        if clip.label in IDLE_CLASSES and clip.label != NON_COMMAND:  # no movement envelope
            labels.append(clip.label)
            continue
        inside = clip.envelope[s:s + T] > 0.5
        frac = float(np.mean(inside))
        released = bool(inside.any()) and not inside[-RELEASED_SAMPLES:].any()  # a tail, not an onset
        if frac >= POSITIVE_FRACTION:
            labels.append(clip.label)
        elif frac <= IDLE_FRACTION or released:
            labels.append(clip.idle_label)
        else:
            labels.append(None)
    return windows, labels


@dataclass(frozen=True)
class WindowSet:
    """Labelled windows: ``features`` (N, T, F) float32 (:func:`window_features`),
    ``labels`` (N,) class indices into ``classes``, ``subjects`` (N,) subject ids (for
    subject-wise splits), ``distance`` (N,) metres to the person, and the raw ``windows``
    (N, T, 17, 4) when asked for."""

    features: np.ndarray
    labels: np.ndarray
    subjects: np.ndarray
    distance: np.ndarray
    classes: tuple[str, ...]
    windows: np.ndarray | None = None


SPLIT_STREAMS = {"train": 1, "test": 2}
LEAD_IN_S = 1.0  # [s] a command clip's first frame held before it, so a full window exists at the onset
ATTEMPT_HOLD_S = 2.0  # [s] a command attempt holds the gesture this long (issue 15)
OBEY_WITHIN_S = 3.0  # [s] and is obeyed when its command fires this soon after the movement starts


def command_clip_frames(label: str, rng: np.random.Generator, subjects: Sequence[Subject],
                        hold_s: float | None = None, facing_deg: float | None = None) -> np.ndarray:  # fmt: skip
    """A clip of ``label`` by one of ``subjects`` (drawn from ``rng``) at the default sensor, after a
    ``LEAD_IN_S`` lead-in of its first frame: (T, 17, 4) at ``RATE_HZ``, as the detection figures of
    calibration and evaluation stream it. ``hold_s``/``facing_deg``: see :func:`make_clip`; the
    movement starts after ``LEAD_IN_S`` plus the clip's own 0.3-1.5 s idle start."""
    return command_attempt(label, rng, subjects, hold_s, facing_deg)[0]


def command_attempt(label: str, rng: np.random.Generator, subjects: Sequence[Subject], hold_s: float | None = None,
                    facing_deg: float | None = None) -> tuple[np.ndarray, float]:  # fmt: skip
    """:func:`command_clip_frames` and the time [s] from the stream's start at which the
    movement begins (its envelope leaves zero): an attempt is obeyed when its command fires
    within 3 s of it."""
    sid = int(rng.integers(0, len(subjects)))
    clip = make_clip(label, rng, subjects[sid], sid, Perception(), Camera(), hold_s=hold_s, facing_deg=facing_deg)
    lead = round(LEAD_IN_S * RATE_HZ)
    moving = np.flatnonzero(clip.envelope > 1e-3)
    onset = LEAD_IN_S + (float(clip.times[moving[0]]) if len(moving) else 0.0)
    return np.concatenate([np.repeat(clip.frames[:1], lead, axis=0), clip.frames]), onset


@dataclass
class _WindowParts:
    """Readable windows collected clip by clip: features, class indices, subject ids, distances, windows."""

    keep_windows: bool = False
    feats: list[np.ndarray] = field(default_factory=list)
    ys: list[np.ndarray] = field(default_factory=list)
    sids: list[np.ndarray] = field(default_factory=list)
    dists: list[np.ndarray] = field(default_factory=list)
    raws: list[np.ndarray] = field(default_factory=list)

    def add(self, windows: np.ndarray, ys: np.ndarray, sid: int) -> None:
        """Add ``windows`` (W, T, 17, 4) with class indices ``ys`` (W,) of subject ``sid``; the caller
        has dropped unreadable ones. Distance: median horizontal shoulder distance [m] per window."""
        from models.gesture.features import window_features

        self.feats.append(window_features(windows).astype(np.float32))
        self.ys.append(ys)
        self.sids.append(np.full(len(windows), sid))
        with np.errstate(invalid="ignore"):
            self.dists.append(np.nanmedian(np.linalg.norm(windows[:, :, 5:7, :2], axis=-1), axis=(1, 2)))
        if self.keep_windows:
            self.raws.append(windows.astype(np.float32))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Features, labels, subject ids, distances, windows (None unless kept), concatenated."""
        cat = np.concatenate
        raws = cat(self.raws) if self.keep_windows else None
        return cat(self.feats), cat(self.ys), cat(self.sids), cat(self.dists), raws


def build_windows(
    classes: Sequence[str],
    clips_per_class: int,
    seed: int,
    split: str = "train",
    n_subjects: int = 40,
    stride: int = 2,
    perception: Perception | None = None,
    camera: Camera | None = None,
    balance: bool = True,
    keep_windows: bool = False,
    stream_seconds: float = 0.0,
    hard_negative_clips: int = 0,
    hidden_low: bool = True,
) -> WindowSet:
    """Generate a balanced labelled window set, deterministic in ``(seed, split)``.

    ``split`` picks disjoint synthetic people ("train" or "test"). Windows whose arms are
    unreadable (out of frame, occluded) are dropped, as the recogniser gives no gesture for
    them. ``stream_seconds`` adds that much of each :func:`idle_stream` kind per subject
    group (hard negatives with transitions between behaviours; windows whose samples are
    not all one label are left out). With ``balance`` every class keeps as many windows as
    the rarest one has, the idle classes :data:`IDLE_BALANCE` times that (standing covers
    the most behaviours, and idle windows are the hard negatives of every command).
    ``hard_negative_clips`` adds, after balancing, that many ``standing`` clips of each
    :data:`HARD_NEGATIVE_KINDS` behaviour (the look-alikes of commands; training only).
    ``hidden_low``: :func:`~models.gesture.features.arms_readable`'s rule for an elbow hidden low
    (the recogniser's default; training passes ``TrainConfig.hidden_arm_windows``).
    """
    from models.gesture.features import arms_readable

    stream = SPLIT_STREAMS[split]
    subjects = [sample_subject(np.random.default_rng([seed, stream, 0, i])) for i in range(n_subjects)]
    index = {c: i for i, c in enumerate(classes)}
    parts = _WindowParts(keep_windows)
    for ci, label in enumerate(classes):
        for k in range(clips_per_class):
            rng = np.random.default_rng([seed, stream, 1, ci, k])
            sid = int(rng.integers(0, n_subjects))
            clip = make_clip(label, rng, subjects[sid], sid, perception, camera)
            windows, labels = clip_windows(clip, stride)
            if not len(windows):
                continue
            keep = arms_readable(windows, hidden_low) & np.array([lab in index for lab in labels])
            if not keep.any():
                continue
            parts.add(windows[keep], np.array([index[lab] for lab, k_ in zip(labels, keep, strict=True) if k_]), sid)
    if stream_seconds > 0:
        for ki, kind in enumerate(STREAM_KINDS):
            for g in range(max(1, n_subjects // 4)):
                rng = np.random.default_rng([seed, stream, 3, ki, g])
                sid = int(rng.integers(0, n_subjects))
                cam, per = _camera_and_perception(rng)
                times, frames, labs = idle_stream(kind, stream_seconds, rng, subjects[sid], per, cam)
                T = WINDOW_SAMPLES
                starts = np.arange(0, len(times) - T + 1, stride)
                windows = np.stack([frames[i:i + T] for i in starts])
                wl = [labs[i] if len(set(labs[i:i + T])) == 1 else None for i in starts]
                keep = arms_readable(windows, hidden_low) & np.array([lab in index for lab in wl])
                if not keep.any():
                    continue
                parts.add(windows[keep], np.array([index[lab] for lab, k_ in zip(wl, keep, strict=True) if k_]), sid)
    f, y, s, d, w = parts.arrays()
    if balance:
        keep_rng = np.random.default_rng([seed, stream, 2])
        counts = np.bincount(y, minlength=len(classes))
        cap = int(counts[counts > 0].min())
        sel_parts = []
        for ci, c in enumerate(classes):
            idx = np.flatnonzero(y == ci)
            limit = IDLE_BALANCE.get(c, 1) * cap
            sel_parts.append(np.sort(keep_rng.permutation(idx)[:limit]))
        sel = np.concatenate(sel_parts)
        f, y, s, d = f[sel], y[sel], s[sel], d[sel]
        w = w[sel] if w is not None else None
    if hard_negative_clips > 0 and "standing" in index:
        extra = _hard_negative_windows(hard_negative_clips, seed, stream, subjects, index["standing"], stride,
                                       hidden_low)
        f, y, s, d = (np.concatenate([a, b]) for a, b in zip((f, y, s, d), extra[:4], strict=True))
        w = np.concatenate([w, extra[4]]) if w is not None else None
    return WindowSet(f, y, s, d, tuple(classes), w)


HARD_NEGATIVE_KINDS = ("head", "reach", "face")  # standing behaviours that look like commands


def _hard_negative_windows(n: int, seed: int, stream: int, subjects: Sequence[Subject], standing: int,
                           stride: int, hidden_low: bool = True) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Readable windows of ``n`` standing clips per :data:`HARD_NEGATIVE_KINDS` behaviour,
    random sensor per clip, from their own random stream ``[seed, stream, 5, kind, k]``.
    Returns features (W, T, F), labels (W,), subject ids (W,), distances (W,) [m], windows."""
    from models.gesture.features import arms_readable

    parts = _WindowParts(keep_windows=True)
    for ki, kind in enumerate(HARD_NEGATIVE_KINDS):
        for k in range(n):
            rng = np.random.default_rng([seed, stream, 5, ki, k])
            sid = int(rng.integers(0, len(subjects)))
            windows, _ = clip_windows(make_clip("standing", rng, subjects[sid], sid, standing_kind=kind), stride)
            if not len(windows):
                continue
            windows = windows[arms_readable(windows, hidden_low)]
            if len(windows):
                parts.add(windows, np.full(len(windows), standing), sid)
    return parts.arrays()


STREAM_KINDS = ("standing", "walking", "harvest", "gesticulate")


def _gesticulation(rng: np.random.Generator, subject: Subject, start: float, seg: float) -> object:
    """A posture function of time [s] for one non-command movement (:mod:`agribot.sim.nocommand`)
    performed from ``start`` for ``seg`` seconds, with a 0.2-0.4 s onset and release."""
    spec = _motion_spec(sample_non_command(rng))
    style = sample_gesture_style(rng, subject.tempo, subject.amplitude, subject.hand_height)
    ramp = float(rng.uniform(0.2, 0.4))
    t_offset = float(rng.uniform(0.0, 5.0))

    def posture(tt: float) -> Posture:
        u = tt - start
        env = float(_smoothstep(np.array(u / ramp)) * _smoothstep(np.array((seg - u) / ramp)))
        return gesture_posture(spec, max(u, 0.0), style, subject.dims, env,
                               idle_posture(tt + t_offset, subject.dims, subject.sway))  # fmt: skip

    return posture
_BLEND_S = 0.5  # [s] cross-fade between behaviours in a stream


def idle_stream(kind: str, duration: float, rng: np.random.Generator, subject: Subject,
                perception: Perception | None = None,
                camera: Camera | None = None) -> tuple[np.ndarray, np.ndarray, list[str]]:  # fmt: skip
    """A long continuous non-signalling sequence for measuring false commands.

    ``kind``: "standing" (relaxed, hands on hips, arms crossed, face touching, holding a
    crate, turning a little), "walking" (between random points 2-9 m away, with pauses) or
    "harvest" (seed 000 picking postures on either side, loading and carrying) or
    "gesticulate" (standing, and two times in three a movement of the non-command library
    for 2-6 s: throws, swipes, claps, pointing, stretching, picking, right-hand raises, ...).
    Behaviours last 3-20 s and cross-fade over 0.5 s. Returns (times (T,), frames
    (T, 17, 4), labels (T,): "walking" while walking, "other" during a non-command movement,
    else "standing") at 10 Hz as the default camera perceives them.
    """
    camera = camera or Camera()
    perception = perception or Perception()
    d = subject.dims
    body = Body(d)
    dt = 1.0 / RATE_HZ
    times = np.arange(0.0, duration, dt)
    x, y, heading = _placement(rng, camera, walking=False)
    half_fov = math.atan(camera.cx / camera.fx) * HFOV_MARGIN

    # A schedule of (start, end, posture function, (x0, y0, x1, y1), heading).
    schedule: list[tuple[float, float, object, tuple[float, float, float, float], float, str]] = []
    t = 0.0
    while t < duration:
        if kind == "walking" and rng.random() < 0.75:
            dist, bearing = float(rng.uniform(1.5, 9.0)), float(rng.uniform(-half_fov, half_fov))
            gx, gy = dist * math.cos(bearing), dist * math.sin(bearing)
            speed = float(rng.uniform(0.5, 1.4))
            length = max(math.hypot(gx - x, gy - y), 0.3)
            seg = length / speed
            heading = math.atan2(gy - y, gx - x)
            phase0 = float(rng.uniform(0, 2 * math.pi))
            rate = 2.0 * math.pi * subject.gait.cadence / 2.0

            def walk(tt: float, s0: float = t, sp: float = speed, p0: float = phase0,
                     r: float = rate) -> Posture:  # fmt: skip
                return walking_posture(p0 + r * (tt - s0), sp, d, subject.gait)

            schedule.append((t, t + seg, walk, (x, y, gx, gy), heading, "walking"))
            x, y = gx, gy
        else:
            seg = float(rng.uniform(3.0, 20.0 if kind != "walking" else 4.0))
            if kind == "gesticulate" and rng.random() < 0.65:
                seg = float(rng.uniform(2.0, 6.0))
                heading_here = math.atan2(-y, -x) + math.radians(float(rng.uniform(-60, 60)))
                schedule.append((t, t + seg, _gesticulation(rng, subject, t, seg), (x, y, x, y), heading_here,
                                 NON_COMMAND))  # fmt: skip
                t = schedule[-1][1]
                continue
            if kind == "harvest":
                sub = str(rng.choice(["harvest"] * 6 + ["loading", "carry", "reach", "head"]))
            else:
                sub = str(rng.choice(["relaxed", "relaxed", "hips", "crossed", "behind", "face", "carry",
                                      "head", "reach"]))  # the evaluation's streams: one of each
            vals = {
                "t0": t + float(rng.uniform(0.0, max(seg - 1.0, 0.1))),
                "dur": float(rng.uniform(0.8, 2.0)),
                "side": float(rng.choice([-1.0, 1.0])), "tempo": float(rng.uniform(0.5, 1.3)),
                "reach": float(rng.uniform(0.8, 1.2)), "crop": float(rng.normal(0.0, 0.12)),
                "phase": float(rng.uniform(0.0, 2.0 * math.pi)), "posture": float(rng.integers(0, 3)),
            }  # fmt: skip
            if kind != "walking":
                heading_here = math.atan2(-y, -x) + math.radians(float(rng.uniform(-60, 60)))
            else:
                heading_here = heading

            def still(tt: float, k: str = sub, v: dict[str, float] = vals) -> Posture:
                return _standing_posture(k, tt, subject, v)

            schedule.append((t, t + seg, still, (x, y, x, y), heading_here, "standing"))
        t = schedule[-1][1]

    world = np.empty((len(times), 17, 3))
    labels: list[str] = []
    k = 0
    for i, tt in enumerate(times):
        while schedule[k][1] <= tt and k < len(schedule) - 1:
            k += 1
        s0, s1, fn, (x0, y0, x1, y1), hd, lab = schedule[k]
        labels.append(lab)
        w = (tt - s0) / max(s1 - s0, 1e-6)
        px, py = x0 + w * (x1 - x0), y0 + w * (y1 - y0)
        posture = fn(float(tt))  # type: ignore[operator]
        if k > 0 and tt - s0 < _BLEND_S:
            prev = schedule[k - 1][2](float(tt))  # type: ignore[operator]
            posture = blend_postures(prev, posture, (tt - s0) / _BLEND_S, d)
            hd_prev = schedule[k - 1][4]
            hd = hd_prev + ((hd - hd_prev + math.pi) % (2 * math.pi) - math.pi) * (tt - s0) / _BLEND_S
        world[i] = body_to_world(body.joints(posture), px, py, hd)
    frames = view_through_camera(world, camera, perception, rng, None)
    return times, frames, labels
