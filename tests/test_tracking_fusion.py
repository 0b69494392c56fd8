"""Seed 001 Eq 1-2 fusion, the per-track fuser's history and its refusal to invent points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agribot.core.skeleton import LOWER_LIMB_JOINTS
from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import (
    HIP_PER_SHOULDER,
    ConstantVelocityPredictor,
    FusionConfig,
    LowerLimbFuser,
    fuse,
    fusion_weight,
)
from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig, robot_to_world

LIMB_OFFSETS = np.array([[0.0, 0.1, 0.9], [0.0, -0.1, 0.9], [0.05, 0.1, 0.48], [-0.05, -0.1, 0.48],
                         [0.1, 0.1, 0.07], [-0.1, -0.1, 0.07]])  # fmt: skip
POSE0 = PoseEstimate(0.0, 0.0, 0.0, 0.0)


def skeleton_at(x: float, y: float, conf: float = 0.95, hidden: tuple[int, ...] = ()) -> np.ndarray:
    """A robot-frame (17, 4) skeleton with its lower limbs around (x, y); rows in ``hidden``
    (indices into the six lower-limb joints) get a low confidence and a wrong position."""
    s = np.full((17, 4), np.nan)
    s[:, 3] = 0.0
    s[5:7] = [[x, y + 0.2, 1.4, conf], [x, y - 0.2, 1.4, conf]]  # shoulders
    for i, j in enumerate(LOWER_LIMB_JOINTS):
        s[j, :3] = LIMB_OFFSETS[i] + (x, y, 0.0)
        s[j, 3] = conf
        if i in hidden:
            s[j, :3] = (x - 0.8, y, 0.5)  # the leaf in front
            s[j, 3] = 0.2
    return s


def true_point(x: float, y: float) -> np.ndarray:
    return LIMB_OFFSETS[:4].mean(axis=0) + np.array([x, y, 0.0])


def test_fusion_weight_is_seed_001_eq_2() -> None:
    c = np.array([0.0, 0.5, 0.65, 0.8, 1.0])
    w = fusion_weight(c)
    np.testing.assert_allclose(w, 1.0 / (1.0 + np.exp(-20.0 * (c - 0.65))))
    assert w[2] == pytest.approx(0.5)
    assert w[0] < 1e-5 and w[-1] > 0.999
    assert np.all(np.diff(w) > 0)
    assert fusion_weight(np.array([np.nan]))[0] < 1e-5  # a NaN confidence is no confidence


def test_fuse_is_eq_1_and_ignores_non_finite_observations() -> None:
    obs = np.array([[1.0, 0.0, 0.5], [np.nan, 0.0, 0.5], [np.inf, 0.0, 0.5]])
    pred = np.array([[2.0, 0.0, 0.5], [3.0, 0.0, 0.5], [4.0, 0.0, 0.5]])
    fused, w = fuse(obs, np.array([0.65, 0.99, 0.99]), pred)
    assert fused[0, 0] == pytest.approx(1.5)  # ω = 0.5 at c = 0.65
    assert w[1] == 0.0 and w[2] == 0.0  # non-finite joints never count, whatever their confidence
    np.testing.assert_allclose(fused[1:], pred[1:])
    assert np.isfinite(fused).all()


def walk_fuser(config: FusionConfig | None = None) -> LowerLimbFuser:
    return LowerLimbFuser(ConstantVelocityPredictor(0.1), config or FusionConfig(), 0.1)


def test_fused_pose_bridges_a_hidden_lower_body_and_feeds_the_next_prediction() -> None:
    fuser = walk_fuser()
    v = 0.8  # [m/s] straight walking: constant velocity predicts it exactly
    for k in range(10):
        fp = fuser.step(0.1 * k, skeleton_at(2.0 + v * 0.1 * k, 0.3), POSE0)
        assert fp.status == "observed"
    for k in range(10, 16):  # the whole lower body behind leaves for 0.6 s
        fp = fuser.step(0.1 * k, skeleton_at(2.0 + v * 0.1 * k, 0.3, hidden=tuple(range(6))), POSE0)
        assert fp.status == "bridged" and fp.point is not None
        np.testing.assert_allclose(fp.point, true_point(2.0 + v * 0.1 * k, 0.3), atol=0.01)
        # the merged pose is the last history entry (Eq 1's feedback), stored in the world frame
        np.testing.assert_allclose(fuser.history[-1][:, :3], fp.joints, atol=1e-9)
    fp = fuser.step(1.6, skeleton_at(2.0 + v * 1.6, 0.3), POSE0)
    assert fp.status == "observed"


def test_partial_occlusion_takes_hidden_joints_from_the_prediction() -> None:
    fuser = walk_fuser()
    for k in range(5):
        fuser.step(0.1 * k, skeleton_at(3.0, 0.0), POSE0)
    fp = fuser.step(0.5, skeleton_at(3.0, 0.0, hidden=(1, 3)), POSE0)  # right hip and knee (seed frame 0)
    assert fp.weights[1] < 0.01 and fp.weights[0] > 0.99
    np.testing.assert_allclose(fp.point, true_point(3.0, 0.0), atol=0.01)  # the leaf's depth is not used


def test_a_burst_longer_than_the_bridge_loses_the_person_instead_of_guessing() -> None:
    fuser = walk_fuser(FusionConfig(max_bridge=0.5))
    for k in range(5):
        fuser.step(0.1 * k, skeleton_at(3.0, 0.0), POSE0)
    statuses = [fuser.step(0.1 * k, None, POSE0) for k in range(5, 12)]
    assert [s.status for s in statuses[:5]] == ["bridged"] * 5
    assert statuses[5].status == "lost" and statuses[5].point is None
    assert statuses[6].point is None  # and it does not come back without an observation
    fp = fuser.step(1.2, skeleton_at(3.0, 0.0), POSE0)  # seen again: a fresh history
    assert fp.status == "observed" and len(fuser.history) == 1


def test_a_hip_hidden_for_long_stays_beside_the_seen_one_at_the_bodys_width() -> None:
    """Eval seeds 135376, 135430: a bystander beside the robot's front, one hip in the image for
    seconds. Once the other hip and the knees go stale (unseen past the bridge) the point stays at
    the pelvis, the hip re-placed at the width learnt while both were seen, instead of jumping half
    a pelvis onto the seen hip."""
    fuser = walk_fuser()
    for k in range(10):
        fuser.step(0.1 * k, skeleton_at(1.5, 0.9), POSE0)
    points = [fuser.step(0.1 * k, skeleton_at(1.5, 0.9, hidden=(1, 2, 3, 4, 5)), POSE0).point for k in range(10, 40)]
    assert fuser.unseen[1] > fuser.config.max_bridge  # the hidden hip has gone stale
    for p in points:
        np.testing.assert_allclose(p[:2], true_point(1.5, 0.9)[:2], atol=0.03)
    assert fuser.hip_width == pytest.approx(0.2)


@pytest.mark.parametrize("anchor", [True, False])
def test_a_crouching_worker_with_hidden_hips_stays_on_her_seen_knees(anchor: bool) -> None:
    """Hips-only point, both hips hidden for 3 s (three bridges) while the knees are seen: with
    the knee anchor she stays observed where her knees are; without it she is lost after the bridge."""
    fuser = walk_fuser(FusionConfig(following_point="hips", knee_anchor=anchor))
    for k in range(5):
        fuser.step(0.1 * k, skeleton_at(3.0, 0.0), POSE0)
    x = 3.0
    steps = []
    for k in range(5, 35):  # she drifts 2 cm per tick along the row, hips behind her thighs
        x -= 0.02
        steps.append(fuser.step(0.1 * k, skeleton_at(x, 0.0, hidden=(0, 1)), POSE0))
    if not anchor:
        assert any(s.status == "lost" for s in steps)
        return
    assert all(s.status == "observed" and s.point is not None for s in steps)
    hips = LIMB_OFFSETS[:2].mean(axis=0) + np.array([x, 0.0, 0.0])
    np.testing.assert_allclose(steps[-1].point[:2], hips[:2], atol=0.06)  # carried on the knees for 3 s


def test_every_joint_hidden_or_non_finite_gives_no_point() -> None:
    fuser = walk_fuser()
    nothing = np.full((17, 4), np.nan)
    nothing[:, 3] = 0.0
    assert fuser.step(0.0, nothing, POSE0).point is None
    garbage = skeleton_at(3.0, 0.0)
    garbage[list(LOWER_LIMB_JOINTS), 0] = [np.inf, np.nan, np.inf, np.nan, np.inf, np.nan]
    fp = fuser.step(0.1, garbage, POSE0)
    assert fp.point is None and fp.status == "waiting"


def test_history_is_kept_in_the_world_frame_while_the_robot_turns() -> None:
    fuser = walk_fuser()
    person = np.array([4.0, 1.0])  # standing still in the world
    for k in range(12):
        pose = PoseEstimate(0.2 * k, 0.0, 0.05 * k, 0.0)  # robot drives and turns
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        dx, dy = person - (pose.x, pose.y)
        rx, ry = c * dx + s * dy, -s * dx + c * dy
        hidden = tuple(range(6)) if k >= 8 else ()
        fp = fuser.step(0.1 * k, skeleton_at(rx, ry, hidden=hidden), pose)
        world = robot_to_world(fp.point, pose)
        np.testing.assert_allclose(world, person + LIMB_OFFSETS[:4, :2].mean(axis=0), atol=0.01)


def test_predictor_frame_period_must_match_the_tick() -> None:
    with pytest.raises(ValueError, match="per frame"):
        LowerLimbFuser(ConstantVelocityPredictor(0.1), FusionConfig(), 0.05)


def _observation(skel: np.ndarray, pose: PoseEstimate = POSE0) -> Observation:
    from agribot.perception.geometry import following_point

    point = following_point(skel, "hips_knees")
    vis = skel[skel[:, 3] >= 0.3, :2]
    anchor = point[:2] if point is not None else vis.mean(axis=0)
    return Observation(skel, point, robot_to_world(anchor, pose), 0)


def fused_tracker(max_bridge: float = 0.5) -> PersonTracker:
    cfg = FusionConfig(max_bridge=max_bridge)
    return PersonTracker(TrackerConfig(), 0.1, lambda: LowerLimbFuser(ConstantVelocityPredictor(0.1), cfg, 0.1))


def test_tracker_target_is_lost_when_the_burst_outlasts_the_bridge() -> None:
    tracker = fused_tracker(max_bridge=0.5)
    for k in range(10):
        tracker.update(0.1 * k, [_observation(skeleton_at(3.0, 0.0))], lambda xy: True, POSE0)
    (tid,) = tracker.tracks
    ok = []
    for k in range(10, 20):  # legs hidden; the upper body is still detected
        tracker.update(0.1 * k, [_observation(skeleton_at(3.0, 0.0, hidden=tuple(range(6))))],
                       lambda xy: True, POSE0)  # fmt: skip
        ok.append(tracker.target_ok(tid, 0.1 * k))
    assert ok[:5] == [True] * 5  # bridged by prediction
    assert not any(ok[5:])  # then lost: the robot stops rather than follow a guess
    assert tid in tracker.tracks  # the person is still tracked (by the upper body), just not followed


def test_time_to_lost_counts_down_the_bridge() -> None:
    tracker = fused_tracker(max_bridge=0.5)
    for k in range(10):
        tracker.update(0.1 * k, [_observation(skeleton_at(3.0, 0.0))], lambda xy: True, POSE0)
    (tid,) = tracker.tracks
    assert tracker.time_to_lost(tid, 0.9) == math.inf  # observed this tick: nothing runs out
    left = []
    for k in range(10, 17):
        tracker.update(0.1 * k, [_observation(skeleton_at(3.0, 0.0, hidden=tuple(range(6))))],
                       lambda xy: True, POSE0)  # fmt: skip
        left.append(tracker.time_to_lost(tid, 0.1 * k))
    np.testing.assert_allclose(left[:5], [0.4, 0.3, 0.2, 0.1, 0.0], atol=1e-9)  # max_bridge less unobserved
    assert left[5:] == [0.0, 0.0]  # lost
    assert tracker.time_to_lost(None, 1.6) == 0.0


def test_a_detection_whose_legs_stand_behind_leaves_is_placed_by_its_clearly_seen_joints() -> None:
    """Legs in a crop row come back at the leaves' depth at 0.4 confidence: the observation's
    position is the median of the clearly seen joints, not the legs' point 0.8 m nearer."""
    from agribot.stack.glue import observation

    skel = skeleton_at(3.0, 0.5, hidden=tuple(range(6)))
    skel[LOWER_LIMB_JOINTS, 3] = 0.4  # seen, unsurely, at the leaf in front
    skel[[0, 7, 8, 9, 10]] = [[3.0, 0.5, 1.6, 0.9], [3.0, 0.75, 1.1, 0.9], [3.0, 0.25, 1.1, 0.9],
                              [2.7, 0.8, 1.0, 0.9], [3.0, 0.2, 0.9, 0.9]]  # head, elbows, wrists (one held out)
    ob = observation(skel, "hips", POSE0)
    assert ob is not None and ob.point is not None and ob.point[0] == pytest.approx(2.2)  # still the leg point
    np.testing.assert_allclose(ob.world, [3.0, 0.5], atol=0.05)
    skel[[0, 7, 8, 9, 10], 3] = 0.0  # only the shoulders clear: too few, the legs' point it is
    assert observation(skel, "hips", POSE0).world[0] == pytest.approx(2.2)


