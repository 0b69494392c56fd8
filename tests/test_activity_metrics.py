"""Seed 000 §IV metrics on hand-computed per-frame examples."""

from __future__ import annotations

import numpy as np
import pytest

from models.activity import metrics as am

H, T, L = "harvest_crouch", "transition", "loading"
# 10 Hz: harvest 0.0-0.4, transition 0.5-0.7, loading 0.8-1.1, harvest 1.2-1.3.
TRUE = [H, H, H, H, H, T, T, T, L, L, L, L, H, H]
PRED = [H, H, L, H, H, H, H, T, L, L, H, L, L, H]
TIMES = np.arange(len(TRUE)) / 10.0


def test_binary_frame_and_loading_accuracy() -> None:
    # Wrong frames (far/near): 2 (false near), 5, 6 (late), 10 (loading missed), 12 (false near).
    assert am.frame_accuracy(TRUE, PRED) == pytest.approx(9 / 14)
    assert am.loading_accuracy(TRUE, PRED) == pytest.approx(3 / 4)


def test_recognition_delay_and_transition_time() -> None:
    np.testing.assert_allclose(am.recognition_delays(TRUE, PRED, TIMES), [0.2])
    np.testing.assert_allclose(am.transition_times(TRUE, TIMES), [0.3])


def test_a_transition_never_recognised_is_a_nan_delay() -> None:
    pred = [H] * len(TRUE)
    assert np.isnan(am.recognition_delays(TRUE, pred, TIMES)).all()
    assert am.transition_misrecognition_rate(TRUE, pred, TIMES, [0.8]) == 1.0


def test_harvest_misrecognition_counts_far_frames_called_near() -> None:
    assert am.harvest_misrecognition_rate(TRUE, PRED) == pytest.approx(2 / 7)


def test_harvest_following_failure_needs_a_half_metre_approach() -> None:
    d = np.full(len(TRUE), 2.0)
    d[2] = 1.4  # frame 2 misrecognised and the robot came 0.6 m closer: a failure
    d[12] = 1.7  # frame 12 misrecognised but only 0.3 m closer: no failure
    assert am.harvest_following_failure_rate(TRUE, PRED, d) == pytest.approx(1 / 7)


def test_transition_following_failure_uses_half_a_second_after_loading_starts() -> None:
    late = [H, H, H, H, H, H, H, H, H, H, H, H, L, H]  # first near 0.4 s after loading start
    assert am.transition_following_failure_rate(TRUE, late, TIMES, [0.8]) == 0.0
    later = [H] * 13 + [L]  # near only at 1.3 s: 0.5 s after 0.8 is 1.3 -> still in time
    assert am.transition_following_failure_rate(TRUE, later, TIMES, [0.8], grace=0.4) == 1.0
    assert am.transition_misrecognition_rate(TRUE, PRED, TIMES, [0.8]) == 0.0
