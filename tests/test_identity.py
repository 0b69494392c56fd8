"""Identity evidence: the lock owner's appearance, and doubt when someone else is behind her track."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.perception.identity import (
    IdentityGuard,
    appearance_distance,
    chromaticity,
    crop_appearance,
    part_polygons,
)
from agribot.sim.simulator import APPEARANCE_SIGMA

ANA = np.concatenate([chromaticity(np.array([0.8, 0.2, 0.2])), chromaticity(np.array([0.2, 0.2, 0.6]))])
BOB = np.concatenate([chromaticity(np.array([0.3, 0.6, 0.3])), chromaticity(np.array([0.2, 0.2, 0.6]))])


def test_chromaticity_ignores_brightness() -> None:
    rgb = np.array([0.6, 0.3, 0.1])
    assert chromaticity(rgb * 0.4) == pytest.approx(chromaticity(rgb))
    assert chromaticity(rgb).sum() == pytest.approx(1.0)
    assert np.isnan(chromaticity(np.zeros(3))).all()


def test_distance_uses_the_parts_both_have() -> None:
    top_only = ANA.copy()
    top_only[3:] = np.nan
    assert appearance_distance(top_only, ANA) == 0.0
    assert appearance_distance(ANA, BOB) == pytest.approx(np.linalg.norm(ANA[:3] - BOB[:3]) / 2)
    nothing = np.full(6, np.nan)
    assert np.isnan(appearance_distance(nothing, ANA))


def _feed(guard: IdentityGuard, track: int, desc: np.ndarray, t0: float, seconds: float,
          rng: np.random.Generator) -> float:  # fmt: skip
    t = t0
    for _ in range(round(seconds * 10)):
        guard.observe(track, t, desc + rng.normal(0.0, APPEARANCE_SIGMA, 6))
        t = round(t + 0.1, 6)
    return t


def test_a_swapped_track_raises_doubt_within_a_second_and_the_owner_never_does() -> None:
    rng = np.random.default_rng(0)
    guard = IdentityGuard()
    t = _feed(guard, 1, ANA, 0.0, 3.0, rng)
    guard.enrol(1, t - 0.1)
    for _ in range(600):  # a minute of her, at the simulator's noise: no doubt
        t = _feed(guard, 1, ANA, t, 0.1, rng)
        assert guard.doubt(1, t - 0.1) is None
    doubted_at = None
    for k in range(20):  # bob's detections now feed her track
        t = _feed(guard, 1, BOB, t, 0.1, rng)
        if guard.doubt(1, t - 0.1) is not None:
            doubted_at = k + 1
            break
    assert doubted_at is not None and doubted_at <= 10


def test_the_lost_owner_is_recognised_on_a_new_track_and_a_stranger_is_not() -> None:
    rng = np.random.default_rng(1)
    guard = IdentityGuard()
    t = _feed(guard, 1, ANA, 0.0, 3.0, rng)
    guard.enrol(1, t - 0.1)
    guard.forget(1)  # her track was lost: the reference stays
    t = _feed(guard, 7, ANA, t, 1.0, rng)
    _feed(guard, 8, BOB, t - 1.0, 1.0, rng)
    assert guard.looks_like_owner(7, t - 0.1) and not guard.looks_like_owner(8, t - 0.1)
    guard.release()  # she unlocked: nobody is the owner any more
    assert not guard.looks_like_owner(7, t - 0.1)


def test_too_few_frames_say_nothing() -> None:
    guard = IdentityGuard(min_frames=4)
    for k in range(3):
        guard.observe(1, k * 0.1, BOB)
    guard.reference, guard.owner_track = ANA, 1
    assert guard.doubt(1, 0.2) is None


def test_crop_appearance_reads_the_torso_and_thigh_colours() -> None:
    img = np.zeros((200, 200, 3), np.uint8)
    img[40:100, 60:140] = (40, 40, 200)  # BGR: a red shirt
    img[100:160, 60:140] = (180, 60, 60)  # blue trousers
    kp = np.zeros((17, 3))
    kp[:, 2] = 0.9
    kp[[5, 6, 11, 12], :2] = [[135, 45], [65, 45], [130, 98], [70, 98]]  # left/right shoulders, hips
    kp[[13, 14], :2] = [[130, 155], [70, 155]]
    desc = crop_appearance(img, kp)
    assert desc[:3] == pytest.approx(chromaticity(np.array([200, 40, 40])), abs=0.03)
    assert desc[3:] == pytest.approx(chromaticity(np.array([60, 60, 180])), abs=0.08)
    kp[[6, 12], 2] = 0.0  # her right side out of the image: the strip along her left side
    assert crop_appearance(img, kp)[:3] == pytest.approx(chromaticity(np.array([200, 40, 40])), abs=0.03)
    kp[[13, 14], 2] = 0.1  # no knee seen: no leg colour
    assert np.isnan(crop_appearance(img, kp)[3:]).all()


def test_with_the_hips_hidden_the_chest_band_or_the_sleeve_gives_the_shirt_colour() -> None:
    img = np.zeros((200, 200, 3), np.uint8)
    img[40:100, 60:140] = (40, 40, 200)  # BGR: a red shirt
    img[100:200] = (40, 160, 40)  # a green crop row hides her from the hips down
    kp = np.zeros((17, 3))
    kp[[5, 6, 7, 8], :2] = [[135, 45], [65, 45], [130, 80], [70, 80]]  # shoulders, elbows hanging 35 px lower
    kp[[5, 6, 7, 8], 2] = 0.9
    top, bottom = part_polygons(kp)
    assert bottom is None and top is not None
    assert top[:, 1].max() == pytest.approx(45 + 0.5 * 70)  # half a shoulder width deep, above the elbows
    desc = crop_appearance(img, kp)
    assert desc[:3] == pytest.approx(chromaticity(np.array([200, 40, 40])), abs=0.03)
    assert np.isnan(desc[3:]).all()
    kp[6, 2] = 0.1  # side-on, her right shoulder hidden: the strip along her left upper arm
    top, _ = part_polygons(kp)
    assert top is not None and top[:, 0].min() > 120
    assert crop_appearance(img, kp)[:3] == pytest.approx(chromaticity(np.array([200, 40, 40])), abs=0.03)
    kp[7, :2] = [165, 50]  # that arm held out sideways: no top
    assert np.isnan(crop_appearance(img, kp)).all()
    kp[6, 2] = 0.9
    kp[[7, 8], 1] = 20.0  # both shoulders seen, both elbows above them (arms up): no top
    assert np.isnan(crop_appearance(img, kp)).all()


def _swap_run(swap_at: float | None, appearance_cost: float = 0.0) -> list:  # type: ignore[type-arg]
    """Ana (track 1) locks and has the robot follow; bob walks beside her. At ``swap_at`` [s] the two
    step past each other in one tick, so the tracker hands ana's track to bob (its appearance term is
    off unless ``appearance_cost`` is given: the guard is the last line when the association itself
    is fooled, e.g. by similar clothes); at 6.5 s a "pause" comes from track 1. Returns the tree's
    decisions after ana's lock and follow."""
    from agribot.core.contracts import CommandEvent, Snapshot
    from agribot.navigation.localisation import PoseEstimate
    from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig
    from agribot.stack.glue import follow_lock_owner, identity_evidence, people_in_view
    from behaviours.keys import tree_namespace
    from behaviours.modes import TreeConfig
    from behaviours.tree import create_tree, snapshot_writer, tree_reader

    rng = np.random.default_rng(2)
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.0)
    tracker, guard = PersonTracker(TrackerConfig(appearance_cost=appearance_cost), 0.1), IdentityGuard()
    ns = tree_namespace()
    tree, writer, reader = create_tree(TreeConfig(namespace=ns)), snapshot_writer(ns), tree_reader(ns)
    skel = np.zeros((17, 4))
    out = []
    for k in range(80):
        t = round(k * 0.1, 6)
        swapped = swap_at is not None and t >= swap_at
        ya, yb = (0.4, -0.4) if not swapped else (-0.4, 0.4)  # ana's and bob's lateral positions [m]
        obs = [Observation(skel, np.array([4.0, y, 0.0]), np.array([4.0, y]), p, d + rng.normal(0, APPEARANCE_SIGMA, 6))
               for y, p, d in ((ya, 0, ANA), (yb, 1, BOB))]  # fmt: skip
        tracker.update(t, obs, lambda xy: True, pose)
        locked = reader.locked_id if reader.exists("locked_id") else None
        doubt, owners = identity_evidence(guard, tracker, t, locked)
        track_of_ana = next(tr.id for tr in tracker.tracks.values() if tr.last_person == 0)
        cmds = []
        if k == 30:
            cmds = [CommandEvent(track_of_ana, "left_hand_wave", "lock", t, 0.95)]
        elif k == 31:
            cmds = [CommandEvent(track_of_ana, "left_hand_come", "follow", t, 0.95)]
        elif k == 65:  # 1.5 s after the swap
            cmds = [CommandEvent(1, "left_fist", "pause", t, 0.95)]
        writer.snapshot = Snapshot(t=t, pose=(0.0, 0.0, 0.0), commands=tuple(cmds),
                                   people=tuple(people_in_view(tracker, pose, t)),
                                   known_tracks=frozenset(tracker.tracks), identity_doubt=doubt,
                                   owner_tracks=owners)  # fmt: skip
        tree.tick()
        follow_lock_owner(guard, locked, reader.locked_id, reader.decisions, t)
        if k > 31:
            out += reader.decisions
    return out


