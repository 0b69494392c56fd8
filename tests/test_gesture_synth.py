"""The labelled clip generator: determinism, variation ranges and onset labelling."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.mission import Camera
from agribot.skeleton import Joint
from models.gesture.features import NUM_FEATURES
from models.gesture.synth import build_windows, clip_windows, make_clip, sample_subject


def test_clips_are_deterministic_for_a_seed() -> None:
    subj = sample_subject(np.random.default_rng(1))
    a = make_clip("left_hand_come", np.random.default_rng(5), subj)
    b = make_clip("left_hand_come", np.random.default_rng(5), subj)
    np.testing.assert_array_equal(np.nan_to_num(a.frames), np.nan_to_num(b.frames))


def test_left_hand_wave_moves_the_persons_left_wrist_not_the_right() -> None:
    subj = sample_subject(np.random.default_rng(2))
    camera = Camera(pitch_deg=0.0, height=1.5)  # keep raised hands in the picture
    checked = 0
    for k in range(6):
        clip = make_clip("left_hand_wave", np.random.default_rng(k), subj, camera=camera)
        on, off = clip.envelope > 0.9, clip.envelope < 0.1
        rise = {}
        seen_both = (clip.frames[:, [Joint.LEFT_WRIST, Joint.RIGHT_WRIST], 3] >= 0.5).all(axis=1)
        if (on & seen_both).sum() < 3 or (off & seen_both).sum() < 3:
            continue  # out of the picture or behind foliage
        checked += 1
        for side, j in (("left", Joint.LEFT_WRIST), ("right", Joint.RIGHT_WRIST)):
            seen = seen_both
            rise[side] = float(np.mean(clip.frames[on & seen, j, 2]) - np.mean(clip.frames[off & seen, j, 2]))
        assert rise["left"] > 0.4 and abs(rise["right"]) < 0.1, rise
    assert checked >= 3


def test_people_stand_1_2_to_10_m_away_in_many_directions() -> None:
    subj = sample_subject(np.random.default_rng(3))
    dist, facing = [], []
    for k in range(40):
        clip = make_clip("standing", np.random.default_rng(k), subj)
        sh = np.nanmean(clip.frames[:, [5, 6], :2], axis=(0, 1))
        dist.append(float(np.hypot(*sh)))
        lat = np.nanmean(clip.frames[:, 5, :2] - clip.frames[:, 6, :2], axis=0)
        # facing the robot: the person's left shoulder is on the robot's right (-y side)
        facing.append(float(np.degrees(np.arctan2(lat[0], -lat[1]))))
    assert min(dist) > 1.1 and max(dist) < 10.5 and max(dist) - min(dist) > 5
    assert np.mean(np.array(dist) < 4.5) > 0.4  # half the clips near the robot
    assert max(facing) > 35 and min(facing) < -35


def test_onset_windows_are_left_out_and_idle_parts_are_standing() -> None:
    subj = sample_subject(np.random.default_rng(4))
    for seed in range(20):  # a clip that starts with at least a second of idle
        clip = make_clip("right_fist", np.random.default_rng(seed), subj)
        if clip.envelope[:10].max() < 0.5:
            break
    _, labels = clip_windows(clip, stride=1)
    assert labels[0] == "standing"  # the clip starts idle
    assert "right_fist" in labels and None in labels


def test_window_sets_are_balanced_across_classes() -> None:
    ws = build_windows(("left_fist", "standing", "walking"), 6, seed=0, n_subjects=4)
    counts = np.bincount(ws.labels, minlength=3)
    # command classes equal; the idle classes keep IDLE_BALANCE times as many (when there are)
    assert counts[0] <= counts[2] <= 2 * counts[0] and counts[0] <= counts[1] <= 6 * counts[0]
    assert ws.features.shape[1:] == (10, NUM_FEATURES) and np.isfinite(ws.features).all()


def test_the_tail_of_a_released_gesture_is_standing() -> None:
    subj = sample_subject(np.random.default_rng(4))
    clip = make_clip("left_hand_come", np.random.default_rng(3), subj)
    _, labels = clip_windows(clip, stride=1)
    inside = clip.envelope > 0.5
    last_in = int(np.flatnonzero(inside)[-1])
    for s, lab in enumerate(labels):
        window = inside[s:s + 10]
        if window.any() and not window[-3:].any() and window.mean() < 0.5:
            assert lab == "standing", (s, lab)
    assert any(s <= last_in < s + 5 and lab == "standing" for s, lab in enumerate(labels))


def test_hard_negatives_add_only_standing_windows_of_look_alike_behaviours() -> None:
    classes = ("left_hand_come", "standing", "walking")
    base = build_windows(classes, 3, seed=0, n_subjects=4)
    more = build_windows(classes, 3, seed=0, n_subjects=4, hard_negative_clips=2)
    again = build_windows(classes, 3, seed=0, n_subjects=4, hard_negative_clips=2)
    n = len(base.labels)
    np.testing.assert_array_equal(more.features[:n], base.features)  # the balanced set is unchanged
    extra = more.labels[n:]
    assert len(extra) > 0 and (extra == classes.index("standing")).all()
    np.testing.assert_array_equal(more.features, again.features)


def test_a_standing_clip_can_be_one_chosen_behaviour() -> None:
    subj = sample_subject(np.random.default_rng(4))
    camera = Camera(pitch_deg=0.0, height=1.5)
    rises = []
    for k in range(4):  # "head": one hand goes up to the head, so a wrist rises well above its hang
        clip = make_clip("standing", np.random.default_rng(k), subj, camera=camera, standing_kind="head")
        z = clip.frames[:, [Joint.LEFT_WRIST, Joint.RIGHT_WRIST], 2]
        seen = clip.frames[:, [Joint.LEFT_WRIST, Joint.RIGHT_WRIST], 3] >= 0.5
        rises.append(float(np.nanmax(np.where(seen, z, np.nan)) - np.nanmin(np.where(seen, z, np.nan))))
    assert max(rises) > 0.4, rises
    with pytest.raises(ValueError, match="standing_kind"):
        make_clip("left_fist", np.random.default_rng(0), subj, standing_kind="head")
