"""Person tracks with stable ids and a Kalman-smoothed following point (filterpy).

Each detection becomes an :class:`Observation` (robot-frame skeleton, its following point and
that point in the world frame). Tracks live in the world frame so the robot's own motion
does not look like people moving. Association is a gated assignment (Hungarian, SciPy) on
distance to each track's predicted position plus ``appearance_cost`` times how unlike the track
the detection's clothing looks (two people crossing inside each other's gate keep their tracks).
A track's following point is smoothed by a constant-velocity Kalman filter with innovation
gating; while unobserved it coasts, and after ``lost_after`` seconds without a following point
its target is *lost* (the robot must stop). Tracks outside the camera's view are kept much
longer than tracks that should be visible but are not, since no detection is expected for them.

A long-unseen track takes a detection only if it also *looks* like it: each track keeps a running
mean of its appearance descriptors (clothing chromaticity, :mod:`agribot.perception.identity`)
and a stale track refuses a detection whose descriptor is beyond ``appearance_gate`` of it. The
tracks the caller names in ``keep`` (the locked worker's) are kept to the out-of-view lifetime
even where they should be visible: the robot that turns back to where she was does not find her
there, and she comes back later, further on, on the *same* track (no split) -- but a kept track
that should have been dropped takes only a detection that positively matches its appearance.

With lower-limb fusion enabled (``fuser_factory``, seed 001 Eq 1-2,
:mod:`agribot.perception.fusion`) every track owns a :class:`LowerLimbFuser`; the Kalman
filter then runs on the following point of the *fused* pose, predicted legs carry a track
through occlusion for at most the fuser's ``max_bridge``, and a track the fuser has lost has
no target (the robot stops) instead of a coasted one. Observations with non-finite positions
are dropped and non-finite points ignored: nothing downstream ever sees a NaN target.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Collection
from dataclasses import dataclass, field, replace

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from agribot.core import frames
from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import FusedPose, LowerLimbFuser
from agribot.perception.identity import appearance_distance


@dataclass(frozen=True)
class TrackerConfig:
    """Gates [m], speeds [m/s] and lifetimes [s] of the tracker."""

    gate: float = 0.8  # association gate at zero elapsed time
    gate_growth: float = 1.4  # walking speed: the gate grows by this times the time unseen
    gate_max: float = 25.0  # a person unseen for long may be anywhere they could have walked
    point_sigma: float = 0.06  # following-point measurement noise
    accel_sigma: float = 1.0  # white-noise acceleration of a walking person [m/s^2]
    # With lower-limb fusion the point no longer carries hidden joints' leaf depths, so it is
    # trusted more and the filter lags less (measured by `agribot eval tracking`).
    fused_point_sigma: float = 0.03
    fused_accel_sigma: float = 2.0
    anchor_sigma: float = 0.15  # [m] visible-joint anchor, used (with fusion) while there are no legs
    second_gate: float = 1.5  # [m] wider gate for observations left over by recently seen tracks
    depth_sigma: float = 0.005  # [m] the RGB-D camera's depth noise at 1 m, growing with range²: the
    #   following point's radial noise is DEPTH_SHARE of it, added to the Kalman R along the line of
    #   sight and (3 sigma) to the association gates -- at 12 m one metre, not a few centimetres
    recent: float = 1.0  # [s] a track seen this recently is associated first
    stale_exclusion: float = 3.0  # [m] long-unseen tracks never take detections this near a recent one
    outlier_sigmas: float = 4.0  # reject KF updates beyond this many innovation sigmas
    reinit_after: int = 2  # this many rejected points in a row that agree re-initialise the filter there
    reinit_agree: float = 0.15  # [m] consecutive rejected points this close agree (1.5 m/s at 10 Hz)
    lost_after: float = 1.0  # target lost after this long without a following point
    drop_in_view: float = 4.0  # delete a visible-but-undetected track after this
    drop_out_of_view: float = 120.0  # delete an out-of-view track after this
    confirm_hits: int = 2
    appearance_gate: float = 0.08  # [chromaticity] a stale track refuses a detection this unlike it
    appearance_memory: float = 0.2  # weight of each new descriptor in a track's running mean
    appearance_cost: float = 4.0  # [m per chromaticity unit] added to a pair's distance inside the gate, so
    #   two people crossing keep their own tracks: the same clothes (noise about 0.03) cost 0.1 m, another
    #   worker's (typically 0.1-0.3) 0.4-1.2 m; never a gate, so a wrong descriptor cannot lose a track


DEPTH_SHARE = 0.5  # the following point averages several joints' depths: its noise relative to one joint's
REJOIN_YOUNG = 2.0  # [s] a track this young may be merged into the kept (locked) track it is
REJOIN_LOOKS = 3  # descriptors the young track needs before its appearance decides that
REJOIN_BLIND = 30.0  # [s] a track whose clothes were never seen stays mergeable this long (hidden
#   to the chest behind a row, her head alone gives no descriptor; eval seed 126207)


def rejoin_eligible(track: Track, t: float) -> bool:
    """Whether ``track`` may still be merged into a kept (locked) track at ``t`` [s]: born within
    ``REJOIN_YOUNG``, or born within ``REJOIN_BLIND`` and its clothes first seen within
    ``REJOIN_YOUNG`` (or not yet). Its appearance, once known, decides; until then it is pending
    (:meth:`PersonTracker._rejoin_kept`, and the split count of :mod:`agribot.report.recorder`)."""
    if t - track.born <= REJOIN_YOUNG:
        return True
    return t - track.born <= REJOIN_BLIND and (track.first_look is None or t - track.first_look <= REJOIN_YOUNG)


@dataclass(frozen=True)
class Observation:
    """One detected person in this tick.

    ``skeleton`` (17, 4) robot frame; ``point`` (3,) robot-frame following point or None;
    ``world`` (2,) world position used for association (the following point when present,
    else the mean of visible joints); ``person`` is the simulator's ground-truth index;
    ``appearance`` (6,) the clothing descriptor (:mod:`agribot.perception.identity`) or None.
    """

    skeleton: np.ndarray
    point: np.ndarray | None
    world: np.ndarray
    person: int = -1
    appearance: np.ndarray | None = None


@dataclass
class Track:
    """A person followed over time."""

    id: int
    kf: KalmanFilter
    born: float
    last_seen: float  # any detection [s]
    last_point: float  # last following-point update [s]
    skeleton: np.ndarray
    hits: int = 1
    last_person: int = -1  # ground truth of the latest detection (evaluation only)
    person_votes: Counter[int] = field(default_factory=Counter)
    fuser: LowerLimbFuser | None = None  # lower-limb fusion state (when enabled)
    fused: FusedPose | None = None  # this tick's fused lower limbs (when enabled)
    anchor: np.ndarray | None = None  # world (x, y) of the latest matched observation's anchor [m]
    appearance: np.ndarray | None = None  # the latest matched observation's descriptor (6,)
    signature: np.ndarray | None = None  # running mean of its descriptors (6,), NaN for parts never seen
    looks: int = 0  # detections with a descriptor folded into ``signature``
    first_look: float | None = None  # [s] when the first descriptor was folded in
    seen_with: frozenset[int] = frozenset()  # tracks detected on the same tick as this one (other people)
    seen_at: np.ndarray | None = None  # world (x, y) [m] of the smoothed position at the latest detection
    rejected: np.ndarray | None = None  # world (x, y) [m] of the latest point the gate rejected
    rejected_at: float = -math.inf  # [s] when it was rejected
    rejected_run: int = 0  # rejected points in a row, each agreeing with the one before

    @property
    def position(self) -> np.ndarray:
        """Smoothed world position (x, y) [m]."""
        return self.kf.x[[0, 2]].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.kf.x[[1, 3]].copy()

    @property
    def person(self) -> int:
        """Ground-truth person this track has mostly been (for evaluation only)."""
        return self.person_votes.most_common(1)[0][0] if self.person_votes else -1


def robot_to_world(point: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    """Robot-frame (X forward, Y left) [m] -> world (x, y) [m] under ``pose``. ``point``: (..., k)
    with k >= 2 (x, y first, e.g. a (17, 4) skeleton) -> (..., 2)."""
    return frames.robot_to_world_xy(point, (pose.x, pose.y, pose.heading))


def world_to_robot(xy: np.ndarray, pose: PoseEstimate) -> np.ndarray:
    """World (x, y) [m] -> robot frame (X forward, Y left) [m]."""
    return np.array(frames.world_to_robot(xy[0], xy[1], (pose.x, pose.y, pose.heading)))


class PersonTracker:
    """Multi-person tracker; ``update`` once per tick."""

    def __init__(self, config: TrackerConfig, tick: float,
                 fuser_factory: Callable[[], LowerLimbFuser] | None = None) -> None:  # fmt: skip
        self.config = config
        self.tick = tick
        self.fuser_factory = fuser_factory
        self.tracks: dict[int, Track] = {}
        self._next_id = 1
        self._F = np.array([[1, tick, 0, 0], [0, 1, 0, 0], [0, 0, 1, tick], [0, 0, 0, 1]], float)
        fused = fuser_factory is not None
        accel = config.fused_accel_sigma if fused else config.accel_sigma
        point_sigma = config.fused_point_sigma if fused else config.point_sigma
        q = Q_discrete_white_noise(dim=2, dt=tick, var=accel**2)
        self._Q = np.zeros((4, 4))
        self._Q[:2, :2] = q
        self._Q[2:, 2:] = q
        self._H = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
        self._R = np.eye(2) * point_sigma**2
        self._R_anchor = np.eye(2) * config.anchor_sigma**2
        self._keep: frozenset[int] = frozenset()  # this update's kept tracks (see ``update``)
        self._origin: np.ndarray | None = None  # the robot's world (x, y) [m] in this update (range noise)
        self.rejoined: list[tuple[int, int]] = []  # (kept id, young id merged into it) in the last update

    def _new_kf(self, xy: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([xy[0], 0.0, xy[1], 0.0])
        kf.F, kf.Q, kf.H, kf.R = self._F, self._Q, self._H, self._R
        kf.P = np.diag([0.1, 1.0, 0.1, 1.0])
        return kf

    def update(
        self, t: float, observations: list[Observation], in_view: Callable[[np.ndarray], bool],
        pose: PoseEstimate | None = None, keep: Collection[int] = (),
    ) -> list[int]:
        """Predict every track to ``t``, associate ``observations``, update and prune.

        ``in_view(xy) -> bool`` says whether a world point should be visible to the camera.
        ``pose`` (the robot's pose estimate) is required when lower-limb fusion is enabled:
        the fuser keeps its history in the world frame. ``keep``: track ids kept to
        ``drop_out_of_view`` even in view (the locked worker's). Returns the ids of tracks
        deleted this tick.
        """
        cfg = self.config
        if self.fuser_factory is not None and pose is None:
            raise ValueError("lower-limb fusion needs the robot pose in PersonTracker.update")
        observations = [ob for ob in observations if np.isfinite(ob.world).all()]
        for tr in self.tracks.values():
            if t - tr.last_point > cfg.lost_after:
                tr.kf.x[[1, 3]] = 0.0  # unobserved people are assumed to have stopped
            tr.kf.predict()
        self._keep = frozenset(keep)
        self._origin = None if pose is None else np.array([pose.x, pose.y])
        self.rejoined = []
        matched = self._associate(t, observations)
        predicted = self._predict_legs(t, pose)
        seen: set[int] = set()
        for j, ob in enumerate(observations):
            tid = matched.get(j)
            point = self._measured_point(ob, tid, t, pose, predicted.get(tid) if tid is not None else None)
            if tid is None:
                tid = self._next_id
                self._next_id += 1
                fuser = self.fuser_factory() if self.fuser_factory is not None else None
                fused = fuser.step(t, ob.skeleton, pose) if fuser is not None and pose is not None else None
                if fuser is not None:
                    point = None if fused is None or fused.point is None else robot_to_world(fused.point, pose)
                start = point if point is not None else ob.world
                last_point = t if point is not None else -math.inf
                self.tracks[tid] = Track(tid, self._new_kf(start), t, t, last_point, ob.skeleton,
                                         fuser=fuser, fused=fused)  # fmt: skip
                if fuser is not None:
                    self.tracks[tid].anchor = ob.world.copy()
            else:
                tr = self.tracks[tid]
                tr.hits += 1
                tr.last_seen = t
                tr.skeleton = ob.skeleton
                if point is not None:
                    self._correct(tr, point, t)
                elif tr.fuser is not None:
                    # No usable legs (yet): keep the track's position on the person for
                    # association, but do not refresh the target -- there is nothing to follow.
                    tr.kf.update(ob.world, R=self._R_anchor)
                if tr.fuser is not None:
                    tr.anchor = ob.world.copy()
            seen.add(tid)
            self.tracks[tid].seen_at = self.tracks[tid].position
            self.tracks[tid].appearance = ob.appearance
            self._remember_look(self.tracks[tid], ob.appearance, t)
            self.tracks[tid].person_votes[ob.person] += 1
            self.tracks[tid].last_person = ob.person
        if self.fuser_factory is not None and pose is not None:
            for tid, tr in self.tracks.items():  # undetected this tick: predicted legs only
                if tid not in seen and tr.fuser is not None:
                    tr.fused = tr.fuser.step(t, None, pose, predicted.get(tid))
                    if tr.fused.point is not None:
                        self._correct(tr, robot_to_world(tr.fused.point, pose), t)
        if len(seen) > 1:  # tracks detected together are different people: never merged
            for tid in seen:
                self.tracks[tid].seen_with |= seen - {tid}
        dropped = self._rejoin_kept(t)
        for tid, tr in list(self.tracks.items()):
            unseen = t - tr.last_seen
            limit = cfg.drop_in_view if in_view(tr.position) and tid not in self._keep else cfg.drop_out_of_view
            if unseen > limit or (tr.hits < cfg.confirm_hits and unseen > 0.5):
                del self.tracks[tid]
                dropped.append(tid)
        return dropped

    def _associate(self, t: float, observations: list[Observation]) -> dict[int, int]:
        """Observation index -> track id, in three stages of decreasing trust.

        1. Tracks seen within ``recent`` seconds, gated on distance to their predicted
           position (or, with fusion, their latest anchor: a filter following predicted legs
           may drift while the person is still where their seen joints were).
        2. Observations left over, to recent tracks left over, with the wider ``second_gate``
           (a noisy anchor, e.g. joints behind a row reported at the row's depth).
        3. Only then tracks unseen for longer, with gates growing at walking speed -- and never
           with an observation within ``stale_exclusion`` of a recently seen track: that one
           is most likely the recent person seen noisily (depth noise grows with range
           squared), and starts a track of its own if nothing else takes it.

        The order is what keeps identities: a person just seen keeps their detection instead
        of a long-unseen track, whose gate spans metres, taking it (which would swap the lock).
        A kept (locked) track with ``REJOIN_LOOKS`` descriptors refuses, in every stage, a
        detection whose clothes are clearly not hers (:meth:`_unlikeness` beyond
        ``appearance_gate``): when she is hidden behind a crossing worker for a tick, that
        worker's detection, inside the gate, would otherwise become the locked track (fuzz seed
        5891). Her own detections stay within 0.045 of her running mean (99.9th percentile,
        simulator noise), under the gate and under the identity guard's tolerance; a detection of
        hers refused all the same starts a young track that :meth:`_rejoin_kept` merges back.
        """
        cfg = self.config
        matched: dict[int, int] = {}
        recent = [tid for tid, tr in self.tracks.items() if t - tr.last_seen <= cfg.recent]
        stale = [tid for tid in self.tracks if tid not in recent]

        def gate_of(tr: Track) -> float:
            grown = min(cfg.gate + cfg.gate_growth * (t - tr.last_seen), cfg.gate_max)
            return grown + 3.0 * self._range_noise(tr.position)

        def second_of(tr: Track) -> float:
            return cfg.second_gate + 3.0 * self._range_noise(tr.position)

        for ids, gate in ((recent, gate_of), (recent, second_of), (stale, gate_of)):
            free_obs = [j for j in range(len(observations)) if j not in matched]
            if ids is stale:
                free_obs = [j for j in free_obs if not any(
                    np.hypot(*(observations[j].world - self.tracks[r].position)) < cfg.stale_exclusion
                    for r in recent)]  # fmt: skip
            taken = set(matched.values())
            free = [tid for tid in ids if tid not in taken]
            if not free_obs or not free:
                continue
            cost = np.full((len(free), len(free_obs)), 1e6)
            for i, tid in enumerate(free):
                tr = self.tracks[tid]
                g = gate(tr)
                for k, j in enumerate(free_obs):
                    d = float(np.hypot(*(observations[j].world - tr.position)))
                    if tr.anchor is not None:
                        d = min(d, float(np.hypot(*(observations[j].world - tr.anchor))))
                    if d > g or (ids is stale and not self._looks_alike(tr, observations[j], t)):
                        continue
                    unlike = self._unlikeness(tr, observations[j])
                    if tid in self._keep and unlike > cfg.appearance_gate:
                        continue  # the locked worker's track never takes clearly other clothes
                    cost[i, k] = d + cfg.appearance_cost * unlike
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] < 1e6:
                    matched[free_obs[c]] = free[r]
        return matched

    def _rejoin_kept(self, t: float) -> list[int]:
        """Young tracks that are the kept (locked) worker herself, merged back into her track.

        A young track (:func:`rejoin_eligible`: born within ``REJOIN_YOUNG`` s, or its clothes first
        seen within that) is her when it has ``REJOIN_LOOKS``
        descriptors whose running mean matches the kept track's within ``appearance_gate``, it
        was never detected on the same tick as the kept track (one person, one detection), and it
        lies where she could be: within the stale gate of the kept track (she walked on while
        unseen and her first detections carried no usable descriptor, so the stale track could not
        take them), or within ``second_gate`` of it (at long range depth noise sent one detection
        beyond the association gate and her detections then alternate between two tracks). The
        kept id takes over the state of whichever was seen last -- one track, no split. Returns
        the young tracks merged away (their ids end, as for deleted tracks)."""
        cfg, merged = self.config, []
        for kid in self._keep:
            kept = self.tracks.get(kid)
            if kept is None or kept.signature is None:
                continue
            gate = max(min(cfg.gate + cfg.gate_growth * (t - kept.last_seen), cfg.gate_max), cfg.second_gate)
            for yid, young in list(self.tracks.items()):
                if (yid == kid or not rejoin_eligible(young, t) or young.looks < REJOIN_LOOKS
                        or young.signature is None or kid in young.seen_with):
                    continue
                d = appearance_distance(kept.signature, young.signature)
                if not (math.isfinite(d) and d <= cfg.appearance_gate):
                    continue
                if float(np.hypot(*(young.position - kept.position))) > gate:
                    continue
                base = young if young.last_seen >= kept.last_seen else kept
                self.tracks[kid] = replace(base, id=kid, born=kept.born, hits=kept.hits + young.hits,
                                           person_votes=kept.person_votes + young.person_votes,
                                           seen_with=kept.seen_with | young.seen_with)  # fmt: skip
                del self.tracks[yid]
                merged.append(yid)
                self.rejoined.append((kid, yid))
                break
        return merged

    def _remember_look(self, tr: Track, descriptor: np.ndarray | None, t: float) -> None:
        """Fold a detection's descriptor (6,) at ``t`` [s] into the track's running mean (per part seen)."""
        if descriptor is None or not np.isfinite(descriptor).any():
            return
        if tr.first_look is None:
            tr.first_look = t
        tr.looks += 1
        d = np.asarray(descriptor, dtype=float)
        if tr.signature is None:
            tr.signature = d.copy()
            return
        a = self.config.appearance_memory
        old, new = np.isfinite(tr.signature), np.isfinite(d)
        both = old & new
        tr.signature[both] = (1.0 - a) * tr.signature[both] + a * d[both]
        tr.signature[new & ~old] = d[new & ~old]

    def _unlikeness(self, tr: Track, ob: Observation) -> float:
        """Appearance distance [chromaticity] of ``ob`` to ``tr``'s running mean, once the track has
        ``REJOIN_LOOKS`` descriptors; 0 when either is unknown (then distance alone decides)."""
        if tr.signature is None or tr.looks < REJOIN_LOOKS or ob.appearance is None:
            return 0.0
        d = appearance_distance(tr.signature, np.asarray(ob.appearance, dtype=float))
        return d if math.isfinite(d) else 0.0

    def _looks_alike(self, tr: Track, ob: Observation, t: float) -> bool:
        """Whether a stale track may take ``ob`` by appearance: not clearly unlike it; for a kept
        track past the in-view lifetime, positively like it (both descriptors known and close)."""
        d = math.nan
        if tr.signature is not None and ob.appearance is not None:
            d = appearance_distance(tr.signature, np.asarray(ob.appearance, dtype=float))
        if tr.id in self._keep and t - tr.last_seen > self.config.drop_in_view:
            return math.isfinite(d) and d <= self.config.appearance_gate
        return not (math.isfinite(d) and d > self.config.appearance_gate)

    def _predict_legs(self, t: float, pose: PoseEstimate | None) -> dict[int, np.ndarray]:
        """Track id -> this tick's lower-limb prediction (T', 6, 3), every track in one batch.

        Only for a predictor with ``predict_batch`` (the STS-GCN) and more than one track to
        predict; otherwise empty and each fuser predicts for itself in ``step``.
        """
        if self.fuser_factory is None or pose is None:
            return {}
        inputs = {tid: h for tid, tr in self.tracks.items()
                  if tr.fuser is not None and (h := tr.fuser.prediction_input(t, pose)) is not None}  # fmt: skip
        if len(inputs) < 2:
            return {}
        predictor = next(iter(self.tracks.values())).fuser.predictor  # type: ignore[union-attr]
        batch = getattr(predictor, "predict_batch", None)
        if batch is None:
            return {}
        out = batch(np.stack(list(inputs.values())))
        return dict(zip(inputs, out, strict=True))

    def _measured_point(self, ob: Observation, tid: int | None, t: float, pose: PoseEstimate | None,
                        predicted: np.ndarray | None = None) -> np.ndarray | None:  # fmt: skip
        """World (x, y) of this observation's following point for an existing track ``tid``:
        the fused point when fusion is on, else the observed one; None when there is none.
        ``predicted``: the track's batched lower-limb prediction for this tick, if made."""
        if tid is None:
            return None
        tr = self.tracks[tid]
        if tr.fuser is not None and pose is not None:
            tr.fused = tr.fuser.step(t, ob.skeleton, pose, predicted)
            return None if tr.fused.point is None else robot_to_world(tr.fused.point, pose)
        if ob.point is None or not np.isfinite(ob.point).all():
            return None
        return ob.world

    def _correct(self, tr: Track, point: np.ndarray, t: float) -> None:
        """Kalman update with a following point (world x, y), gated on the innovation.

        A point beyond ``outlier_sigmas`` is rejected, unless the target was lost (re-acquired
        after a gap: the filter restarts there). ``reinit_after`` rejected points in a row, each
        within ``reinit_agree`` of the one before, restart it too: the person is plainly there and
        the filter is not. A posture change moves the point faster than the filter believes (a
        worker rising from a crouch to load: her hips-and-knees point 0.55 m nearer in 0.4 s);
        the one jump the gate let through gave it a 1.6 m/s velocity towards the robot, the gate
        then refused every later point, and the track ran 0.6 m ahead of her into the robot's
        braking envelope in four ticks (behaviour eval seed 133698, a step beyond the
        acceleration limit)."""
        cfg = self.config
        y = point - self._H @ tr.kf.x
        r = self._noise_cov(point)
        s = self._H @ tr.kf.P @ self._H.T + r
        m2 = float(y @ np.linalg.solve(s, y))
        if m2 <= cfg.outlier_sigmas**2 or t - tr.last_point > cfg.lost_after:
            if m2 > cfg.outlier_sigmas**2:  # re-acquired after a gap: reset
                tr.kf = self._new_kf(point)
            else:
                tr.kf.update(point, R=r)
            tr.last_point, tr.rejected_run = t, 0
            return
        agrees = (tr.rejected is not None and t - tr.rejected_at <= 1.5 * self.tick
                  and float(np.hypot(*(point - tr.rejected))) <= cfg.reinit_agree)  # fmt: skip
        tr.rejected, tr.rejected_at = point.copy(), t
        tr.rejected_run = tr.rejected_run + 1 if agrees else 1
        if tr.rejected_run >= cfg.reinit_after:
            tr.kf = self._new_kf(point)
            tr.last_point, tr.rejected_run = t, 0

    def _range_noise(self, xy: np.ndarray) -> float:
        """The following point's radial depth noise [m] at world ``xy`` (1 sigma): DEPTH_SHARE x
        depth_sigma x range² from the robot of this update (0 without a pose)."""
        if self._origin is None:
            return 0.0
        r2 = float((xy[0] - self._origin[0]) ** 2 + (xy[1] - self._origin[1]) ** 2)
        return DEPTH_SHARE * self.config.depth_sigma * r2

    def _noise_cov(self, xy: np.ndarray) -> np.ndarray:
        """Measurement covariance (2, 2) of a following point at world ``xy``: the base R plus the
        depth noise along the line of sight (the camera measures range badly, bearing well)."""
        n = self._range_noise(xy)
        if n <= 0.0 or self._origin is None:
            return self._R
        u = np.asarray(xy[:2], dtype=float) - self._origin
        norm = float(np.hypot(*u))
        if norm < 1e-6:
            return self._R
        u /= norm
        return self._R + n * n * np.outer(u, u)

    def target_ok(self, tid: int | None, t: float) -> bool:
        """Whether track ``tid`` has a following point fresh enough to drive to.

        With fusion, a track whose fuser has lost the person (or never had a usable pose) has
        no target at all: the predictor could not bridge the gap, so nothing is coasted.
        """
        tr = self.tracks.get(tid) if tid is not None else None
        if tr is None:
            return False
        if tr.fuser is not None and (tr.fused is None or tr.fused.point is None):
            return False
        return t - tr.last_point <= self.config.lost_after

    def time_to_lost(self, tid: int | None, t: float) -> float:
        """Seconds [s] before track ``tid``'s target is declared lost if nothing refreshes it:
        ``lost_after`` less its following point's age, and with fusion at most the fuser's
        ``max_bridge`` less how long the point joints have gone unobserved. ``inf`` while the
        point is fresh this tick (observed now: nothing is running out), 0 with no target."""
        if not self.target_ok(tid, t):
            return 0.0
        tr = self.tracks[tid]  # type: ignore[index]
        age = t - tr.last_point
        unobserved = tr.fused.unobserved_for if tr.fuser is not None and tr.fused is not None else 0.0
        if age <= 0.0 and unobserved <= 0.0:
            return math.inf
        left = self.config.lost_after - age
        if tr.fuser is not None:
            left = min(left, tr.fuser.config.max_bridge - unobserved)
        return max(left, 0.0)

    def confirmed(self) -> list[Track]:
        return [tr for tr in self.tracks.values() if tr.hits >= self.config.confirm_hits]
