"""Real Kinect recordings (../shared/data): loaders, Kinect -> robot frame, sim-to-real check.

Skips when the data folder is absent (set AGRIBOT_DATA to point elsewhere).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agribot.recognisers.gesture import NeuralGestureRecogniser
from agribot.skeleton import Joint
from models.gesture.real import available, utkinect_spans
from models.realdata import data_root, load_utd_mhad, load_utkinect_labels, utd_mhad_files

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


def test_real_both_hands_waves_fire_the_emergency_stop() -> None:
    # Window by window the raising and lowering around a UTKinect waveHands segment is "other";
    # what matters is that the wave's command fires.
    from models.gesture.real import command_figures, utkinect_clips

    torch.set_num_threads(1)
    clips = [c for c in utkinect_clips() if c.label == "both_hands_wave"][:6]
    assert len(clips) == 6
    fig = command_figures(NeuralGestureRecogniser(), clips)
    assert fig["commands"]["both_hands_wave"]["fired"] >= 0.8


def test_place_puts_the_pelvis_ahead_and_turns_the_body_about_it() -> None:
    from models.gesture.real import place

    frames = load_utd_mhad(utd_mhad_files(action=3)[0][3]).coco_robot()
    placed = place(frames, distance=3.0)
    pelvis = 0.5 * (placed[:, Joint.LEFT_HIP, :2] + placed[:, Joint.RIGHT_HIP, :2])
    assert np.allclose(np.nanmedian(pelvis, axis=0), [3.0, 0.0], atol=1e-9)
    assert np.allclose(placed[..., 2], frames[..., 2], equal_nan=True)  # heights kept
    turned = place(frames, distance=3.0, facing_deg=90.0)
    sh = turned[:, Joint.LEFT_SHOULDER, :2] - turned[:, Joint.RIGHT_SHOULDER, :2]
    # facing the robot the shoulder line runs along y; turned 90° it runs along x
    assert abs(np.nanmedian(sh[:, 0])) > 3 * abs(np.nanmedian(sh[:, 1]))


def test_resample_to_puts_a_30_hz_clip_on_the_10_hz_grid() -> None:
    from models.gesture.real import resample_to

    rec = load_utd_mhad(utd_mhad_files(action=3)[0][3])
    times, frames = resample_to(rec.times, rec.coco_robot())
    assert np.allclose(np.diff(times), 0.1)
    assert frames.shape == (len(times), 17, 4)
    k = 3  # sample 3 is 0.3 s = recorded frame 9 exactly
    assert np.allclose(frames[k, 5:, :3], rec.coco_robot()[9, 5:, :3])


def test_real_command_figures_count_fired_wrong_and_false_commands() -> None:
    from models.gesture.real import EVAL_SUBJECTS, command_figures, utd_clips

    clips = [c for c in utd_clips(subjects=EVAL_SUBJECTS[:1]) if c.action in ("right hand wave", "right arm throw")]
    assert {c.label for c in clips} == {"right_hand_wave", None}
    fig = command_figures(NeuralGestureRecogniser(), clips)
    wave = fig["commands"]["right_hand_wave"]
    assert wave["clips"] == 4 and wave["fired"] + wave["nothing"] >= 1.0 - 1e-9 - wave["wrong"]
    throw = fig["non_command"]["utd_mhad: right arm throw"]
    assert throw["clips"] == 4 and throw["per_min"] == pytest.approx(throw["false"] / throw["minutes"])
    assert fig["total"]["minutes"] == pytest.approx(throw["minutes"])


def test_real_training_windows_never_read_evaluation_subjects() -> None:
    from agribot.gestures import GESTURES
    from models.gesture.realtrain import SUBJECT_OFFSET, real_windows

    with pytest.raises(ValueError, match="evaluation-only"):
        real_windows(tuple(GESTURES), seed=0, copies=1, subjects=(1, 6))
    ws = real_windows(tuple(GESTURES), seed=0, copies=1, subjects=(2,))
    assert set(np.unique(ws.subjects)) == {SUBJECT_OFFSET + 2}
    names = {ws.classes[i] for i in np.unique(ws.labels)}
    # standing: the held ends; the other waves: mirrors of the real right-hand wave
    assert names == {"right_hand_wave", "left_hand_wave", "both_hands_wave", "walking", "other", "standing"}
    assert np.isfinite(ws.features).all()


def test_calibration_streams_real_training_subjects_only() -> None:
    from agribot.recognisers.gesture import DEFAULT_WEIGHTS
    from models.gesture.calibrate import real_sequences
    from models.gesture.lstm import load_model

    model = load_model(DEFAULT_WEIGHTS)
    clf = model.streaming()
    with pytest.raises(ValueError, match="training subjects"):
        real_sequences(clf, model.classes, subjects=(7,))
    seqs = real_sequences(clf, model.classes, subjects=(1,))
    labels = [s.label for s in seqs]
    assert labels.count("right_hand_wave") == 4 and labels.count(None) == len(seqs) - 4 > 80
    assert all(s.probs.shape[1] == len(model.classes) for s in seqs)


def test_a_real_right_hand_wave_mirrors_into_the_other_wave_commands() -> None:
    from models.gesture.realtrain import BOTH_LAG, both_arms, mirrored

    f = load_utd_mhad(utd_mhad_files(action=3)[0][3]).coco_robot()
    m = mirrored(f)
    assert np.allclose(mirrored(m), f, equal_nan=True)  # a mirror twice is the body itself
    assert np.nanstd(m[:, Joint.LEFT_WRIST, 2]) == pytest.approx(np.nanstd(f[:, Joint.RIGHT_WRIST, 2]))
    mid = 0.5 * (f[:, Joint.LEFT_SHOULDER, 1] + f[:, Joint.RIGHT_SHOULDER, 1])
    assert np.allclose(m[:, Joint.LEFT_WRIST, 1], 2 * mid - f[:, Joint.RIGHT_WRIST, 1], equal_nan=True)
    b = both_arms(f)
    assert np.allclose(b[:, Joint.RIGHT_WRIST], f[:, Joint.RIGHT_WRIST], equal_nan=True)  # the real arm stays
    lag = BOTH_LAG
    assert np.allclose(b[lag:, Joint.LEFT_WRIST, 2], f[:-lag, Joint.RIGHT_WRIST, 2], equal_nan=True)
    assert np.allclose(b[:, Joint.LEFT_HIP], f[:, Joint.LEFT_HIP], equal_nan=True)  # legs untouched
