"""Stable identities: tracks keep their person through crossings; switches are counted and checked."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from agribot.mission import MissionError, parse_mission
from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig
from agribot.report.expectations import check, metrics
from agribot.report.recorder import Recorder
from agribot.sim.simulator import Simulator

TWO = """name: two
duration: 5
workers:
  - {id: ana, pose: [3, 0, 0]}
  - {id: ben, pose: [3, 2, 0]}
"""


def _obs(xy: tuple[float, float], person: int) -> Observation:
    skel = np.full((17, 4), np.nan)
    skel[:, 3] = 0.0
    skel[[11, 12], :] = [[xy[0], xy[1] + 0.1, 0.9, 0.95], [xy[0], xy[1] - 0.1, 0.9, 0.95]]
    return Observation(skel, np.array([xy[0], xy[1], 0.9]), np.asarray(xy, float), person)


def test_people_crossing_half_a_metre_apart_keep_their_tracks() -> None:
    tracker = PersonTracker(TrackerConfig(), 0.1)
    for k in range(60):
        t = 0.1 * k
        ana = (2.0 + 0.5 * t, 3.5)  # along the furrow
        ben = (4.0 + 0.3, 6.5 - 0.9 * t)  # across it, passing 0.3 m beyond ana at t ~ 3.3 s
        obs = [_obs(ana, 0), _obs(ben, 1)]
        tracker.update(t, obs[::-1] if k % 2 else obs, lambda xy: True)  # order must not matter
    assert len(tracker.tracks) == 2
    for tr in tracker.tracks.values():
        assert len(tr.person_votes) == 1, tr.person_votes  # never saw anyone else


ANA_LOOK = np.array([0.5, 0.3, 0.2, 0.3, 0.3, 0.4])  # red top, bluish trousers (chromaticity)
BEN_LOOK = np.array([0.25, 0.45, 0.3, 0.33, 0.34, 0.33])  # green top, grey trousers


def _stepping_past(config: TrackerConfig) -> PersonTracker:
    """Ana and Ben stand 0.3 m apart for 1 s, step past each other in one tick (each detection lands
    where the *other* track is) and stand there; descriptors with the simulator's noise."""
    rng = np.random.default_rng(7)
    tracker = PersonTracker(config, 0.1)
    for k in range(30):
        a, b = ((3.0, 0.0), (3.0, 0.3)) if k < 10 else ((3.0, 0.3), (3.0, 0.0))
        obs = [replace(_obs(a, 0), appearance=ANA_LOOK + rng.normal(0.0, 0.012, 6)),
               replace(_obs(b, 1), appearance=BEN_LOOK + rng.normal(0.0, 0.012, 6))]
        tracker.update(0.1 * k, obs, lambda xy: True)
    return tracker


def test_people_stepping_past_each_other_keep_their_tracks_by_their_clothes() -> None:
    tracker = _stepping_past(TrackerConfig())
    assert len(tracker.tracks) == 2
    assert all(len(tr.person_votes) == 1 for tr in tracker.tracks.values())
    # Position alone cannot tell them apart: the same steps swap the tracks without the appearance term.
    blind = _stepping_past(TrackerConfig(appearance_cost=0.0))
    assert any(len(tr.person_votes) == 2 for tr in blind.tracks.values())


class _Tracks:
    """Stands in for PersonTracker: the tracks the recorder reads."""

    def __init__(self, tracks: list) -> None:  # type: ignore[type-arg]
        self.tracks = {tr.id: tr for tr in tracks}

    def confirmed(self) -> list:  # type: ignore[type-arg]
        return list(self.tracks.values())


def test_recorder_counts_a_swap_of_the_locked_track() -> None:
    mission = parse_mission(TWO)
    rec = Recorder(mission, Simulator(mission))
    tracker = PersonTracker(TrackerConfig(), 0.1)
    tracker.update(0.0, [_obs((3, 0), 0), _obs((3, 2), 1)], lambda xy: True)
    tracker.update(0.1, [_obs((3, 0), 0), _obs((3, 2), 1)], lambda xy: True)
    view = _Tracks(list(tracker.tracks.values()))
    rec.count_identity_switches(0.1, view, locked=1)  # type: ignore[arg-type]
    assert rec.identity_switches == 0
    tracker.update(0.2, [_obs((3, 0), 1), _obs((3, 2), 0)], lambda xy: True)  # detections swapped people
    rec.count_identity_switches(0.2, view, locked=1)  # type: ignore[arg-type]
    assert rec.identity_switches == 2 and rec.locked_switches == 1
    swaps = [e for e in rec.events if e["type"] == "identity_switch"]
    assert {(e["from"], e["to"], e["locked"]) for e in swaps} == {("ana", "ben", True), ("ben", "ana", False)}


