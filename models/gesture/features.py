"""Gesture features: seed 002 §2.2.2 relative arm angles over a 1 s window, plus extras.

Pipeline for one person: skeleton frames (17, 4) in the robot frame, stamped in seconds ->
:func:`resample_window` (the 1 s movement window at ``RATE_HZ``) -> :func:`fill_gaps`
(per-joint linear interpolation across missing samples) -> :func:`window_features`
(per-sample features). Everything is vectorised over a leading batch axis.

Body frame per sample (mirror-aware: COCO left is the person's own left, whatever way the
person faces the camera): ``down`` = neck -> pelvis (the axial torso; straight down when both
hips are hidden), ``left`` = right shoulder -> left shoulder made orthogonal to ``down``,
``fwd`` = left x up. An arm's ``out`` is ``left`` for the left arm and ``-left`` for the right.

Seed 002 Fig. 4 names eight angles without formulas; ours, per arm (radians):

- torso ξ/ο: upper arm (shoulder -> elbow) against the torso ``down`` axis (arm elevation);
- shoulder κ/λ: upper arm against the shoulder line towards the neck;
- elbow θ/φ: interior elbow angle, upper arm against forearm (π = straight arm);
- chest μ/ν: shoulder -> wrist against the chest normal ``fwd`` (hand in front vs at the side).

Extras (``FEATURE_SETS["full"]``; measured by ``agribot eval gesture``'s ablation):

- the wrist in the body frame (fwd, out, up) / arm length;
- the wrist and elbow in the *view plane* (the plane facing the camera: horizontal
  perpendicular to the line of sight, and vertical) / arm length. Depth noise grows with
  distance squared (000 Eq 12 deprojection of a noisy depth), so at 5-10 m the 3D angles are
  noisy while the view plane stays accurate to a few centimetres;
- time derivatives of all the arm features above (angular and hand velocity) [1/s];
- whole body: body-centre speed across and along the line of sight [m/s] (a least-squares
  slope over the window, so depth noise averages out), torso pitch, knee angles, ankle
  spread across the view and in height / trunk length, and the fraction of leg joints seen;
- per sample, whether each elbow and wrist was seen (1) or filled in / missing (0): a wrist
  may leave the image (a hanging hand below the frame close to the robot, a raised hand
  above it), and the network learns what a missing wrist means from where the elbow is.

Readability (:func:`arms_readable`): both shoulders and at least one elbow must be seen in at
least ``MIN_ARM_VISIBLE`` of the samples, and the other elbow either as well or *hidden low*
(in the image at low confidence below its shoulder: crop foliage in front of a hanging arm);
wrists may be missing. A missing joint's features are zero and its ``seen_*`` flag says so.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from agribot.core.skeleton import NUM_JOINTS, Joint

WINDOW_S = 1.0  # seed 002 t_movement [s]
RATE_HZ = 10.0  # the runtime's tick rate; the window is resampled to it [Hz]
WINDOW_SAMPLES = round(WINDOW_S * RATE_HZ)  # T
MIN_JOINT_CONFIDENCE = 0.5  # below this a joint counts as missing (occluded, dropped)
MIN_ARM_VISIBLE = 0.6  # fraction of window samples each arm joint must be seen in
MAX_GAP_S = 0.25  # a window sample farther than this from any frame is missing [s]

#: The arm joints: both shoulders, elbows and wrists.
ARM_CHAIN: tuple[int, ...] = (
    Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.LEFT_ELBOW,
    Joint.RIGHT_ELBOW, Joint.LEFT_WRIST, Joint.RIGHT_WRIST,
)  # fmt: skip
#: The joints a gesture is read from: both shoulders and both elbows (one elbow may be hidden low,
#: :func:`arms_readable`).
REQUIRED_JOINTS: tuple[int, ...] = (
    Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.LEFT_ELBOW, Joint.RIGHT_ELBOW,
)  # fmt: skip
#: Joints whose per-sample visibility is a feature.
SEEN_JOINTS: tuple[int, ...] = (Joint.LEFT_ELBOW, Joint.RIGHT_ELBOW, Joint.LEFT_WRIST, Joint.RIGHT_WRIST)
LEG_JOINTS: tuple[int, ...] = (
    Joint.LEFT_KNEE, Joint.RIGHT_KNEE, Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE,
)  # fmt: skip

_ARM_NAMES = (
    "torso", "shoulder", "elbow", "chest",
    "wrist_fwd", "wrist_out", "wrist_up",
    "view_wrist_out", "view_wrist_up", "view_elbow_out", "view_elbow_up",
)  # fmt: skip
_BODY_NAMES = (
    "speed_across", "speed_along", "torso_pitch", "knee_left", "knee_right",
    "ankle_spread", "ankle_lift", "legs_seen",
    "seen_left_elbow", "seen_right_elbow", "seen_left_wrist", "seen_right_wrist",
)  # fmt: skip
FEATURE_NAMES: tuple[str, ...] = (
    *(f"{s}_{n}" for s in ("left", "right") for n in _ARM_NAMES),
    *(f"d_{s}_{n}" for s in ("left", "right") for n in _ARM_NAMES),
    *_BODY_NAMES,
)
NUM_FEATURES = len(FEATURE_NAMES)

#: Named subsets of the feature columns: the seed's eight angles, or everything.
FEATURE_SETS: dict[str, tuple[int, ...]] = {
    "seed": tuple(
        FEATURE_NAMES.index(f"{s}_{n}")
        for s in ("left", "right")
        for n in ("torso", "shoulder", "elbow", "chest")
    ),
    "full": tuple(range(NUM_FEATURES)),
}


class SkeletonShapeError(ValueError):
    """A skeleton frame or window of the wrong shape."""


def check_window(window: np.ndarray) -> np.ndarray:
    """Validate a batch of windows. Shape: (N, T, 17, 4) -> float64 copy-free view."""
    window = np.asarray(window, dtype=np.float64)
    if window.ndim != 4 or window.shape[2:] != (NUM_JOINTS, 4):
        raise SkeletonShapeError(
            f"gesture windows must have shape (N, T, 17, 4) = x, y, z, confidence per joint, "
            f"got {window.shape}"
        )
    return window


def resample_window(times: np.ndarray, frames: np.ndarray, t_end: float, samples: int = WINDOW_SAMPLES) -> np.ndarray:
    """The 1 s window (or ``samples`` samples) ending at ``t_end`` [s], resampled to ``RATE_HZ``.

    ``times`` (N,) increasing [s], ``frames`` (N, 17, 4). Each sample takes the linear blend of
    the two frames around it per joint (only the seen one, if one is missing); a sample
    farther than ``MAX_GAP_S`` from both is missing. Returns (T, 17, 4), T = ``samples``.
    """
    times = np.asarray(times, dtype=np.float64)
    frames = np.asarray(frames, dtype=np.float64)
    T = samples
    tau = t_end - (T - 1 - np.arange(T)) / RATE_HZ
    hi = np.clip(np.searchsorted(times, tau, side="left"), 0, len(times) - 1)
    lo = np.clip(hi - 1, 0, len(times) - 1)
    t_lo, t_hi = times[lo], times[hi]
    span = np.where(t_hi > t_lo, t_hi - t_lo, 1.0)
    w = np.clip((tau - t_lo) / span, 0.0, 1.0)[:, None]  # weight of the later frame
    f_lo, f_hi = frames[lo], frames[hi]  # (T, 17, 4)
    ok_lo = (f_lo[..., 3] >= MIN_JOINT_CONFIDENCE) & np.isfinite(f_lo[..., :3]).all(-1)
    ok_hi = (f_hi[..., 3] >= MIN_JOINT_CONFIDENCE) & np.isfinite(f_hi[..., :3]).all(-1)
    ok_lo &= (np.abs(tau - t_lo) <= MAX_GAP_S)[:, None]
    ok_hi &= (np.abs(tau - t_hi) <= MAX_GAP_S)[:, None]
    w = np.where(ok_lo & ok_hi, w, np.where(ok_hi, 1.0, 0.0))
    out = np.where(ok_lo[..., None], f_lo, 0.0) * (1.0 - w[..., None])
    out += np.where(ok_hi[..., None], f_hi, 0.0) * w[..., None]
    seen = ok_lo | ok_hi
    out[~seen] = np.nan
    out[..., 3] = np.where(seen, out[..., 3], 0.0)
    return out


def joint_visibility(window: np.ndarray) -> np.ndarray:
    """Which joints are usable per sample. Shape (N, T, 17, 4) -> (N, T, 17) bool."""
    return (window[..., 3] >= MIN_JOINT_CONFIDENCE) & np.isfinite(window[..., :3]).all(-1)


_REQUIRED_IDX = np.array(REQUIRED_JOINTS)
_ELBOWS = np.array([Joint.LEFT_ELBOW, Joint.RIGHT_ELBOW])
_WRISTS = np.array([Joint.LEFT_WRIST, Joint.RIGHT_WRIST])
_SHOULDERS = np.array([Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER])


def arms_readable(window: np.ndarray, hidden_low: bool = True) -> np.ndarray:
    """Whether each window shows the arms well enough to read a gesture: both shoulders and at
    least one elbow seen on ``MIN_ARM_VISIBLE`` of the samples, the other elbow seen as often or
    (``hidden_low``) that whole arm hidden low as often -- the elbow in the image (finite
    coordinates) at a confidence below ``MIN_JOINT_CONFIDENCE`` (something in front of it) and
    lower than its shoulder [m, robot z], and its wrist not seen.
    ``hidden_low=False``: both elbows must be seen (the rule the shipped weights were trained and
    calibrated with, ``TrainConfig.hidden_arm_windows``).

    Shape: (N, T, 17, 4) -> (N,) bool. Wrists may be missing (out of the image). A worker in a
    crop often has her hanging arm behind the foliage while she signals with the other: on
    held-out synthetic attempts that was 8 of the 14 in-view misses facing the robot when both
    elbows had to be seen. A raised arm hidden, or cut off by the image's top edge, still makes
    the window unreadable (it may be half of a both-hands wave, which one arm would misread as a
    one-hand command; :func:`models.gesture.swing.overhead_wave` reads those windows), and so
    does a hidden elbow whose wrist is seen (a forearm raised in front: the fist, unread).
    """
    w = check_window(window)
    vis = joint_visibility(w[:, :, _REQUIRED_IDX]).mean(axis=1) >= MIN_ARM_VISIBLE  # (N, 4): shoulders, elbows
    shoulders, elbows = vis[:, :2].all(axis=1), vis[:, 2:]
    if not hidden_low or (elbows.all(axis=1) | ~shoulders | ~elbows.any(axis=1)).all():
        return shoulders & elbows.all(axis=1)  # nothing to look at: every window decided by sight
    el, sh = w[:, :, _ELBOWS], w[:, :, _SHOULDERS]  # (N, T, 2, 4)
    with np.errstate(invalid="ignore"):
        low = np.isfinite(el[..., :3]).all(-1) & (el[..., 3] < MIN_JOINT_CONFIDENCE) & (el[..., 2] < sh[..., 2])
    wrist_unseen = ~joint_visibility(w[:, :, _WRISTS])
    hidden_low = (low.mean(axis=1) >= MIN_ARM_VISIBLE) & (wrist_unseen.mean(axis=1) >= MIN_ARM_VISIBLE)  # (N, 2)
    return shoulders & elbows.any(axis=1) & (elbows | hidden_low).all(axis=1)


def fill_gaps(window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate each joint linearly over the samples it is missing in.

    Shape: (N, T, 17, 4) -> (xyz (N, T, 17, 3), seen (N, T, 17) bool). Leading and trailing
    gaps copy the nearest seen sample; a joint never seen stays NaN. A few windows of at most
    ``_TABLE_MAX_T`` samples (the runtime's case) take one precomputed interpolation matrix per
    visibility pattern (:func:`fill_matrices`, a matrix product instead of about twenty tiny
    array operations); larger batches the vectorised scan (:func:`fill_gaps_scan`).
    """
    vis = joint_visibility(window)
    if vis.all():  # nothing to fill (a person in the open, every joint seen)
        return window[..., :3].copy(), vis
    N, T = vis.shape[:2]
    if T > _TABLE_MAX_T or N > _TABLE_MAX_N:
        return fill_gaps_scan(window, vis), vis
    code = vis.transpose(0, 2, 1) @ _bits(T)  # (N, 17): bit t set where sample t is seen
    x = np.where(vis[..., None], window[..., :3], 0.0).transpose(0, 2, 1, 3)  # (N, 17, T, 3)
    return (fill_matrices(T)[code] @ x).transpose(0, 2, 1, 3), vis


