"""The command gate used to count false commands, and the evaluation's building blocks."""

from __future__ import annotations

import numpy as np

from agribot.mission import CommandGate, Perception
from agribot.recognisers.base import Estimate
from models.gesture.baselines import BASELINES, flatten, make_baseline
from models.gesture.evaluate import Gate, count_commands
from models.gesture.synth import idle_stream, sample_subject

CMAP = {"left_hand_wave": "lock", "right_fist": "return"}


def _ests(labels: list[str | None], conf: float = 0.9) -> tuple[list[Estimate | None], list[float]]:
    times = [round(0.1 * i, 3) for i in range(len(labels))]
    return [Estimate(lab, conf, t) if lab else None for lab, t in zip(labels, times, strict=True)], times


def test_a_gesture_held_0_3_s_fires_once() -> None:
    ests, times = _ests(["standing"] * 3 + ["left_hand_wave"] * 10 + ["standing"] * 3)
    fired = count_commands(ests, times, CMAP, Gate())
    assert [g for _, g in fired] == ["left_hand_wave"]
    assert abs(fired[0][0] - 0.6) < 1e-9  # first seen at 0.3 s, held until 0.6 s


def test_a_flicker_shorter_than_the_hold_does_not_fire() -> None:
    ests, times = _ests(["standing", "right_fist", "right_fist", "right_fist", "standing"] * 5)
    assert count_commands(ests, times, CMAP, Gate()) == []


def test_low_confidence_does_not_fire() -> None:
    ests, times = _ests(["right_fist"] * 20, conf=0.6)
    assert count_commands(ests, times, CMAP, Gate()) == []


def test_labels_without_a_command_never_fire() -> None:
    ests, times = _ests(["walking"] * 30 + [None] * 5)
    assert count_commands(ests, times, CMAP, Gate()) == []


def test_the_same_gesture_refires_only_after_rearm() -> None:
    short_gap = ["left_hand_wave"] * 5 + ["standing"] * 3 + ["left_hand_wave"] * 5
    long_gap = ["left_hand_wave"] * 5 + ["standing"] * 6 + ["left_hand_wave"] * 5
    assert len(count_commands(*_ests(short_gap), CMAP, Gate())) == 1
    assert len(count_commands(*_ests(long_gap), CMAP, Gate())) == 2


def test_idle_streams_are_continuous_and_labelled() -> None:
    clean = Perception(pixel_sigma=0.0, depth_sigma=0.0, joint_dropout=0.0)
    _, frames, labels = idle_stream("walking", 30.0, np.random.default_rng(0),
                                        sample_subject(np.random.default_rng(0)), clean)  # fmt: skip
    assert frames.shape == (300, 17, 4) and len(labels) == 300
    assert "walking" in labels
    centre = np.nanmean(frames[:, 11:13, :2], axis=1)
    steps = np.linalg.norm(np.diff(centre, axis=0), axis=1)
    assert np.nanmax(steps) < 0.2  # at most 1.4 m/s x 0.1 s plus sway: no teleporting


def test_every_seed_002_baseline_fits_and_predicts() -> None:
    rng = np.random.default_rng(0)
    feats = rng.normal(size=(60, 10, 52)).astype(np.float32)
    labels = np.repeat([0, 1, 2], 20)
    feats[labels == 1] += 1.5
    x = flatten(feats, tuple(range(52)))
    for name in BASELINES:
        pred = make_baseline(name).fit(x, labels).predict(x)
        assert (pred == labels).mean() > 0.6, name


def test_command_detection_counts_the_held_gesture_clips_whose_command_fires() -> None:
    from agribot.mission import CommandGate
    from agribot.recognisers.gesture import NeuralGestureRecogniser
    from models.gesture.evaluate import command_detection

    rec = NeuralGestureRecogniser()
    shipped = command_detection(rec, seed=0, clips_per_class=3)
    never = command_detection(rec, seed=0, clips_per_class=3, gate=CommandGate(hold=10.0, emergency_hold=10.0))
    assert shipped["all"] > 0.5 and set(shipped) >= {"left_hand_wave", "both_hands_wave", "wrong_command"}
    assert never["all"] == 0.0 and never["wrong_command"] == 0.0


class _WavesOnceAt10s:
    """A fake recogniser: every person waves (lock) from 10 s to 12 s, then stands."""

    classes = ("left_hand_wave", "standing")

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate:
        return Estimate("left_hand_wave" if 10.0 <= t < 12.0 else "standing", 0.9, t)

    def forget(self, track_id: int) -> None:
        pass


def test_false_commands_are_counted_per_person_with_their_distance() -> None:
    from agribot.mission import CommandGate
    from models.gesture.evaluate import false_command_rate

    r = false_command_rate(_WavesOnceAt10s(), minutes=0.5, seed=1, gate=CommandGate(), streams=2)  # type: ignore[arg-type]
    fired = r["fired"]
    kinds = ("standing", "walking", "harvest", "gesticulate")
    assert r["minutes"] == 4.0 and len(fired) == 8  # one per person: 4 kinds x 2 people
    assert r["all"] == 10.0 * 8 / 4.0 and all(r[k] == 20.0 for k in kinds)
    assert sum(r["by_distance"].values()) == 8
    assert sorted((kind, j) for kind, j, *_ in fired) == sorted((k, j) for k in kinds for j in (0, 1))
    assert all(10.2 <= t <= 10.6 and g == "left_hand_wave" and 0.5 < d < 12.0 for _, _, t, g, d in fired)


def test_attempts_are_obeyed_only_when_the_command_fires_in_time() -> None:
    from agribot.recognisers.gesture import NeuralGestureRecogniser
    from models.gesture.evaluate import attempts_obeyed

    rec = NeuralGestureRecogniser()
    never = attempts_obeyed(rec, seed=0, attempts=1, gate=CommandGate(hold=10.0, emergency_hold=10.0))
    assert never["min"] == 0.0 and never["wrong_command"] == 0.0
    shipped = attempts_obeyed(rec, seed=0, attempts=2)
    assert set(shipped) >= {"left_hand_wave", "both_hands_wave", "min", "wrong_command", "in_view", "min_all"}
    per_command = [v for k, v in shipped.items() if k not in ("min", "wrong_command", "in_view", "min_all")]
    assert shipped["min"] <= min(v for v in per_command if np.isfinite(v))
    assert 0.0 <= shipped["in_view"] <= 1.0


def test_a_gesture_that_leaves_the_image_is_not_in_view() -> None:
    """Standing 1 s, then a 2 s hold: in view while every arm joint stays in the image; out of
    view when the gesture takes the left wrist out of the image (NaN) for most of the hold; a
    wrist hidden behind the body (seen, at low confidence) is still in view."""
    from models.gesture.evaluate import gesture_in_view

    frames = np.zeros((40, 17, 4))
    frames[..., 3] = 0.9
    assert gesture_in_view(frames, onset=1.0, hold_s=2.0)
    gone = frames.copy()
    gone[18:, 9, :3], gone[18:, 9, 3] = np.nan, 0.0  # left wrist out of the image from 1.8 s
    assert not gesture_in_view(gone, onset=1.0, hold_s=2.0)
    hidden = frames.copy()
    hidden[:, 9, 3] = 0.2  # self-occluded: a position at low confidence
    assert gesture_in_view(hidden, onset=1.0, hold_s=2.0)