def test_followed_only_and_identity_switch_expectations() -> None:
    mission = parse_mission(TWO + "expect:\n  - {followed_only: ana}\n  - {identity_switches: 0}\n")
    rec = Recorder(mission, Simulator(mission))
    rec.series.followed = ["", "ana", "ana"]
    only, switches = mission.expect
    assert check(rec, only).passed and check(rec, switches).passed
    rec.series.followed = ["ana", "ben"]
    rec.identity_switches = 1
    assert not check(rec, only).passed and "ben" in check(rec, only).detail
    assert not check(rec, switches).passed


def test_followed_only_names_a_worker() -> None:
    with pytest.raises(MissionError, match="followed_only 'zoe' is not a worker id"):
        parse_mission(TWO + "expect:\n  - {followed_only: zoe}\n")
    with pytest.raises(MissionError):
        parse_mission(TWO + "expect:\n  - {identity_switches: -1}\n")


def test_metrics_report_identity_switches() -> None:
    from agribot.runtime import MissionRunner

    rec = MissionRunner(parse_mission(TWO.replace("duration: 5", "duration: 1"))).run()
    f = metrics(rec)
    assert f["identity_switches"] == 0 and f["locked_switches"] == 0 and f["followed_workers"] == []


def test_a_long_unseen_locked_track_does_not_take_a_noisy_detection_of_someone_just_seen() -> None:
    """navigate_crossing_worker's old failure: ben, far away, is seen with metre-sized depth
    noise; ana's track, unseen for 30 s, has a gate of metres and took his detection."""
    tracker = PersonTracker(TrackerConfig(), 0.1)
    for k in range(5):  # both seen, then ana goes out of view
        tracker.update(0.1 * k, [_obs((7.0, 11.5), 0), _obs((15.0, 4.5), 1)], lambda xy: True)
    ana = next(tid for tid, tr in tracker.tracks.items() if tr.person == 0)

    def in_view(xy: np.ndarray) -> bool:  # the camera now looks at ben's side of the field
        return bool(xy[0] > 12.0)
    for k in range(5, 300):  # ben walks north, seen all the way
        tracker.update(0.1 * k, [_obs((15.0 + 0.006 * (k - 5), 4.5 + 0.032 * (k - 5)), 1)], in_view)
    tracker.update(30.0, [_obs((14.7, 14.9), 1)], in_view)  # a 2.2 m jump of his anchor
    assert tracker.tracks[ana].person_votes == {0: 5}  # ana's track never saw ben


RED = np.array([0.6, 0.2, 0.2, 0.2, 0.2, 0.6])  # red top, blue trousers (chromaticity)
GREEN = np.array([0.2, 0.6, 0.2, 0.3, 0.3, 0.4])
UNSEEN = np.full(6, np.nan)  # too far for the crop to show her clothes


def _looking(xy: tuple[float, float], person: int, look: np.ndarray) -> Observation:
    ob = _obs(xy, person)
    return Observation(ob.skeleton, ob.point, ob.world, person, look)


def test_the_locked_worker_comes_back_on_her_own_track_after_a_long_absence() -> None:
    """Issue 14: she walked 15 m while the robot looked away (navigation); the robot comes back to
    her old spot, she is not there, then appears further on -- her first detections too far for
    a descriptor. Kept (locked), her track outlives the in-view lifetime and her new detections
    rejoin it: no split. Unkept, the same story ends her track and starts another."""
    for keep, same in (((1,), True), ((), False)):
        tr = PersonTracker(TrackerConfig(), 0.1)
        t = 0.0
        for _ in range(20):
            tr.update(t, [_looking((3.0, 0.0), 0, RED)], lambda xy: True, keep=keep)
            t = round(t + 0.1, 6)
        for _ in range(150):  # 15 s unseen, the last 10 s with her old spot in view
            tr.update(t, [], lambda xy, t=t: t > 7.0, keep=keep)
            t = round(t + 0.1, 6)
        for k in range(10):
            tr.update(t, [_looking((18.0, 0.5), 0, UNSEEN if k < 2 else RED)], lambda xy: True, keep=keep)
            t = round(t + 0.1, 6)
        assert (1 in tr.tracks and len(tr.tracks) == 1) is same, (keep, list(tr.tracks))
        if same:
            assert tr.tracks[1].position[0] == pytest.approx(18.0, abs=0.5)


def test_her_track_hidden_to_the_chest_rejoins_the_locked_track_once_her_clothes_show() -> None:
    """Eval seed 126207: back from navigation she stands behind a row, 15 m from where the robot
    last saw her; for 8 s only her head shows (no clothing descriptor), so a new track starts. When
    she steps clear her clothes match the kept track's and the two are merged: no split. Someone
    in other clothes doing the same keeps a track of their own."""
    for look, same in ((RED, True), (GREEN, False)):
        tr = PersonTracker(TrackerConfig(), 0.1)
        t = 0.0
        for _ in range(20):
            tr.update(t, [_looking((3.0, 0.0), 0, RED)], lambda xy: True, keep=(1,))
            t = round(t + 0.1, 6)
        for _ in range(150):  # 15 s unseen, the last 10 s with her old spot in view
            tr.update(t, [], lambda xy, t=t: t > 7.0, keep=(1,))
            t = round(t + 0.1, 6)
        for k in range(90):
            tr.update(t, [_looking((18.0, 0.5), 0, UNSEEN if k < 80 else look)], lambda xy: True, keep=(1,))
            t = round(t + 0.1, 6)
        assert (list(tr.tracks) == [1]) is same, (look, list(tr.tracks))
        if same:
            assert tr.tracks[1].position[0] == pytest.approx(18.0, abs=0.5)
            assert tr.tracks[1].person_votes == {0: 110}