def test_tracker_drops_non_finite_observations_and_points() -> None:
    tracker = PersonTracker(TrackerConfig(), 0.1)
    skel = skeleton_at(3.0, 0.0)
    bad = Observation(skel, np.array([np.nan, 0.0, 0.5]), np.array([3.0, 0.0]), 0)
    tracker.update(0.0, [Observation(skel, None, np.array([np.nan, np.inf]), 0)], lambda xy: True)
    assert not tracker.tracks
    tracker.update(0.0, [_observation(skel)], lambda xy: True)
    tracker.update(0.1, [_observation(skel)], lambda xy: True)
    (tid,) = tracker.tracks
    for k in range(2, 15):
        tracker.update(0.1 * k, [bad], lambda xy: True)
        assert np.isfinite(tracker.tracks[tid].position).all()
    assert not tracker.target_ok(tid, 1.4)  # NaN points never refreshed the target


def test_fusion_needs_the_robot_pose() -> None:
    with pytest.raises(ValueError, match="pose"):
        fused_tracker().update(0.0, [], lambda xy: True)


def test_the_seen_upper_body_anchors_predicted_legs_when_the_person_stops_unseen() -> None:
    """Constant velocity keeps walking; the shoulders say the person stopped (torso anchor)."""
    results = {}
    for anchor in (False, True):
        fuser = walk_fuser(FusionConfig(torso_anchor=anchor, max_bridge=2.0))
        x = 2.0
        for k in range(10):
            x = 2.0 + 0.1 * k
            fuser.step(0.1 * k, skeleton_at(x, 0.0), POSE0)
        for k in range(10, 16):  # stopped at x, legs hidden, shoulders still seen
            fp = fuser.step(0.1 * k, skeleton_at(x, 0.0, hidden=tuple(range(6))), POSE0)
        results[anchor] = abs(fp.point[0] - true_point(x, 0.0)[0])
    assert results[False] > 0.4  # extrapolated 0.6 s at 1 m/s
    assert results[True] < 0.03


