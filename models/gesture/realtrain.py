"""Real people's motion in the gesture training data: UTD-MHAD training subjects s1-s5 only.

Every clip of the training subjects (:data:`models.gesture.real.TRAIN_SUBJECTS`, all 27
actions) becomes training windows: a3 "right hand wave" as ``right_hand_wave``, a23
"walking in place" as ``walking`` and every other action as ``other``, the open-set class
(:data:`agribot.gestures.NON_COMMAND`). The evaluation subjects s6-s8 and all of UTKinect
are never read here.

Each clip is used ``copies`` times, each copy a new random view of the same real motion as
the robot would see it (random stream ``[seed, 8, action, subject, trial, copy]``):

- body scale ×0.72-1.12 about the floor point under the pelvis (children to tall adults);
- tempo ×0.8-1.25 (the clip resampled to 10 Hz at a stretched time base; ``tempo`` sets
  another range);
- optionally (``arm_yaw`` / ``arm_lift`` [deg], off by default) each arm's style: the whole
  arm turned about the vertical through its shoulder (a wave swept further in front of the
  body or further back) and raised or lowered in the body's frontal plane (a wave at shoulder
  height as well as above the head; issue 15 item 3), by angles drawn per arm and per view,
  uniform within ±``arm_yaw`` and ±``arm_lift`` (:func:`restyled_arms`);
- placed 1.3-8 m in front of the robot (half the copies nearer than 4 m) at a bearing inside
  the field of view, facing the robot turned by ±60°;
- seen through the simulated RGB-D camera (:func:`agribot.sim.camera.view_through_camera`):
  a random camera height, pitch and lens and random pixel/depth noise and dropouts, as the
  synthetic clips are (:mod:`models.gesture.synth`).

The view holds the clip's first frame for :data:`REST_S` before it and its last frame after
it (with a centimetre of postural sway), as a person stands before and after a movement.
Windows: 1 s at 10 Hz every ``stride`` samples, labelled by the arm motion in them (the true
wrist speed relative to the pelvis, before the camera, mean over the window): at most
:data:`STILL_M_S` -> ``standing`` (real people standing still are not ``other``), at least
:data:`MOVING_M_S` -> the clip's class, in between left out; unreadable windows dropped, and
of the standing windows only :data:`STILL_KEEP` kept.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from agribot.core.skeleton import Joint
from agribot.gestures import IDLE_CLASSES, NON_COMMAND
from agribot.sim.camera import view_through_camera
from models.gesture.features import RATE_HZ, WINDOW_SAMPLES, arms_readable
from models.gesture.real import TRAIN_SUBJECTS, UTD_VOCABULARY, place, resample_to
from models.gesture.synth import HFOV_MARGIN, WindowSet, _camera_and_perception, _WindowParts
from models.realdata import data_root, load_utd_mhad, utd_mhad_files

SCALE_RANGE = (0.72, 1.12)
TEMPO_RANGE = (0.8, 1.25)
NEAR_M, FAR_M = (1.3, 4.0), (4.0, 8.0)
FACING_DEG = 60.0
REST_S = 1.2  # [s] the first / last frame held before / after the clip
SWAY_M = 0.01  # [m] postural sway amplitude while held
STILL_M_S = 0.2  # [m/s] mean wrist speed (relative to the pelvis) at most this: a standing window
MOVING_M_S = 0.5  # [m/s] at least this: a window of the clip's movement
STILL_KEEP = 0.3  # share of the standing windows kept (the held ends give many alike)
SUBJECT_OFFSET = 10_000  # real subject ids in a WindowSet: 10_000 + subject (apart from synthetic ids)
#: COCO-17 left/right joint pairs (eyes, ears, shoulders, elbows, wrists, hips, knees, ankles).
LR_PAIRS = ((1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (15, 16))
RIGHT_ARM = (Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST)
LEFT_ARM = (Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW, Joint.LEFT_WRIST)


class RealDataMissingError(FileNotFoundError):
    """The UTD-MHAD folder needed for real training windows is absent."""


def utd_label(action: int) -> str:
    """The vocabulary class a UTD-MHAD action trains (``other`` unless a vocabulary class)."""
    return UTD_VOCABULARY.get(action, NON_COMMAND)


def _finite_joints(frames: np.ndarray) -> np.ndarray:
    """(T, 17, 4) -> (T, 17, 3) with the joints Kinect lacks (eyes, ears) put at the head and any
    joint missing in a frame carried over from the nearest frame that has it."""
    xyz = np.array(frames[..., :3], dtype=np.float64)
    nose = xyz[:, Joint.NOSE]
    for j in (Joint.LEFT_EYE, Joint.RIGHT_EYE, Joint.LEFT_EAR, Joint.RIGHT_EAR):
        xyz[:, j] = nose
    for j in range(xyz.shape[1]):
        ok = np.isfinite(xyz[:, j]).all(-1)
        if ok.all() or not ok.any():
            continue
        idx = np.flatnonzero(ok)
        nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(xyz))), 0, len(idx) - 1)]
        xyz[~ok, j] = xyz[nearest[~ok], j]
    return xyz


def arm_motion(xyz: np.ndarray) -> np.ndarray:
    """Per-sample arm motion [m/s]: the faster wrist's speed relative to the pelvis, (T, 17, 3)
    at 10 Hz -> (T,) (the first sample repeats the second)."""
    pelvis = 0.5 * (xyz[:, Joint.LEFT_HIP] + xyz[:, Joint.RIGHT_HIP])
    wrists = xyz[:, [Joint.LEFT_WRIST, Joint.RIGHT_WRIST]] - pelvis[:, None]
    v = np.linalg.norm(np.diff(wrists, axis=0), axis=-1).max(axis=-1) * RATE_HZ
    return np.concatenate([v[:1], v]) if len(v) else np.zeros(len(xyz))


def _held(xyz: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` samples of the pose ``xyz`` (17, 3) with a slow sway of the whole body [m]."""
    t = np.arange(n) / RATE_HZ
    f, ph = float(rng.uniform(0.2, 0.5)), rng.uniform(0.0, 2.0 * np.pi, 2)
    sway = SWAY_M * np.stack([np.sin(2 * np.pi * f * t + ph[0]), np.sin(2 * np.pi * f * t + ph[1]),
                              np.zeros(n)], axis=-1)  # fmt: skip
    return xyz[None] + sway[:, None, :]


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation of vectors ``v`` (T, K, 3) about unit axes ``axis`` (T, 3) by ``angle`` [rad]."""
    k = axis[:, None, :]
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(k, v) * s + k * (k * v).sum(-1, keepdims=True) * (1.0 - c)


def restyled_arms(xyz: np.ndarray, yaw_deg: Sequence[float], lift_deg: Sequence[float]) -> np.ndarray:
    """Each arm's elbow and wrist turned about its shoulder: (T, 17, 3) robot frame [m] -> the same.

    ``yaw_deg`` / ``lift_deg``: (left, right) angles [deg]. Yaw turns the arm about the
    vertical through the shoulder, positive towards the body's front; lift turns it about the
    body's forward axis (horizontal, square to the shoulder line), positive raising the hand
    at the side. The body's axes are taken per frame from the shoulder line; segment lengths
    are kept."""
    out = np.array(xyz, dtype=np.float64, copy=True)
    line = out[:, Joint.LEFT_SHOULDER] - out[:, Joint.RIGHT_SHOULDER]
    line[:, 2] = 0.0
    lateral = line / np.maximum(np.linalg.norm(line, axis=-1, keepdims=True), 1e-6)  # right -> left
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), lateral.shape)
    forward = np.cross(lateral, up)  # the way the body faces
    for arm, yaw, lift, sign in ((LEFT_ARM, yaw_deg[0], lift_deg[0], 1.0),
                                 (RIGHT_ARM, yaw_deg[1], lift_deg[1], -1.0)):  # fmt: skip
        shoulder = out[:, arm[0]][:, None, :]
        rel = out[:, list(arm[1:])] - shoulder
        rel = _rotate(rel, forward, sign * math.radians(lift))
        rel = _rotate(rel, up, -sign * math.radians(yaw))
        out[:, list(arm[1:])] = shoulder + rel
    return out


def augmented_view(times: np.ndarray, frames: np.ndarray, rng: np.random.Generator,
                   arm_yaw: float = 0.0, arm_lift: float = 0.0,
                   style_rng: np.random.Generator | None = None,
                   tempo: tuple[float, float] = TEMPO_RANGE) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """One random robot's-eye view (module docstring) of a real clip: ``times`` (N,) [s],
    ``frames`` (N, 17, 4) robot frame (:meth:`models.realdata.Recording.coco_robot`) ->
    (perceived frames (T, 17, 4) at 10 Hz, true arm motion (T,) [m/s]), the clip held still
    for :data:`REST_S` at either end. ``arm_yaw`` / ``arm_lift`` [deg]: the arms' style drawn
    from ``style_rng`` (:func:`restyled_arms`; 0: the arms as recorded, ``rng``'s draws unchanged).
    ``tempo``: the range of the speed-up factor (> 1: faster than recorded)."""
    speed = float(rng.uniform(*tempo))
    _, grid = resample_to(np.asarray(times) / speed, frames)
    xyz = _finite_joints(grid)
    if not np.isfinite(xyz).all():
        return np.empty((0, 17, 4)), np.empty(0)
    if arm_yaw > 0.0 or arm_lift > 0.0:
        draw = style_rng if style_rng is not None else rng
        yaw, lift = draw.uniform(-arm_yaw, arm_yaw, 2), draw.uniform(-arm_lift, arm_lift, 2)
        xyz = restyled_arms(xyz, yaw, lift)
    rest = round(REST_S * RATE_HZ)
    xyz = np.concatenate([_held(xyz[0], rest, rng), xyz, _held(xyz[-1], rest, rng)])
    ankles = xyz[:, [Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE], 2]
    floor = float(np.min(ankles)) - 0.08  # ankle joints sit about 8 cm above the floor
    pelvis = 0.5 * (xyz[:, Joint.LEFT_HIP] + xyz[:, Joint.RIGHT_HIP])
    origin = np.array([*np.median(pelvis[:, :2], axis=0), floor])
    xyz = (xyz - origin) * float(rng.uniform(*SCALE_RANGE))
    xyz[..., :2] += origin[:2]
    dist = float(rng.uniform(*NEAR_M) if rng.random() < 0.5 else rng.uniform(*FAR_M))
    camera, perception = _camera_and_perception(rng)
    placed = np.concatenate([xyz, np.ones((*xyz.shape[:2], 1))], axis=-1)
    placed = place(placed, dist, float(rng.uniform(-FACING_DEG, FACING_DEG)))[..., :3]
    bearing = float(rng.uniform(-1.0, 1.0)) * math.atan(camera.cx / camera.fx) * HFOV_MARGIN
    c, s = math.cos(bearing), math.sin(bearing)
    rotated = placed.copy()
    rotated[..., 0] = c * placed[..., 0] - s * placed[..., 1]
    rotated[..., 1] = s * placed[..., 0] + c * placed[..., 1]
    return view_through_camera(rotated, camera, perception, rng, None), arm_motion(xyz)


BOTH_LAG = 1  # [samples at 30 Hz] the mirrored arm trails the real one a little


def _midline(frames: np.ndarray) -> np.ndarray:
    """Per-frame y [m] of the body's midline (between the shoulders). (T, 17, 4) -> (T, 1)."""
    return 0.5 * (frames[:, Joint.LEFT_SHOULDER, 1] + frames[:, Joint.RIGHT_SHOULDER, 1])[:, None]


def mirrored(frames: np.ndarray) -> np.ndarray:
    """The whole body mirrored about its sagittal plane (a person facing the sensor): y about
    the shoulders' midline, left and right joints swapped. A real right-hand wave becomes a
    real left-hand wave. (T, 17, 4) robot frame -> the same shape."""
    out = np.array(frames, dtype=np.float64, copy=True)
    out[..., 1] = 2.0 * _midline(frames) - frames[..., 1]
    for a, b in LR_PAIRS:
        out[:, [a, b]] = out[:, [b, a]]
    return out


def both_arms(frames: np.ndarray) -> np.ndarray:
    """The right arm's movement copied, mirrored, onto the left arm (trailing by
    :data:`BOTH_LAG` frames): a real right-hand wave becomes a real both-hands wave."""
    out = np.array(frames, dtype=np.float64, copy=True)
    src = np.concatenate([frames[:1].repeat(BOTH_LAG, 0), frames[:-BOTH_LAG]]) if BOTH_LAG else frames
    mid = _midline(src)
    for left, right in zip(LEFT_ARM, RIGHT_ARM, strict=True):
        out[:, left] = src[:, right]
        out[:, left, 1] = 2.0 * mid[:, 0] - src[:, right, 1]
    return out


#: Command classes made from a real right-hand wave (the only real command in the training data).
WAVE_VARIANTS = {"right_hand_wave": None, "left_hand_wave": mirrored, "both_hands_wave": both_arms}


def real_windows(classes: Sequence[str], seed: int, copies: int = 4, stride: int = 2,
                 root: str | os.PathLike[str] | None = None,
                 subjects: Sequence[int] = TRAIN_SUBJECTS, command_factor: int = 1,
                 hidden_low: bool = True, arm_yaw: float = 0.0, arm_lift: float = 0.0,
                 arm_style_for: str = "all", tempo: tuple[float, float] = TEMPO_RANGE) -> WindowSet:  # fmt: skip
    """Training windows from the real UTD-MHAD clips of ``subjects`` (module docstring;
    ``arm_yaw`` / ``arm_lift`` [deg]: the arm-style ranges, 0: off; ``arm_style_for``: the clips
    restyled, ``"all"`` or only the non-command motion, ``"other"``; ``tempo``: the views' speed-up range).

    A clip of a command class (the real right-hand waves: 20 clips against 500 of other motion)
    gets ``copies * command_factor`` views.

    Raises :class:`RealDataMissingError` when the folder is absent. ``subjects`` must be
    training subjects (a :class:`ValueError` otherwise: s6-s8 are for evaluation only).
    Subject ids in the result are ``SUBJECT_OFFSET + subject``.
    """
    bad = sorted(set(subjects) - set(TRAIN_SUBJECTS))
    if bad:
        raise ValueError(f"UTD-MHAD subjects {bad} are evaluation-only; train on {TRAIN_SUBJECTS}")
    if arm_style_for not in ("all", NON_COMMAND):
        raise ValueError(f"arm_style_for must be 'all' or {NON_COMMAND!r}, not {arm_style_for!r}")
    folder = data_root(root) / "utd_mhad" / "Skeleton"
    if not folder.is_dir():
        raise RealDataMissingError(f"{folder}: UTD-MHAD skeletons not found (set --data or AGRIBOT_DATA, "
                                   f"or train without real data: --real-copies 0)")  # fmt: skip
    style = (arm_yaw, arm_lift)
    index = {c: i for i, c in enumerate(classes)}
    if "standing" not in index:
        raise ValueError("real training windows need the class 'standing' (a real person at rest)")
    standing = index["standing"]
    parts = _WindowParts()
    for a, s, t, path in utd_mhad_files(root):
        if s not in subjects:
            continue
        rec = load_utd_mhad(path)
        label = utd_label(a)
        variants = [(label, rec.coco_robot(), 0)]
        if label == "right_hand_wave":  # mirrored into the other wave commands
            variants = [(name, fn(variants[0][1]) if fn else variants[0][1], vi)
                        for vi, (name, fn) in enumerate(WAVE_VARIANTS.items())]  # fmt: skip
        for label, frames, vi in variants:
            if label in index:
                restyle = arm_style_for == "all" or label == NON_COMMAND
                _add_views(parts, rec.times, frames, label, index, standing, (seed, a, s, t, vi),
                           copies * (command_factor if label not in IDLE_CLASSES else 1), stride,
                           hidden_low, style if restyle else (0.0, 0.0), tempo)  # fmt: skip
    if not parts.feats:
        raise RealDataMissingError(f"{folder}: no UTD-MHAD clip of subjects {tuple(subjects)} found")
    f, y, sid, d, _ = parts.arrays()
    return WindowSet(f, y, sid, d, tuple(classes))


def _add_views(parts: _WindowParts, times: np.ndarray, frames: np.ndarray, label: str, index: dict[str, int],
               standing: int, key: tuple[int, ...], n_views: int, stride: int,
               hidden_low: bool = True, arm_style: tuple[float, float] = (0.0, 0.0),
               tempo: tuple[float, float] = TEMPO_RANGE) -> None:  # fmt: skip
    """``n_views`` random views of one real clip, windowed and labelled by arm motion, into ``parts``
    (``arm_style``: the (yaw, lift) ranges [deg] of :func:`augmented_view`, drawn from a stream of
    their own so the views' other draws are those without them)."""
    seed, a, s, t, vi = key
    T = WINDOW_SAMPLES
    for k in range(n_views):
        rng_key = [seed, 8, a, s, t, k] if vi == 0 else [seed, 8, a, s, t, k, vi]
        view, motion = augmented_view(times, frames, np.random.default_rng(rng_key), *arm_style,
                                      style_rng=np.random.default_rng([*rng_key, 10]), tempo=tempo)  # fmt: skip
        starts = np.arange(0, len(view) - T + 1, stride)
        if not len(starts):
            continue
        energy = np.array([motion[i + 1:i + T].mean() for i in starts])
        ys = np.where(energy >= MOVING_M_S, index[label], np.where(energy <= STILL_M_S, standing, -1))
        windows = np.stack([view[i:i + T] for i in starts])
        thin = np.random.default_rng([*rng_key[:6], 9, vi]).random(len(ys)) < STILL_KEEP
        keep = arms_readable(windows, hidden_low) & (ys >= 0) & ((ys != standing) | thin)
        if keep.any():
            parts.add(windows[keep], ys[keep], SUBJECT_OFFSET + s)