_TABLE_MAX_T = 10  # 2**T interpolation matrices of T x T (T = 10: 0.8 MB)
_TABLE_MAX_N = 16  # windows per call for the table path (a gather of N x 17 matrices)


@functools.cache
def _bits(samples: int) -> np.ndarray:
    return (1 << np.arange(samples)).astype(np.int64)


@functools.cache
def fill_matrices(samples: int) -> np.ndarray:
    """(2**T, T, T): for each visibility pattern (bit t: sample t seen) the matrix that maps a
    joint's T samples (zero where unseen) to the filled ones: a seen sample is kept, an unseen
    one is the linear blend of the nearest seen samples before and after it (the nearest one
    alone at the ends); a joint never seen gives NaN rows."""
    T = samples
    out = np.zeros((1 << T, T, T))
    out[0] = np.nan
    for code in range(1, 1 << T):
        seen = [t for t in range(T) if code >> t & 1]
        for t in range(T):
            before = [s for s in seen if s <= t]
            after = [s for s in seen if s >= t]
            if before and after and before[-1] != after[0]:
                p, n = before[-1], after[0]
                w = (t - p) / (n - p)
                out[code, t, p], out[code, t, n] = 1.0 - w, w
            else:
                out[code, t, before[-1] if before else after[0]] = 1.0
    out.flags.writeable = False
    return out