def test_the_torso_anchor_keeps_a_runaway_prediction_on_the_person() -> None:
    class Runaway(ConstantVelocityPredictor):
        def predict(self, history: np.ndarray) -> np.ndarray:
            out = super().predict(history)
            out[..., 0] += 0.3  # a predictor drifting 0.3 m a frame
            return out

    free = LowerLimbFuser(Runaway(0.1), FusionConfig(torso_anchor=False, max_bridge=5.0), 0.1)
    anchored = LowerLimbFuser(Runaway(0.1), FusionConfig(max_bridge=5.0), 0.1)
    for k in range(5):
        free.step(0.1 * k, skeleton_at(3.0, 0.0), POSE0)
        anchored.step(0.1 * k, skeleton_at(3.0, 0.0), POSE0)
    hidden = skeleton_at(3.0, 0.0, hidden=tuple(range(6)))
    for k in range(5, 10):
        a, b = free.step(0.1 * k, hidden, POSE0), anchored.step(0.1 * k, hidden, POSE0)
    assert a.point[0] - true_point(3.0, 0.0)[0] > 1.0
    assert abs(b.point[0] - true_point(3.0, 0.0)[0]) < 0.03


class _Hold(ConstantVelocityPredictor):
    """Predicts that nothing moves."""

    def predict(self, history: np.ndarray) -> np.ndarray:
        return np.repeat(history[-1:, :, :3], self.frames_out, axis=0)