def test_a_command_from_the_locked_track_after_a_swap_is_not_obeyed() -> None:
    decisions = _swap_run(swap_at=5.0)
    release = [d for d in decisions if d.command == "release"]
    assert release and "identity doubt" in release[0].reason and release[0].t < 6.5
    pause = next(d for d in decisions if d.command == "pause")
    assert not pause.accepted


def test_the_tracker_keeps_her_track_by_her_clothes_so_she_is_still_obeyed() -> None:
    decisions = _swap_run(swap_at=5.0, appearance_cost=4.0)  # TrackerConfig's default
    assert not [d for d in decisions if d.command == "release"]
    assert next(d for d in decisions if d.command == "pause").accepted


def test_without_a_swap_the_locked_worker_is_obeyed() -> None:
    decisions = _swap_run(swap_at=None)
    assert not [d for d in decisions if d.command == "release"]
    assert next(d for d in decisions if d.command == "pause").accepted


def _reid_run(gap_s: float, reappear: tuple[float, float], desc: np.ndarray) -> tuple[int | None, str]:
    """Ana locks (track 1) and has the robot follow; she is unseen for ``gap_s`` seconds (her
    track is dropped), then a new track appears at ``reappear`` with appearance ``desc``.
    Returns (locked track, mode) 2 s later."""
    from agribot.core.contracts import CommandEvent, Snapshot
    from agribot.navigation.localisation import PoseEstimate
    from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig
    from agribot.stack.glue import follow_lock_owner, identity_evidence, people_in_view
    from behaviours.keys import tree_namespace
    from behaviours.modes import TreeConfig
    from behaviours.tree import create_tree, snapshot_writer, tree_reader

    rng = np.random.default_rng(3)
    pose = PoseEstimate(0.0, 0.0, 0.0, 0.0)
    tracker, guard = PersonTracker(TrackerConfig(drop_in_view=1.0), 0.1), IdentityGuard()
    ns = tree_namespace()
    tree, writer, reader = create_tree(TreeConfig(namespace=ns)), snapshot_writer(ns), tree_reader(ns)
    skel = np.zeros((17, 4))
    gone_from, back_at = 4.0, 4.0 + gap_s
    for k in range(round((back_at + 2.0) * 10)):
        t = round(k * 0.1, 6)
        obs = []
        if t < gone_from:
            obs = [Observation(skel, np.array([4.0, 0.0, 0.0]), np.array([4.0, 0.0]), 0,
                               ANA + rng.normal(0, APPEARANCE_SIGMA, 6))]  # fmt: skip
        elif t >= back_at:
            xy = np.array(reappear)
            obs = [Observation(skel, np.array([*xy, 0.0]), xy, 0, desc + rng.normal(0, APPEARANCE_SIGMA, 6))]
        tracker.update(t, obs, lambda xy: True, pose)
        locked = reader.locked_id if reader.exists("locked_id") else None
        doubt, owners = identity_evidence(guard, tracker, t, locked)
        cmds = ()
        if k in (30, 31):
            cmds = (CommandEvent(1, "g", "lock" if k == 30 else "follow", t, 0.95),)
        writer.snapshot = Snapshot(t=t, pose=(0.0, 0.0, 0.0), commands=cmds,
                                   people=tuple(people_in_view(tracker, pose, t)),
                                   known_tracks=frozenset(tracker.tracks), identity_doubt=doubt,
                                   owner_tracks=owners)  # fmt: skip
        tree.tick()
        follow_lock_owner(guard, locked, reader.locked_id, reader.decisions, t)
    return reader.locked_id, reader.mode.value


def test_the_lock_follows_her_to_a_new_track_where_she_could_have_walked() -> None:
    locked, mode = _reid_run(gap_s=2.0, reappear=(4.5, 0.5), desc=ANA)
    assert locked is not None and locked != 1 and mode == "follow"


def test_no_reidentification_of_a_stranger_or_of_her_look_alike_too_far_away() -> None:
    # her lock stays with her lost track (the robot holds and waits for her)
    assert _reid_run(gap_s=2.0, reappear=(4.5, 0.5), desc=BOB) == (1, "follow")
    assert _reid_run(gap_s=1.5, reappear=(12.0, 3.0), desc=ANA) == (1, "follow")  # 8.5 m in 1.5 s