def fill_gaps_scan(window: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """:func:`fill_gaps`'s xyz by a vectorised scan for the previous and next seen sample of
    every joint (any T, any batch size)."""
    xyz = np.where(vis[..., None], window[..., :3], np.nan)
    T = xyz.shape[1]
    idx = np.arange(T)[None, :, None]
    prev = np.maximum.accumulate(np.where(vis, idx, -1), axis=1)
    nxt = np.minimum.accumulate(np.where(vis, idx, T)[:, ::-1], axis=1)[:, ::-1]  # reversed views, not np.flip
    has_prev, has_next = prev >= 0, nxt < T
    p = np.maximum(prev, 0)  # np.clip's wrapper costs more than these tiny arrays (same values)
    n = np.minimum(nxt, T - 1)
    rows, joints = np.arange(xyz.shape[0])[:, None, None], np.arange(xyz.shape[2])[None, None, :]
    x_prev, x_next = xyz[rows, p, joints], xyz[rows, n, joints]  # gathers (np.take_along_axis costs more)
    span = np.where(n > p, n - p, 1)
    w = np.minimum(np.maximum((idx - p) / span, 0.0), 1.0)[..., None]
    both = (has_prev & has_next)[..., None]
    filled = np.where(both, x_prev + w * (x_next - x_prev),
                      np.where(has_prev[..., None], x_prev, x_next))  # fmt: skip
    return np.where(vis[..., None], xyz, filled)


_reduce = np.add.reduce  # np.sum's wrapper costs more than the sum for these tiny arrays


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(_reduce(v * v, axis=-1))


def _unit(v: np.ndarray) -> np.ndarray:
    n = _norm(v)[..., None]
    return v / np.where(n > 1e-9, n, np.nan)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross is slow for tiny arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0], out[..., 1], out[..., 2] = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    return out