def _turned(x: float, yaw: float, hidden: tuple[int, ...] = ()) -> np.ndarray:
    """skeleton_at, turned by ``yaw`` [rad] about the pelvis (shoulders too)."""
    s = skeleton_at(x, 0.0, hidden=hidden)
    c, sn = math.cos(yaw), math.sin(yaw)
    for j in [5, 6, *LOWER_LIMB_JOINTS]:
        if s[j, 3] >= 0.5:
            dx, dy = s[j, 0] - x, s[j, 1]
            s[j, 0], s[j, 1] = x + c * dx - sn * dy, sn * dx + c * dy
    return s


def test_a_hidden_hip_turns_with_the_seen_shoulders() -> None:
    errors = {}
    for yaw_align in (False, True):
        fuser = LowerLimbFuser(_Hold(0.1), FusionConfig(yaw_align=yaw_align, align=False), 0.1)
        for k in range(5):
            fuser.step(0.1 * k, _turned(3.0, 0.0), POSE0)
        for k in range(5, 9):  # turning on the spot, right hip and knee behind leaves
            yaw = 0.15 * (k - 4)
            fp = fuser.step(0.1 * k, _turned(3.0, yaw, hidden=(1, 3)), POSE0)
        truth = _turned(3.0, yaw)[12, :2]  # right hip
        errors[yaw_align] = float(np.hypot(*(fp.joints[1, :2] - truth)))
    assert errors[True] < 0.02 < errors[False]


