"""Lower-limb fusion of observation and prediction (seed 001 Eq 1-2) with a per-track history.

Per joint j of the six lower-limb joints (``agribot.skeleton.LOWER_LIMB_JOINTS``)::

    P_est,j = ω_j P_obs,j + (1 - ω_j) P_pre,j                      (Eq 1)
    ω_j     = 1 / (1 + exp(-20 (c_j - 0.65)))                       (Eq 2)

with c_j the pose estimator's confidence of the observed joint and P_pre,j the predictor's
estimate for this tick from the previous fused frames.

Additions to the seed, each measured by ``agribot eval tracking``: with ``align`` (on: it
keeps scenario (c) inside the 0.1 m tolerance, at a few mm of mean error) P_pre is translated rigidly
onto the hips seen this tick, P_pre += Σ ω_j (P_obs,j - P_pre,j) / Σ ω_j, so a partly hidden
pair of legs keeps the seen hip's position and only borrows the predicted limb configuration.
With ``knee_anchor`` and a hips-only following point, both hips hidden and the knees seen (a
worker crouching at the crop, her hips behind her thighs), P_pre is translated onto the seen
knees the same way: the legs are observed, so the hips are neither bridged nor lost, however
long she crouches (without it the robot lost her after ``max_bridge`` and stopped from its
back-off in one tick: issue 14, steps beyond the acceleration limit).
With ``yaw_align`` P_pre is first turned about its pelvis so
that its hip line keeps the seen shoulder line's yaw (less the offset learnt while both were
seen): a hidden hip then follows the body's turn instead of the extrapolated one. When no leg
joint is seen but the shoulders are, with ``torso_anchor`` the pelvis is
expected where the seen shoulders put it (their mid-point minus
the shoulder-to-pelvis offset learnt while both were seen), the prediction is translated there
(with ``lean_slack``, a move away from the robot less the lean that offset holds towards it: a
worker straightening up from leaning over the robot has not stepped back), and a fused pelvis
further than ``torso_gate`` from it counts as lost: the legs' prediction has drifted from the
person who is plainly still there. The merged pose is pushed into a ring
buffer and is the history of the next prediction, so the pose is carried through occlusion.
With ``hip_beside`` a hip not yet seen beside its partner, while both shoulders are seen, is
placed beside the seen one along the shoulder line (:func:`beside_seen_hip`) instead of being
copied from it (first frame) or kept on the first frame's side (later ticks).

The ring buffer holds world-frame frames (x, y, z, ω) so that the robot's own motion is not
mistaken for the person's; before each prediction the history is expressed in the current
robot frame (x forward, y left, z up [m]), the frame the predictor works in (seed 001 §III-B).

Honesty rules: a non-finite joint counts as unobserved (ω = 0) whatever its confidence; a
single joint unseen for longer than ``max_bridge`` (say, knees below the image while the hips
are seen) is *stale*: it leaves the following point and is re-imputed from the body's
proportions instead of being extrapolated for ever (a stale hip whose partner is seen is put back
beside it at the hip width learnt while both were seen, and stays in the point); a person whose
following-point joints have all gone unobserved for longer than ``max_bridge`` is *lost* (no point: the robot stops) and
the history restarts from the next good observation.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from agribot.core import frames
from agribot.core.skeleton import LOWER_LIMB_JOINTS
from agribot.navigation.localisation import PoseEstimate

LIMBS = np.asarray(LOWER_LIMB_JOINTS)
#: Rows of the six-joint arrays that the following point uses, per method (hips; hips + knees).
POINT_ROWS = {"hips": (0, 1), "hips_knees": (0, 1, 2, 3)}
KNEE_FRACTION = 0.54  # knee height / hip height (0.285 H / 0.530 H, Winter)
ANKLE_FRACTION = 0.074  # ankle height / hip height (0.039 H / 0.530 H)
HIP_PER_SHOULDER = 0.74  # hip width / shoulder width (0.191 H / 0.259 H, Winter)


@dataclass(frozen=True)
class FusionConfig:
    """Eq 2 constants and the fuser's limits."""

    gain: float = 20.0  # Eq 2 slope
    threshold: float = 0.65  # Eq 2 centre: ω = 0.5 at this confidence
    max_bridge: float = 1.0  # [s] longest stretch without observed point joints bridged by prediction
    min_support: float = 0.5  # Σ ω over the point joints below which a tick counts as unobserved
    start_support: float = 1.0  # Σ ω over the point joints needed to start a history
    following_point: str = "hips_knees"
    align: bool = True  # translate P_pre onto this tick's seen hips before Eq 1 (lower worst case)
    align_support: float = 0.5  # Σ ω over the seen hips needed to align
    torso_anchor: bool = True  # with the legs unseen, anchor P_pre on the seen shoulders
    knee_anchor: bool = True  # hips-only point, hips hidden, knees seen: anchor P_pre on the knees
    torso_gate: float = 0.5  # [m] fused pelvis this far from the shoulders' pelvis: lost
    lean_slack: bool = True  # a torso-anchored pelvis moves away only by what exceeds the learnt lean
    hip_beside: bool = True  # a hip never seen with its partner: beside the seen one, along the shoulders
    torso_smoothing: float = 0.2  # EMA weight of each new shoulder-to-pelvis offset
    yaw_align: bool = True  # with a hip unseen, turn P_pre so its hip line follows the seen shoulders
    max_yaw_fix: float = 1.0  # [rad] larger disagreements are left alone (a mis-seen shoulder)