def _finite_mean(v: np.ndarray, axis: int) -> np.ndarray:
    """Mean over ``axis`` of the finite entries; NaN where there are none."""
    ok = np.isfinite(v)
    n = _reduce(ok, axis=axis)
    total = _reduce(np.where(ok, v, 0.0), axis=axis)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)


def _time_derivative(v: np.ndarray) -> np.ndarray:
    """d/dt along axis 1 at ``RATE_HZ`` (central inside, one-sided at the ends) [1/s]."""
    d = np.empty_like(v)
    d[:, 1:-1] = 0.5 * (v[:, 2:] - v[:, :-2])
    d[:, 0] = v[:, 1] - v[:, 0]
    d[:, -1] = v[:, -1] - v[:, -2]
    return d * RATE_HZ


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _reduce(a * b, axis=-1)


_VERTICAL = np.array([0.0, 0.0, -1.0])  # ``down`` where the torso gives none
_LEG_IDX = np.array(LEG_JOINTS)
_SEEN_IDX = np.array(SEEN_JOINTS)


@functools.cache
def _centred_times(samples: int) -> tuple[np.ndarray, float]:
    """Sample times centred on the window's middle [s] (T,), and their sum of squares (at least
    1e-9) for the least-squares slope."""
    tt = (np.arange(samples) - (samples - 1) / 2.0) / RATE_HZ
    tt.flags.writeable = False  # shared by every call (cached)
    return tt, max(float(np.sum(tt * tt)), 1e-9)