def _leaning(x: float, lean: float, hidden: tuple[int, ...] = ()) -> np.ndarray:
    """skeleton_at with the shoulders ``lean`` [m] nearer the robot than the pelvis."""
    s = skeleton_at(x, 0.0, hidden=hidden)
    s[5:7, 0] -= lean
    return s


@pytest.mark.parametrize("slack", [True, False])
def test_a_worker_straightening_up_unseen_legs_is_not_taken_to_step_back(slack: bool) -> None:
    """Eval seed 135876: she leant 0.25 m over the robot to load, her legs left the image and she
    straightened up where she stood. The rigid shoulder-to-pelvis offset took her pelvis as far
    back as her shoulders came; the learnt lean now absorbs it."""
    fuser = LowerLimbFuser(_Hold(0.1), FusionConfig(lean_slack=slack), 0.1)
    for k in range(20):  # the offset learnt while she leans and her legs are seen
        fuser.step(0.1 * k, _leaning(1.0, 0.25), POSE0)
    hidden = tuple(range(6))
    for k, lean in enumerate((0.2, 0.12, 0.05, 0.0), start=20):
        fp = fuser.step(0.1 * k, _leaning(1.0, lean, hidden), POSE0)
    error = fp.point[0] - true_point(1.0, 0.0)[0]
    if not slack:
        assert error > 0.2  # taken to have stepped back as far as her shoulders came
        return
    assert abs(error) < 0.01


def test_a_track_started_with_one_hip_seen_puts_the_other_beside_it_along_the_shoulders() -> None:
    """Eval seed 137202: her track restarted with her near hip and knee behind the crate, her side
    to the robot. Copying the seen hip left the point on her far side; placed along the shoulder
    line at ``HIP_PER_SHOULDER`` of their width, the hidden hip is on her near side."""
    side_on = _turned(1.5, math.pi / 2, hidden=(0, 2))  # left hip and knee 0.1 m nearer, hidden
    far_hip, shoulder_width = 1.6, 0.4  # the seen right hip's x; _turned's shoulders, 1.3 and 1.7
    points = {}
    for beside in (True, False):
        fuser = LowerLimbFuser(_Hold(0.1), FusionConfig(hip_beside=beside), 0.1)
        fp = fuser.step(0.0, side_on, POSE0)
        assert fp.status == "observed"
        points[beside] = fp.point[0]
    placed = far_hip - HIP_PER_SHOULDER * shoulder_width
    assert points[True] == pytest.approx((placed + 2 * far_hip) / 3, abs=0.005)  # both hips and the seen knee
    assert points[False] == pytest.approx(far_hip, abs=0.005)  # the seen hip and knee only
    truth = true_point(1.5, 0.0)[0]
    assert abs(points[True] - truth) < 0.01 < abs(points[False] - truth)


@pytest.mark.parametrize("beside", [True, False])
def test_a_hip_never_seen_with_its_partner_turns_with_her_shoulders(beside: bool) -> None:
    """Eval seed 137202 again: with that hip still hidden she turned from side-on to facing the
    robot. No yaw offset is learnt while the hips are never seen together, so the hidden hip is
    kept along the seen shoulders; before, it stayed on the first frame's side."""
    fuser = LowerLimbFuser(_Hold(0.1), FusionConfig(hip_beside=beside), 0.1)
    for k, yaw in enumerate(np.linspace(math.pi / 2, 0.0, 7)):
        fp = fuser.step(0.1 * k, _turned(1.5, float(yaw), hidden=(0, 2)), POSE0)
    error = float(np.hypot(*(fp.point[:2] - true_point(1.5, 0.0)[:2])))
    if beside:
        assert error < 0.03
    else:
        assert error > 0.05