class LimbPredictor(Protocol):
    """Predicts the next frames of the six lower-limb joints from a history."""

    frames_in: int
    frames_out: int
    frame_period: float  # [s] spacing of history and output frames

    def predict(self, history: np.ndarray) -> np.ndarray:
        """History (T, 6, 4) [x, y, z [m], ω] -> (T', 6, 3) [m], in the history's frame."""
        ...


class ConstantVelocityPredictor:
    """Baseline predictor: every joint keeps the velocity of its last two history frames."""

    frames_in = 2
    frames_out = 10

    def __init__(self, frame_period: float = 0.1) -> None:
        self.frame_period = frame_period

    def predict(self, history: np.ndarray) -> np.ndarray:
        last = history[-1, :, :3]
        prev = history[-2, :, :3] if len(history) > 1 else last
        steps = np.arange(1, self.frames_out + 1, dtype=float)[:, None, None]
        return last[None] + steps * (last - prev)[None]


def fusion_weight(confidence: np.ndarray, gain: float = 20.0, threshold: float = 0.65) -> np.ndarray:
    """Seed 001 Eq 2: ω = 1 / (1 + e^(-gain (c - threshold))). Shape preserved; NaN c -> 0."""
    c = np.asarray(confidence, dtype=float)
    c = np.where(np.isfinite(c), c, 0.0)  # NaN and +-inf: no confidence (cheaper than nan_to_num)
    return 1.0 / (1.0 + np.exp(-gain * (np.minimum(np.maximum(c, 0.0), 1.0) - threshold)))


def fuse(observed: np.ndarray, confidence: np.ndarray, predicted: np.ndarray,
         gain: float = 20.0, threshold: float = 0.65) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Seed 001 Eq 1 per joint. ``observed`` (J, 3) (NaN where missing), ``confidence`` (J,),
    ``predicted`` (J, 3) [m] -> (fused (J, 3), ω (J,)). A non-finite observed joint gets ω = 0."""
    observed = np.asarray(observed, dtype=float)
    w = fusion_weight(confidence, gain, threshold)
    w = np.where(np.isfinite(observed).all(axis=1), w, 0.0)
    obs = np.where(np.isfinite(observed), observed, 0.0)
    return w[:, None] * obs + (1.0 - w[:, None]) * predicted, w


def align_prediction(predicted: np.ndarray, observed: np.ndarray, weights: np.ndarray,
                     min_support: float = 0.5) -> np.ndarray:  # fmt: skip
    """Translate a predicted pose (J, 3) rigidly onto the observed joints (J, 3), weighted by
    ω (J,): + Σ ω_j (obs_j - pred_j) / Σ ω_j. Unchanged when Σ ω over finite joints < ``min_support``."""
    ok = np.isfinite(observed).all(axis=1)
    w = np.where(ok, weights, 0.0)
    total = float(w.sum())
    if total < min_support:
        return predicted
    delta = (w[:, None] * (np.where(ok[:, None], observed, 0.0) - predicted)).sum(axis=0) / total
    return predicted + delta


@dataclass(frozen=True)
class FusedPose:
    """One tick of a person's fused lower limbs, all in the robot frame at ``t`` [m].

    ``joints`` (6, 3) P_est (NaN when lost); ``weights`` (6,) ω; ``predicted`` (6, 3) P_pre or
    None (no history yet); ``point`` (3,) the following point of the fused pose, None when the
    person is lost or never started; ``predicted_point`` the same from P_pre alone;
    ``unobserved_for`` [s] time since the point joints were last observed; ``status`` one of
    "observed", "bridged", "lost", "waiting" (no usable history yet).
    """

    t: float
    joints: np.ndarray
    weights: np.ndarray
    predicted: np.ndarray | None
    point: np.ndarray | None
    predicted_point: np.ndarray | None
    unobserved_for: float
    status: str


def _robot_to_world_xy(xy: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    return frames.robot_to_world_xy(xy, (pose.x, pose.y, pose.heading))


def _world_to_robot_xy(xy: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    return frames.world_to_robot_xy(xy, (pose.x, pose.y, pose.heading))


def _mid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean of two values or rows: bit for bit ``np.mean([a, b], axis=0)``, without its overhead."""
    return (a + b) / 2.0