def _cos_angle(dot: np.ndarray, den: np.ndarray) -> np.ndarray:
    """The angle between two vectors [rad] from their dot product and the product of their norms;
    NaN where either vector is zero."""
    cos = dot / np.where(den > 1e-12, den, np.nan)
    return np.arccos(np.minimum(np.maximum(cos, -1.0), 1.0))


def _angle_to_vertical(v: np.ndarray) -> np.ndarray:
    """The angle of ``v`` to +z [rad] (the dot product with (0, 0, 1) is the z component)."""
    return _cos_angle(v[..., 2], _norm(v))


def window_features(window: np.ndarray) -> np.ndarray:
    """Per-sample features of each window (module docstring).

    Shape: (N, T, 17, 4) robot-frame windows at ``RATE_HZ`` -> (N, T, NUM_FEATURES), finite.
    Windows whose arms are unreadable (:func:`arms_readable`) give zeros; callers skip them.
    """
    with warnings.catch_warnings():  # all-missing joints give NaN slices; handled below
        warnings.simplefilter("ignore", RuntimeWarning)
        return _window_features(check_window(window))


_ARM_IDX = np.array([Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.LEFT_ELBOW, Joint.RIGHT_ELBOW,
                     Joint.LEFT_WRIST, Joint.RIGHT_WRIST])  # fmt: skip
_LEG_CHAIN_IDX = np.array([Joint.LEFT_HIP, Joint.RIGHT_HIP, Joint.LEFT_KNEE, Joint.RIGHT_KNEE,
                           Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE])  # fmt: skip
_TORSO_IDX = np.array([Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, Joint.LEFT_HIP, Joint.RIGHT_HIP])
_ARM_SIGN = np.array([1.0, -1.0])[:, None]  # (left, right) arm: "left" -> each arm's "out"


