"""The tracker's innovation gate: one wild point is refused, a person who is plainly elsewhere is not."""

from __future__ import annotations

import numpy as np

from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig


def _obs(xy: tuple[float, float]) -> Observation:
    skel = np.full((17, 4), np.nan)
    skel[:, 3] = 0.0
    skel[[11, 12], :] = [[xy[0], xy[1] + 0.1, 0.9, 0.95], [xy[0], xy[1] - 0.1, 0.9, 0.95]]
    return Observation(skel, np.array([xy[0], xy[1], 0.9]), np.asarray(xy, float), 0)


def _standing_then(points: list[tuple[float, float]]) -> PersonTracker:
    """A person standing still at (3, 0) for 3 s, then the given points, one per 0.1 s tick."""
    tracker = PersonTracker(TrackerConfig(), 0.1)
    for k, xy in enumerate([(3.0, 0.0)] * 30 + points):
        tracker.update(0.1 * k, [_obs(xy)], lambda xy: True)
    return tracker


def test_one_wild_point_is_refused() -> None:
    tracker = _standing_then([(2.5, 0.0), (3.0, 0.0)])
    (track,) = tracker.tracks.values()
    assert np.hypot(*(track.position - (3.0, 0.0))) < 0.02
    assert np.hypot(*track.velocity) < 0.1


def test_points_that_agree_beyond_the_gate_restart_the_filter_within_two_ticks() -> None:
    # Her point 0.5 m nearer as she rises from a crouch, and staying there: after two ticks the
    # track is on it, at rest (not 1 s later, when the target would count as lost).
    tracker = _standing_then([(2.5, 0.0), (2.5, 0.0)])
    (track,) = tracker.tracks.values()
    assert np.hypot(*(track.position - (2.5, 0.0))) < 0.01
    assert np.hypot(*track.velocity) < 1e-9
    assert tracker.target_ok(track.id, 3.1)


def test_wild_points_that_disagree_with_each_other_are_all_refused() -> None:
    tracker = _standing_then([(2.5, 0.0), (3.5, 0.0)])
    (track,) = tracker.tracks.values()
    assert np.hypot(*(track.position - (3.0, 0.0))) < 0.02