_wrap = frames.wrap_angle


def point_of(joints: np.ndarray, method: str, usable: np.ndarray | None = None) -> np.ndarray:
    """Following point (3,) of six fused lower-limb joints (6, 3) (seed 000 Eq 14 / seed 001),
    from the joints flagged ``usable`` (6,) bool (default: all).

    The same figure as :func:`agribot.perception.geometry.following_point` on the full skeleton,
    computed on the six rows directly (no 17-joint frame per call).
    """
    rows = POINT_ROWS.get(method)
    if rows is None:
        raise ValueError(f"unknown following point {method!r}; use 'hips' or 'hips_knees'")
    j = joints[list(rows)]
    ok = np.isfinite(j).all(axis=1)
    if usable is not None:
        ok &= np.asarray(usable, dtype=bool)[list(rows)]
    if not ok.any():  # unreachable for finite joints; kept so a NaN can never pass as a point
        raise ValueError("fused joints are not finite")
    vis = j[ok]
    if method == "hips":
        return np.array([vis[:, 0].min(), vis[:, 1].mean(), vis[:, 2].mean()])
    return vis.mean(axis=0)


def beside_seen_hip(joints: np.ndarray, known: np.ndarray, shoulders: np.ndarray | None) -> np.ndarray:
    """A missing hip never seen with its partner placed beside the seen one: ``joints`` (6, 3)
    edited in place, returns ``known`` (6,) with that hip known.

    With both shoulders seen (``shoulders`` (2, >=2), left then right, robot frame [m]) the hip
    line is taken parallel to the shoulder line, ``HIP_PER_SHOULDER`` of its length (Winter), the
    hidden hip on its own shoulder's side, at the seen hip's height. Copying the seen hip instead
    put the following point (its x the nearer hip's) on the seen hip, up to half a pelvis too far
    from a worker side-on to the robot, and the point jumped nearer when the other hip came into
    view (behaviour eval seed 137202: her track restarted beside the robot with one hip seen, the
    point 0.10 m too far, then a cut past the deceleration limit; she then turned to the robot with
    that hip still hidden, and a hip kept on the first frame's side put the point 0.3 m to her
    side). Without shoulders, or with none or both hips known, nothing changes."""
    if known[0] == known[1] or shoulders is None or not np.isfinite(shoulders[:, :2]).all():
        return known
    seen, hidden = (0, 1) if known[0] else (1, 0)
    joints[hidden, :2] = joints[seen, :2] + HIP_PER_SHOULDER * (shoulders[hidden, :2] - shoulders[seen, :2])
    joints[hidden, 2] = joints[seen, 2]
    out = np.asarray(known, dtype=bool).copy()
    out[hidden] = True
    return out