def _window_features(window: np.ndarray) -> np.ndarray:
    # One person per 10 Hz tick is a handful of (1, 10, 2, 3) arrays, so the cost is the number of
    # numpy calls, not their size: both arms and both legs go through each call together, every
    # norm is taken once, and the window means share one masked mean.
    xyz, seen = fill_gaps(window)
    N, T = xyz.shape[:2]
    arms = xyz[:, :, _ARM_IDX].reshape(N, T, 3, 2, 3)  # (N, T, shoulder/elbow/wrist, left/right, xyz)
    sh, el, wr = arms[:, :, 0], arms[:, :, 1], arms[:, :, 2]  # (N, T, 2, 3)
    neck = 0.5 * (sh[:, :, 0] + sh[:, :, 1])
    hips = 0.5 * (xyz[:, :, Joint.LEFT_HIP] + xyz[:, :, Joint.RIGHT_HIP])
    torso = hips - neck
    trunk_len = _norm(torso)
    down = torso / np.where(trunk_len > 1e-9, trunk_len, np.nan)[..., None]  # _unit
    down = np.where(np.isfinite(down).all(-1, keepdims=True), down, _VERTICAL)
    up = -down
    lat = sh[:, :, 0] - sh[:, :, 1]
    left = _unit(lat - _dot(lat, up)[..., None] * up)
    fwd = _cross(left, up)
    u, f, a = el - sh, wr - el, wr - sh
    nu, nf, na = _norm(u), _norm(f), _norm(a)

    # Window means of the finite samples, in one pass: neck (3), shoulder line (x, y), arm
    # length per arm (2), trunk length (1).
    means = _finite_mean(np.concatenate([neck, lat[..., :2], nu + nf, trunk_len[..., None]], axis=-1), axis=1)
    centre, lat_mean, arm, trunk = means[:, :3], means[:, 3:5], means[:, 5:7], means[:, 7]

    # The view plane: horizontal across the line of sight (``across``) and vertical.
    sight = centre.copy()
    sight[:, 2] = 0.0
    sight = _unit(sight)
    across = np.zeros_like(sight)  # z x sight
    across[:, 0], across[:, 1] = -sight[:, 1], sight[:, 0]
    # +1: left shoulder at +across (the mean of lat . across; lat's x and y are seen together)
    side = np.sign(lat_mean[:, 0] * across[:, 0] + lat_mean[:, 1] * across[:, 1])
    side = np.where(side == 0, 1.0, side)

    arm = np.where(np.isfinite(arm) & (arm > 0.2), arm, 0.6)[:, None]  # (N, 1, 2) [m]
    out = _ARM_SIGN * left[:, :, None, :]  # (N, T, 2, 3)
    view_out = (side[:, None, None, None] * _ARM_SIGN) * across[:, None, None, :]  # (N, 1, 2, 3)
    down2, up2, fwd2 = down[:, :, None], up[:, :, None], fwd[:, :, None]
    to_neck = neck[:, :, None] - sh
    a_fwd = _dot(a, fwd2)
    arm_feats = np.empty((N, T, 2, len(_ARM_NAMES)))  # filled column by column: no stacking copies
    for k, col in enumerate((
        _cos_angle(_dot(u, down2), nu * _norm(down2)),  # torso
        _cos_angle(_dot(u, to_neck), nu * _norm(to_neck)),  # shoulder
        _cos_angle(_dot(-u, f), nu * nf),  # elbow
        _cos_angle(a_fwd, na * _norm(fwd2)),  # chest
        a_fwd / arm,
        _dot(a, out) / arm,
        _dot(a, up2) / arm,
        _dot(a, view_out) / arm,
        a[..., 2] / arm,
        _dot(u, view_out) / arm,
        u[..., 2] / arm,
    )):
        arm_feats[..., k] = col
    arm_feats = arm_feats.reshape(N, T, 2 * len(_ARM_NAMES))  # (N, T, 22): left, right
    d_arm = _time_derivative(arm_feats) if T > 2 else np.zeros_like(arm_feats)

    body_c = _finite_mean(xyz[:, :, _TORSO_IDX], axis=2)  # (N, T, 3)
    tt, tt2 = _centred_times(T)
    slope = _reduce(tt[None, :, None] * (body_c - _reduce(body_c, axis=1, keepdims=True) / T), axis=1)
    slope /= tt2  # (N, 3) [m/s]
    trunk = np.where(np.isfinite(trunk) & (trunk > 0.2), trunk, 0.5)[:, None]
    legs = xyz[:, :, _LEG_CHAIN_IDX].reshape(N, T, 3, 2, 3)  # (N, T, hip/knee/ankle, left/right, xyz)
    thigh, shin = legs[:, :, 0] - legs[:, :, 1], legs[:, :, 2] - legs[:, :, 1]
    knees = _cos_angle(_dot(thigh, shin), _norm(thigh) * _norm(shin))  # (N, T, 2)
    ank = legs[:, :, 2, 0] - legs[:, :, 2, 1]
    body = np.empty((N, T, len(_BODY_NAMES)))  # filled column by column: no broadcast copies
    body[..., 0] = np.abs(_dot(slope, across))[:, None]  # speed across
    body[..., 1] = np.abs(_dot(slope, sight))[:, None]  # speed along
    body[..., 2] = _angle_to_vertical(up)  # torso pitch
    body[..., 3:5] = np.where(np.isfinite(knees), knees, np.pi)
    body[..., 5] = np.abs(_dot(ank, across[:, None])) / trunk  # ankle spread
    body[..., 6] = np.abs(ank[..., 2]) / trunk  # ankle lift
    body[..., 7] = (_reduce(seen[:, :, _LEG_IDX], axis=(1, 2)) / (T * len(LEG_JOINTS)))[:, None]  # legs seen
    body[..., 8:] = seen[:, :, _SEEN_IDX]
    feats = np.concatenate([arm_feats, d_arm, body], axis=-1)
    return np.where(np.isfinite(feats), feats, 0.0)