def test_a_stranger_never_joins_the_locked_track() -> None:
    """Someone in other clothes walking up where the locked worker was does not take her kept
    track (appearance gate) and is never merged into it."""
    tr = PersonTracker(TrackerConfig(), 0.1)
    t = 0.0
    for _ in range(20):
        tr.update(t, [_looking((3.0, 0.0), 0, RED)], lambda xy: True, keep=(1,))
        t = round(t + 0.1, 6)
    for _ in range(30):
        tr.update(t, [], lambda xy: False, keep=(1,))
        t = round(t + 0.1, 6)
    for _ in range(20):
        tr.update(t, [_looking((3.5, 0.3), 1, GREEN)], lambda xy: True, keep=(1,))
        t = round(t + 0.1, 6)
    assert set(tr.tracks) == {1, 2}
    assert tr.tracks[2].person_votes == {1: 20} and tr.tracks[1].person_votes == {0: 20}


def test_the_locked_track_does_not_take_a_stranger_while_she_is_hidden_for_a_moment() -> None:
    """Fuzz seed 5891: the locked worker walks along a row; for a few ticks she is hidden behind
    a worker in other clothes a metre from her, inside the association gate. Her kept track
    refuses that detection (clearly other clothes), the stranger gets a track of her own, and the
    locked worker's next detections continue her track. Unkept, the same tracks swap."""
    for keep, kept_clean in (((1,), True), ((), False)):
        tr = PersonTracker(TrackerConfig(), 0.1)
        t = 0.0
        for k in range(30):
            tr.update(t, [_looking((3.0 + 0.1 * k, 0.0), 0, RED)], lambda xy: True, keep=keep)
            t = round(t + 0.1, 6)
        for k in range(30, 33):  # she is behind the stranger: only the stranger is seen
            tr.update(t, [_looking((3.0 + 0.1 * k - 0.3, -0.95), 1, GREEN)], lambda xy: True, keep=keep)
            t = round(t + 0.1, 6)
        for k in range(33, 40):
            tr.update(t, [_looking((3.0 + 0.1 * k, 0.0), 0, RED),
                          _looking((3.0 + 0.1 * k - 0.3, -1.0), 1, GREEN)], lambda xy: True, keep=keep)  # fmt: skip
            t = round(t + 0.1, 6)
        assert (set(tr.tracks[1].person_votes) == {0}) is kept_clean, (keep, tr.tracks[1].person_votes)
    assert tr.tracks[1].person_votes[1] > 0  # unkept: the stranger took her track


def test_a_noisy_far_detection_that_split_her_track_is_merged_back() -> None:
    """At 12 m depth noise can throw one detection beyond every gate; her detections then
    alternate between her track and the new one. One person, one detection per tick, same
    clothes: the young track is merged into the kept one."""
    tr = PersonTracker(TrackerConfig(), 0.1)
    t = 0.0
    for _ in range(20):
        tr.update(t, [_looking((12.5, 0.0), 0, RED)], lambda xy: True, keep=(1,))
        t = round(t + 0.1, 6)
    xs = [10.8, 12.4, 11.0, 12.5, 11.1, 12.4, 11.2, 12.5]  # one far outlier, then alternating
    for x in xs:
        tr.update(t, [_looking((x, 0.0), 0, RED)], lambda xy: True, keep=(1,))
        t = round(t + 0.1, 6)
    assert list(tr.tracks) == [1]


def test_depth_noise_at_range_widens_the_gates_and_the_kalman_noise() -> None:
    """An RGB-D camera measures range with noise growing as range²: at 12 m a person's detections
    scatter a metre along the line of sight. The tracker's gates and measurement noise follow
    ``depth_sigma`` (README "Tracking"), so she keeps one track and her smoothed position stays
    within the scatter; without it (``depth_sigma=0``) the same detections split her."""
    from agribot.navigation.localisation import PoseEstimate

    rng = np.random.default_rng(5)
    scatter = [12.0 + float(rng.normal(0.0, 0.5 * 0.005 * 144)) for _ in range(80)]
    for sigma, one in ((0.005, True), (0.0, False)):
        tr = PersonTracker(TrackerConfig(depth_sigma=sigma), 0.1)
        ids: set[int] = set()
        for k, x in enumerate(scatter):
            tr.update(0.1 * k, [_obs((x, 0.0), 0)], lambda xy: True, PoseEstimate(0.0, 0.0, 0.0, 0.0))
            ids |= set(tr.tracks)
        assert (ids == {1}) is one, (sigma, ids)
        if one:
            assert abs(tr.tracks[1].position[0] - 12.0) < 0.5
