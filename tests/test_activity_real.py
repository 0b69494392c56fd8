"""Real Kinect recordings through the activity pipeline (skipped without the data folder)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from models.activity.real import robot_frames, stream_labels
from models.activity.utd_mhad import CLIP_FRAMES, augment, resample
from models.realdata import data_root, load_utd_mhad, utd_mhad_files

torch.set_num_threads(1)
ROOT = data_root()
needs_data = pytest.mark.skipif(not (ROOT / "utd_mhad" / "Skeleton").is_dir(),
                                reason=f"real data folder {ROOT} is absent")  # fmt: skip


def test_resample_and_augment_keep_the_clip_shape() -> None:
    clip = np.random.default_rng(0).normal(size=(50, 17, 4))
    assert resample(clip, CLIP_FRAMES).shape == (CLIP_FRAMES, 17, 4)
    np.testing.assert_array_equal(resample(clip, 2), clip[[0, -1]])
    assert augment(clip, np.random.default_rng(1)).shape == (CLIP_FRAMES, 17, 4)


@needs_data
def test_a_real_squat_stands_on_the_floor_and_streams_through_the_recogniser() -> None:
    from agribot.recognisers.activity import DEFAULT_WEIGHTS, NeuralActivityRecogniser
    from models.activity.synth import CLASSES

    _, _, _, path = utd_mhad_files(ROOT, action=27)[0]
    rec = load_utd_mhad(path)
    frames = robot_frames(rec)
    ankles = frames[:, [15, 16], 2]
    assert np.nanpercentile(ankles, 5) == pytest.approx(0.07, abs=1e-6)
    head = frames[:, 0, 2]
    assert 1.2 < np.nanmax(head) < 2.1  # a standing adult's head, in metres above the floor
    labels = stream_labels(NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS), rec.times, frames)
    assert labels[0] == "none" and set(labels[2:]) <= set(CLASSES)
