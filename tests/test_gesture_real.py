"""Real Kinect recordings (../shared/data): loaders, Kinect -> robot frame, sim-to-real check.

Skips when the data folder is absent (set AGRIBOT_DATA to point elsewhere).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agribot.recognisers.gesture import NeuralGestureRecogniser
from agribot.skeleton import Joint
from models.gesture.real import available, stream, utkinect_spans
from models.realdata import data_root, load_utd_mhad, load_utkinect_labels, utd_mhad_files, utkinect_recordings

pytestmark = pytest.mark.skipif(not available(), reason=f"real data folder {data_root()} not found")


def test_a_person_facing_the_kinect_has_the_left_shoulder_on_the_robots_right() -> None:
    rec = load_utd_mhad(utd_mhad_files(action=3)[0][3])
    frames = rec.coco_robot()
    assert frames.shape == (len(rec.times), 17, 4)
    assert np.nanmean(frames[:, Joint.LEFT_SHOULDER, 1]) < np.nanmean(frames[:, Joint.RIGHT_SHOULDER, 1])
    assert np.nanmean(frames[:, Joint.NOSE, 2]) > np.nanmean(frames[:, Joint.LEFT_HIP, 2])  # z up
    assert 1.0 < np.nanmean(frames[:, Joint.LEFT_HIP, 0]) < 5.0  # x: in front of the sensor


def test_utd_right_hand_wave_moves_the_persons_right_wrist() -> None:
    rec = load_utd_mhad(utd_mhad_files(action=3)[0][3])
    f = rec.coco_robot()
    assert np.nanstd(f[:, Joint.RIGHT_WRIST, 2]) > 3 * np.nanstd(f[:, Joint.LEFT_WRIST, 2])


def test_utkinect_spans_cover_waves_walks_and_in_between_standing() -> None:
    labels = load_utkinect_labels(data_root() / "utkinect" / "joints" / "actionLabel_modified.txt")
    assert len(labels) == 20 and labels["s10_e02"]["carry"] is None
    spans = utkinect_spans(labels["s01_e01"], duration=80.0)
    kinds = {s.label for s in spans}
    assert kinds == {"both_hands_wave", "walking", "standing"}
    assert all(s.end > s.start for s in spans)


def test_real_both_hands_waves_are_mostly_recognised() -> None:
    torch.set_num_threads(1)
    rec = NeuralGestureRecogniser()
    labels = load_utkinect_labels(data_root() / "utkinect" / "joints" / "actionLabel_modified.txt")
    pairs = []
    for r in utkinect_recordings()[:6]:
        spans = [s for s in utkinect_spans(labels[r.name], float(r.times[-1])) if s.label == "both_hands_wave"]
        pairs += list(stream(rec, r, spans))
    assert len(pairs) > 50
    preds = [p for _, p in pairs]
    assert max(set(preds), key=preds.count) == "both_hands_wave"