def impute_missing(joints: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill never-seen joints of a first frame from the seen ones (body proportions, Winter).

    ``joints`` (6, 3), ``known`` (6,) bool; needs at least one known hip. A missing hip copies
    the other (:func:`beside_seen_hip` places it first where the shoulders are seen); a missing
    knee or ankle stands below its hip at the standard height fraction.
    """
    out = joints.copy()
    hips = [i for i in (0, 1) if known[i]]
    for i in (0, 1):
        if not known[i]:
            out[i] = out[hips[0]]
    hip_z = float(_mid(out[0, 2], out[1, 2]))
    for i, frac in ((2, KNEE_FRACTION), (3, KNEE_FRACTION), (4, ANKLE_FRACTION), (5, ANKLE_FRACTION)):
        if not known[i]:
            out[i] = (out[i - 2, 0], out[i - 2, 1], frac * hip_z)  # below the joint above
    return out


class LowerLimbFuser:
    """One person's lower-limb fusion state: a ring buffer of fused world-frame frames.

    ``tick`` [s] must equal the predictor's frame period (the history is one frame per tick).
    """

    def __init__(self, predictor: LimbPredictor, config: FusionConfig = FusionConfig(),
                 tick: float = 0.1) -> None:  # fmt: skip
        if not math.isclose(tick, predictor.frame_period, rel_tol=1e-6):
            raise ValueError(f"the limb predictor runs at {predictor.frame_period} s per frame, "
                             f"the tracker at {tick} s per tick")  # fmt: skip
        if config.following_point not in POINT_ROWS:
            raise ValueError(f"unknown following point {config.following_point!r}")
        self.predictor = predictor
        self.config = config
        self.tick = tick
        self.history: deque[np.ndarray] = deque(maxlen=predictor.frames_in)  # (6, 4) world frames
        self.last_t = -math.inf
        self.unobserved_for = math.inf
        self.unseen = np.full(6, math.inf)  # [s] per joint since it was last observed (ω >= 0.5)
        self.torso_offset: np.ndarray | None = None  # world (x, y): shoulder mid-point - pelvis [m]
        self.yaw_offset: float | None = None  # [rad] shoulder-line yaw - hip-line yaw
        self.hip_width: float | None = None  # [m] hip-to-hip distance, learnt while both hips are seen
        self._rows = list(POINT_ROWS[config.following_point])

    def reset(self) -> None:
        self.history.clear()
        self.unobserved_for = math.inf
        self.unseen[:] = math.inf
        self.torso_offset = None
        self.yaw_offset = None
        self.hip_width = None

    @staticmethod
    def _line_yaw(left: np.ndarray, right: np.ndarray) -> float:
        """Yaw [rad] of the right -> left vector in the x-y plane."""
        return math.atan2(left[1] - right[1], left[0] - right[0])

    def _seen_shoulders(self, skeleton: np.ndarray | None) -> np.ndarray | None:
        """Both shoulders (2, 4) when both are seen well enough (omega >= 0.5), else None."""
        if skeleton is None:
            return None
        sh = np.asarray(skeleton, dtype=float)[[5, 6]]
        w = fusion_weight(sh[:, 3], self.config.gain, self.config.threshold)
        if not (np.isfinite(sh[:, :2]).all() and (w >= 0.5).all()):
            return None
        return sh

    def _shoulder_yaw(self, sh: np.ndarray | None) -> float | None:
        """Yaw of the shoulder line from :meth:`_seen_shoulders`' result."""
        return None if sh is None else self._line_yaw(sh[0, :2], sh[1, :2])

    def _turn_to_shoulders(self, pred: np.ndarray, shoulder_yaw: float | None) -> np.ndarray:
        """Rotate P_pre about its pelvis so its hip line has the seen shoulders' yaw (less the
        learnt offset); unchanged without shoulders or an offset, or past ``max_yaw_fix``."""
        if shoulder_yaw is None or self.yaw_offset is None:
            return pred
        d = _wrap(shoulder_yaw - self.yaw_offset - self._line_yaw(pred[0, :2], pred[1, :2]))
        if abs(d) > self.config.max_yaw_fix:
            return pred
        centre = _mid(pred[0, :2], pred[1, :2])
        out = pred.copy()
        rel = pred[:, :2] - centre
        out[:, 0], out[:, 1] = frames.robot_to_world(rel[:, 0], rel[:, 1], (centre[0], centre[1], d))
        return out

    def _learn_yaw(self, shoulder_yaw: float | None, joints: np.ndarray) -> None:
        if shoulder_yaw is None:
            return
        off = _wrap(shoulder_yaw - self._line_yaw(joints[0, :2], joints[1, :2]))
        a = self.config.torso_smoothing
        self.yaw_offset = off if self.yaw_offset is None else _wrap(self.yaw_offset + a * _wrap(off - self.yaw_offset))

    def _shoulders(self, sh: np.ndarray | None) -> np.ndarray | None:
        """Robot-frame (x, y) mid-point of both shoulders from :meth:`_seen_shoulders`' result."""
        return None if sh is None else _mid(sh[0, :2], sh[1, :2])

    def _learn_torso(self, shoulders: np.ndarray | None, joints: np.ndarray, pose: PoseEstimate) -> None:
        if shoulders is None:
            return
        d = shoulders - _mid(joints[0, :2], joints[1, :2])
        offset = np.array(frames.rotate(d[0], d[1], pose.heading))  # rotate into the world frame
        a = self.config.torso_smoothing
        self.torso_offset = offset if self.torso_offset is None else (1 - a) * self.torso_offset + a * offset

    def _torso_pelvis(self, shoulders: np.ndarray | None, pose: PoseEstimate) -> np.ndarray | None:
        """Robot-frame (x, y) where the seen shoulders put the pelvis, if known."""
        if shoulders is None or self.torso_offset is None:
            return None
        o = self.torso_offset
        return shoulders - np.array(frames.unrotate(o[0], o[1], pose.heading))

    def _torso_shift(self, torso_pelvis: np.ndarray, pelvis: np.ndarray, pose: PoseEstimate) -> np.ndarray:
        """The robot-frame (x, y) shift [m] that anchors the predicted ``pelvis`` on the seen shoulders'
        ``torso_pelvis``: all of it, except that a shift away from the robot is first reduced by the
        lean learnt towards it (``lean_slack``).

        The learnt shoulder-to-pelvis offset is rigid, and a worker's lean is not: one who leant over
        the robot to load (shoulders 0.25 m nearer than her pelvis) and straightens up brings her
        shoulders back as far without moving her feet, and the rigid offset took her pelvis 0.15 m
        farther in 0.3 s, so the robot drove at her to keep its stand-off (behaviour eval seed
        135876: her gap 0.43 -> 0.27 m, then a cut past the deceleration limit). The shoulders may
        come back by as much as the lean before the pelvis is taken to have moved away; a shift
        towards the robot is never reduced."""
        shift = torso_pelvis - pelvis
        if not self.config.lean_slack:
            return shift
        rng = float(np.hypot(*pelvis))
        if rng < 1e-6 or self.torso_offset is None:
            return shift
        u = pelvis / rng  # robot -> pelvis
        o = self.torso_offset
        lean = -float(np.dot(np.array(frames.unrotate(o[0], o[1], pose.heading)), u))  # towards the robot [m]
        away = float(np.dot(shift, u))
        if away <= 0.0 or lean <= 0.0:
            return shift
        return shift - u * min(away, lean)

    def _history_in_robot_frame(self, pose: PoseEstimate) -> np.ndarray:
        hist = list(self.history)
        while len(hist) < self.predictor.frames_in:  # short history: hold the first frame
            hist.insert(0, hist[0])
        h = np.stack(hist)
        out = h.copy()
        out[..., :2] = _world_to_robot_xy(h[..., :2], pose)
        return out

    def _push(self, joints: np.ndarray, weights: np.ndarray, pose: PoseEstimate) -> None:
        frame = np.empty((6, 4))
        frame[:, :2] = _robot_to_world_xy(joints[:, :2], pose)
        frame[:, 2] = joints[:, 2]
        frame[:, 3] = weights
        self.history.append(frame)

    def prediction_input(self, t: float, pose: PoseEstimate) -> np.ndarray | None:
        """The history (T, 6, 4) that :meth:`step` at ``t`` will predict from, in the robot frame
        of ``pose``; None when that step will not predict (no history, or too long unstepped).
        Lets a tracker predict every person in one batch and pass the result to :meth:`step`."""
        if not self.history or t - self.last_t > self.config.max_bridge + 1e-9:
            return None
        return self._history_in_robot_frame(pose)

    def step(self, t: float, skeleton: np.ndarray | None, pose: PoseEstimate,
             predicted: np.ndarray | None = None) -> FusedPose:  # fmt: skip
        """Fuse this tick's observation (robot-frame (17, 4) skeleton, or None when the person
        was not detected) with the prediction from the history; ``pose`` is the robot's pose.

        ``predicted`` (T', 6, 3): the predictor's output for :meth:`prediction_input` at this
        ``t`` and ``pose``, computed by the caller (batched over people); None: predict here.
        """
        cfg = self.config
        if skeleton is not None:
            limbs = np.asarray(skeleton, dtype=float)[LIMBS]
            obs, conf = limbs[:, :3], limbs[:, 3]
        else:
            obs, conf = np.full((6, 3), np.nan), np.zeros(6)
        gap = t - self.last_t
        self.last_t = t
        if self.history and gap > cfg.max_bridge + 1e-9:
            self.reset()  # not stepped for too long: the history no longer says where they are
        nan6 = np.full((6, 3), np.nan)
        if not self.history:
            w = fusion_weight(conf, cfg.gain, cfg.threshold)
            w = np.where(np.isfinite(obs).all(axis=1), w, 0.0)
            known = w >= 0.5
            if w[self._rows].sum() < cfg.start_support or not known[[0, 1]].any():
                return FusedPose(t, nan6, w, None, None, None, math.inf, "waiting")
            seen_shoulders = self._seen_shoulders(skeleton)
            joints = np.where(known[:, None], obs, 0.0)
            usable = beside_seen_hip(joints, known, seen_shoulders) if cfg.hip_beside else known
            joints = impute_missing(joints, usable)
            w = np.where(known, w, 0.0)
            self._push(joints, w, pose)
            self.unobserved_for = 0.0
            self.unseen = np.where(known, 0.0, math.inf)
            self._learn_torso(self._shoulders(seen_shoulders), joints, pose)
            point = point_of(joints, cfg.following_point, usable)
            return FusedPose(t, joints, w, None, point, None, 0.0, "observed")
        if predicted is None:
            predicted = self.predictor.predict(self._history_in_robot_frame(pose))
        pred = predicted[0]
        if not np.isfinite(pred).all():
            self.reset()
            return FusedPose(t, nan6, np.zeros(6), None, None, None, math.inf, "lost")
        pred_point = point_of(pred, cfg.following_point)
        w_obs = np.where(np.isfinite(obs).all(axis=1), fusion_weight(conf, cfg.gain, cfg.threshold), 0.0)
        seen_shoulders = self._seen_shoulders(skeleton) if cfg.torso_anchor or cfg.yaw_align else None
        shoulders = self._shoulders(seen_shoulders) if cfg.torso_anchor else None
        torso_pelvis = self._torso_pelvis(shoulders, pose)
        legs_seen = w_obs[self._rows].sum() >= cfg.min_support
        shoulder_yaw = self._shoulder_yaw(seen_shoulders) if cfg.yaw_align else None
        hips_seen = bool((w_obs[[0, 1]] >= 0.5).all())
        # The hips hidden, the knees seen (a crouching worker): with a hips-only point the legs
        # are still observed -- the prediction stands on the seen knees (module docstring).
        knee_anchored = (cfg.knee_anchor and not legs_seen and not (w_obs[[0, 1]] >= 0.5).any()
                         and float(w_obs[[2, 3]].sum()) >= cfg.align_support)  # fmt: skip
        if not hips_seen:
            pred = self._turn_to_shoulders(pred, shoulder_yaw)
        if cfg.align and legs_seen:  # translate onto the seen hips (the knees swing: their error is the stride's)
            hips = np.zeros(6, dtype=bool)
            hips[[0, 1]] = True
            pred = align_prediction(pred, obs, np.where(hips, w_obs, 0.0), cfg.align_support)
        elif knee_anchored:
            knees = np.zeros(6, dtype=bool)
            knees[[2, 3]] = True
            pred = align_prediction(pred, obs, np.where(knees, w_obs, 0.0), cfg.align_support)
        elif torso_pelvis is not None and not legs_seen:
            pred = pred.copy()
            pred[:, :2] += self._torso_shift(torso_pelvis, _mid(pred[0, :2], pred[1, :2]), pose)
        joints, w = fuse(obs, conf, pred, cfg.gain, cfg.threshold)
        drift = np.hypot(*(_mid(joints[0, :2], joints[1, :2]) - torso_pelvis)) if torso_pelvis is not None else 0.0
        if not legs_seen and not knee_anchored and drift > cfg.torso_gate:
            self.reset()  # the legs (seen or predicted) are not where the person's shoulders are
            return FusedPose(t, nan6, w, pred, None, pred_point, math.inf, "lost")
        if legs_seen:
            self._learn_torso(shoulders, joints, pose)
        if hips_seen:
            self._learn_yaw(shoulder_yaw, joints)
        if w[self._rows].sum() >= cfg.min_support or knee_anchored:
            self.unobserved_for = 0.0
        else:
            self.unobserved_for += max(gap, 0.0)
        if self.unobserved_for > cfg.max_bridge + 1e-9:
            self.reset()
            return FusedPose(t, nan6, w, pred, None, pred_point, math.inf, "lost")
        self.unseen = np.where(w >= 0.5, 0.0, self.unseen + max(gap, 0.0))
        if knee_anchored:
            self.unseen[[0, 1]] = 0.0  # where the seen knees put them: not extrapolated
        fresh = self.unseen <= cfg.max_bridge + 1e-9
        if not fresh[self._rows].any():
            self.reset()
            return FusedPose(t, nan6, w, pred, None, pred_point, math.inf, "lost")
        if hips_seen:
            self._learn_hip_width(joints)
        if not fresh.all() and fresh[[0, 1]].any():  # stale joints: back to body proportions
            fresh = self._place_stale_hip(joints, fresh, seen_shoulders)
            joints = impute_missing(joints, fresh)
        self._push(joints, w, pose)
        status = "observed" if self.unobserved_for == 0.0 else "bridged"
        return FusedPose(t, joints, w, pred, point_of(joints, cfg.following_point, fresh), pred_point,
                         self.unobserved_for, status)  # fmt: skip

    def _learn_hip_width(self, joints: np.ndarray) -> None:
        """Fold this tick's hip-to-hip distance [m] (both hips seen) into the running width."""
        width = float(np.hypot(*(joints[0, :2] - joints[1, :2])))
        a = self.config.torso_smoothing
        self.hip_width = width if self.hip_width is None else (1 - a) * self.hip_width + a * width

    def _place_stale_hip(self, joints: np.ndarray, fresh: np.ndarray, shoulders: np.ndarray | None) -> np.ndarray:
        """A stale hip whose partner is seen, put back beside it: ``joints`` (6, 3) edited in place,
        returns ``fresh`` (6,) with that hip usable again.

        The hip line keeps the fused pose's direction (the prediction, turned to the seen shoulders'
        yaw) and gets the body's width: the one learnt while both hips were seen, else
        ``HIP_PER_SHOULDER`` of the seen shoulders' (Winter). Without either the hip is copied from
        its partner (:func:`impute_missing`), as before. Copying moved the point half a pelvis
        (0.12 m) onto the seen hip in one tick, a second after the other went unseen: a bystander
        beside the robot's front, one hip in the image, came that much nearer and the braking
        envelope cut the robot past its limit (behaviour eval seeds 135376, 135430).

        With ``hip_beside``, while the hips have never been seen together (no yaw offset learnt:
        the fused line is only the first frame's guess) and both shoulders are seen, the hip is
        placed along the shoulders instead (:func:`beside_seen_hip`): a worker who turns with one
        hip hidden keeps her hidden hip on her own side."""
        if fresh[0] == fresh[1]:
            return fresh
        if self.config.hip_beside and self.yaw_offset is None and shoulders is not None:
            return beside_seen_hip(joints, fresh, shoulders)
        seen, hidden = (0, 1) if fresh[0] else (1, 0)
        width = self.hip_width
        if width is None and shoulders is not None:
            width = HIP_PER_SHOULDER * float(np.hypot(*(shoulders[0, :2] - shoulders[1, :2])))
        line = joints[hidden, :2] - joints[seen, :2]
        norm = float(np.hypot(*line))
        if width is None or not np.isfinite(norm) or norm < 1e-6:
            return fresh
        joints[hidden, :2] = joints[seen, :2] + line * (width / norm)
        joints[hidden, 2] = joints[seen, 2]
        out = fresh.copy()
        out[hidden] = True
        return out


def stsgcn_fuser_factory(following_point: str, tick: float, weights: str | None = None,
                         config: FusionConfig | None = None) -> Callable[[], LowerLimbFuser]:  # fmt: skip
    """A factory of per-track fusers sharing one (stateless) shipped STS-GCN predictor.

    ``weights`` defaults to ``models/weights/tracking.pt``; a missing or corrupt file raises
    ``models.tracking.predictor.WeightsError`` naming it.
    """
    from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor

    predictor = STSGCNPredictor.from_file(weights or DEFAULT_WEIGHTS)
    cfg = config or FusionConfig(following_point=following_point)
    if cfg.following_point != following_point:
        cfg = FusionConfig(**{**cfg.__dict__, "following_point": following_point})

    def make() -> LowerLimbFuser:
        return LowerLimbFuser(predictor, cfg, tick)

    return make
