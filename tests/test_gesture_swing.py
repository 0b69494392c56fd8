"""The swing check (models/gesture/swing.py): a wave's hand goes side to side across the body;
a knock, a push or a throw does not. Hand-built windows with known geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agribot.core.skeleton import Joint
from agribot.gestures import GESTURES, GestureSpec, register_gesture
from agribot.recognisers.gesture import FarHysteresis, LabelHysteresis
from models.gesture.swing import UNKNOWN, allowed, reversals, swing_arms, swing_counts

T = 10  # one 1 s window at 10 Hz


def test_reversals_count_zig_zags_of_the_threshold_by_hand() -> None:
    u = np.array([
        [0, 0.3, 0, 0.3, 0, 0.3, 0, 0, 0, 0],  # across and back five times
        [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],  # one sweep: no reversal
        [0, 0.5, 0.9, 0.5, 0, np.nan, np.nan, 0, 0, 0],  # up and back once, a gap skipped
        [0, 0.05, 0, 0.05, 0, 0.05, 0, 0.05, 0, 0.05],  # jitter below the threshold
    ])  # fmt: skip
    assert reversals(u, 0.2).tolist() == [5, 0, 1, 0]


def _window(hand: np.ndarray, facing_deg: float = 0.0, width: float = 0.4, side: str = "right") -> np.ndarray:
    """A person 3 m ahead facing the robot (turned by ``facing_deg``), shoulders ``width`` apart;
    the wrist of ``side`` at ``hand`` (T, 3) in her body frame (x towards the robot, y to her left, z up)."""
    w = np.full((1, T, 17, 4), np.nan)
    w[..., 3] = 0.0  # unseen, but for the shoulders and the one wrist placed below
    c, s = math.cos(math.radians(facing_deg)), math.sin(math.radians(facing_deg))

    def place(p: np.ndarray) -> np.ndarray:  # body frame -> robot frame (she faces -x of the robot)
        x, y = -p[..., 0], -p[..., 1]
        return np.stack([3.0 + c * x - s * y, s * x + c * y, p[..., 2]], -1)

    w[0, :, Joint.LEFT_SHOULDER, :3] = place(np.array([0.0, width / 2, 1.4]))
    w[0, :, Joint.RIGHT_SHOULDER, :3] = place(np.array([0.0, -width / 2, 1.4]))
    wrist = Joint.RIGHT_WRIST if side == "right" else Joint.LEFT_WRIST
    w[0, :, wrist, :3] = place(hand)
    w[0, :, [Joint.LEFT_SHOULDER, Joint.RIGHT_SHOULDER, wrist], 3] = 1.0
    return w


def _swing(axis: int, amplitude: float, hz: float = 2.0, base: tuple = (0.1, -0.3, 1.7)) -> np.ndarray:
    t = np.arange(T) / 10.0
    hand = np.tile(np.array(base, dtype=float), (T, 1))
    hand[:, axis] += amplitude * np.sin(2 * math.pi * hz * t + 0.3)
    return hand


@pytest.mark.parametrize("facing", [0.0, 60.0, -60.0])
def test_a_wave_swings_and_a_knock_does_not_at_any_facing(facing: float) -> None:
    """Side to side (her own y) at 2 Hz, +-0.12 m: >= 2 reversals of 0.25 shoulder widths; the
    same motion towards the robot and back (a knock on a door, a push) has none."""
    wave = swing_counts(_window(_swing(1, 0.12), facing), 0.25)
    knock = swing_counts(_window(_swing(0, 0.12), facing), 0.25)
    assert wave[0, 1] >= 2 and knock[0, 1] == 0
    assert wave[0, 0] == UNKNOWN  # the left wrist was never placed: unseen, unchecked


def test_the_threshold_is_in_shoulder_widths_so_a_child_waves_like_an_adult() -> None:
    adult = swing_counts(_window(_swing(1, 0.12), width=0.40), 0.4)
    child = swing_counts(_window(_swing(1, 0.072), width=0.24), 0.4)  # everything 0.6x
    assert adult[0, 1] == child[0, 1] >= 2


def test_only_swing_arm_gestures_are_checked_and_the_emergency_stop_never() -> None:
    classes = ("left_hand_wave", "right_hand_wave", "both_hands_wave", "left_fist", "standing", "other")
    arms = swing_arms(classes)
    assert arms.tolist() == [0, 1, -1, -1, -1, -1]
    counts = np.array([[0, 3], [UNKNOWN, 1]])  # left none / right 3; left unseen / right 1
    assert allowed(counts, arms).tolist() == [[False, True, True, True, True, True],
                                              [True, False, True, True, True, True]]  # fmt: skip


def test_a_window_the_check_rules_out_votes_for_the_likeliest_non_command_class() -> None:
    classes = ("right_hand_wave", "standing", "other")
    hyst = LabelHysteresis(agree=2, far=FarHysteresis(far_agree=2), idle=(1, 2))
    p = np.array([0.9, 0.02, 0.08])
    no = np.array([False, True, True])
    assert [hyst.step(p, 3.0, no) for _ in range(3)] == [None, 2, 2]  # "other", never the wave
    yes = np.ones(3, dtype=bool)
    assert [hyst.step(p, 3.0, yes) for _ in range(2)] == [2, 0]
    assert classes[0] == "right_hand_wave"


def test_a_gesture_names_left_right_or_no_swing_arm() -> None:
    with pytest.raises(ValueError, match="swing must be"):
        register_gesture(GestureSpec("toy_bad_swing", None, None, "bad", swing="up"))
    assert "toy_bad_swing" not in GESTURES


def _overhead_window(up: tuple[bool, bool] = (True, True), swing: float = 0.12, hide: int = Joint.LEFT_ELBOW,
                     hz: float = 2.0, samples: int = T) -> np.ndarray:  # fmt: skip
    """A person 3.5 m ahead, both hands above the head (or down), the left one swinging sideways
    by ``swing`` [m] at ``hz``; joint ``hide`` unseen (a colleague stands in front of it)."""
    t = np.arange(samples) / 10.0
    w = np.full((1, samples, 17, 4), np.nan)
    w[..., 3] = 0.0
    joints = {Joint.LEFT_SHOULDER: (3.5, 0.2, 1.45), Joint.RIGHT_SHOULDER: (3.5, -0.2, 1.45),
              Joint.LEFT_ELBOW: (3.5, 0.3, 1.7), Joint.RIGHT_ELBOW: (3.5, -0.3, 1.7)}  # fmt: skip
    for j, p in joints.items():
        w[0, :, j, :3], w[0, :, j, 3] = p, 1.0
    for k, (j, y) in enumerate(((Joint.LEFT_WRIST, 0.3), (Joint.RIGHT_WRIST, -0.3))):
        z = 1.9 if up[k] else 0.9
        w[0, :, j, 0], w[0, :, j, 2], w[0, :, j, 3] = 3.5, z, 1.0
        w[0, :, j, 1] = y + (swing * np.sin(2 * math.pi * hz * t) if k == 0 else 0.0)
    w[0, :, hide, 3] = 0.0
    w[0, :, hide, :3] = np.nan
    return w


def test_both_hands_up_and_waving_read_by_rule_with_an_elbow_hidden() -> None:
    """The emergency stop of a bystander half hidden behind the locked worker (issue 14): the
    network cannot read the window, the rule can; hands down, or up but still, are not it."""
    from models.gesture.features import arms_readable
    from models.gesture.swing import overhead_class, overhead_wave

    wave = _overhead_window()
    assert not arms_readable(wave)[0] and overhead_wave(wave)[0]
    assert not overhead_wave(_overhead_window(up=(True, False)))[0]  # one hand down: not the stop
    assert not overhead_wave(_overhead_window(swing=0.0))[0]  # both up, still: a stretch, not a wave
    assert overhead_wave(_overhead_window(hide=Joint.RIGHT_SHOULDER))[0]
    classes = ("left_hand_wave", "right_hand_wave", "both_hands_wave")
    assert overhead_class(classes) == 2 and GESTURES[classes[2]].command == "emergency_stop"


def test_an_overhead_wave_at_the_side_edge_is_read_from_glimpses_of_the_outer_hand() -> None:
    """A bystander at the image's side edge (issue 14, eval seeds 136234-136624): his outer hand
    swings in and out of the image. Seen raised on 4 of every 10 samples and out of the image
    (NaN) on the rest, it counts as up; seen low once, or raised too rarely, or never seen (the
    hanging arm of a one-hand wave out of the image), it does not."""
    from models.gesture.swing import OVERHEAD_GLIMPSE, overhead_wave

    def flicker(seen: np.ndarray) -> np.ndarray:
        w = _overhead_window(hide=Joint.RIGHT_ELBOW)
        w[0, ~seen, Joint.RIGHT_WRIST, :3], w[0, ~seen, Joint.RIGHT_WRIST, 3] = np.nan, 0.0
        return w

    four_of_ten = np.arange(T) % 5 < 2
    assert overhead_wave(flicker(four_of_ten))[0]
    low_once = flicker(four_of_ten)
    low_once[0, np.flatnonzero(four_of_ten)[-1], Joint.RIGHT_WRIST, 2] = 0.9  # dropped to the hip once
    assert not overhead_wave(low_once)[0]
    rare = np.arange(T) % 10 < int(OVERHEAD_GLIMPSE * 10) - 1
    assert not overhead_wave(flicker(rare))[0]
    assert not overhead_wave(flicker(np.zeros(T, dtype=bool)))[0]  # never seen: one hand up, not the stop
    occluded = flicker(four_of_ten)
    occluded[0, ~four_of_ten, Joint.RIGHT_WRIST, :3] = (3.5, -0.3, 1.9)  # in the image, behind something
    assert not overhead_wave(occluded)[0]  # only a hand out of the image is assumed where it was seen


def test_a_slow_overhead_wave_is_read_over_the_swing_checks_1_5_s() -> None:
    """Eval seed 124084: a bystander's slow both-hands wave (there at 0.75 of the usual tempo; here
    1 Hz) reverses once in 1 s; over the 1.5 s the recogniser passes it reverses twice. The hands
    must still be up in the last 1 s."""
    from models.gesture.swing import SWING_SAMPLES, overhead_wave

    slow = _overhead_window(hz=1.0, samples=SWING_SAMPLES)
    assert not overhead_wave(slow[:, -T:])[0] and overhead_wave(slow)[0]
    dropped = _overhead_window(hz=1.0, samples=SWING_SAMPLES)
    dropped[0, -6:, Joint.LEFT_WRIST, 2] = 0.9  # the left hand came down for the last 0.6 s
    assert not overhead_wave(dropped)[0]
    from agribot.recognisers.gesture import NeuralGestureRecogniser

    rec = NeuralGestureRecogniser(agree=4, far=FarHysteresis())
    frames = _overhead_window(hz=1.0, samples=40)[0]  # 4 s of it, 10 Hz
    labels = [None if e is None else e.label for e in (rec.update(1, 0.1 * i, f) for i, f in enumerate(frames))]
    assert set(labels[-20:]) == {"both_hands_wave"}


def test_the_recogniser_reports_the_stop_from_such_windows_after_the_usual_agreement() -> None:
    from agribot.recognisers.gesture import NeuralGestureRecogniser

    rec = NeuralGestureRecogniser(agree=4, far=FarHysteresis())
    frames = np.concatenate([_overhead_window()[0]] * 3)  # 3 s of it, 10 Hz
    labels = [None if e is None else e.label for e in (rec.update(1, 0.1 * i, f) for i, f in enumerate(frames))]
    assert labels[:9] == [None] * 9  # no full window yet
    assert set(labels[12:]) == {"both_hands_wave"}
    still = np.concatenate([_overhead_window(swing=0.0)[0]] * 3)
    rec.forget(1)
    assert all(rec.update(1, 0.1 * i, f) is None for i, f in enumerate(still))  # unreadable, and no rule


def test_the_calibration_replays_such_windows_as_the_recogniser_reads_them() -> None:
    """The streaming calibration scores the commands the recogniser would fire: an overhead wave
    with an elbow hidden fires the emergency stop there too (it once gave such windows no label)."""
    from agribot.mission import CommandGate
    from agribot.recognisers.gesture import DEFAULT_WEIGHTS
    from models.gesture.calibrate import _windows, replay
    from models.gesture.lstm import load_model

    model = load_model(DEFAULT_WEIGHTS)
    far = FarHysteresis.from_meta(model.meta)
    wave = _windows(model.streaming(), model.classes, np.concatenate([_overhead_window()[0]] * 4), None)
    assert wave.overhead is not None and wave.overhead.sum() >= 20
    assert [g for _, g in replay(wave, model.classes, far, CommandGate())] == ["both_hands_wave"]
    still = _windows(model.streaming(), model.classes, np.concatenate([_overhead_window(swing=0.0)[0]] * 4), None)
    assert not still.overhead.any() and replay(still, model.classes, far, CommandGate()) == []


def _hand_out_of_view(elbow_swing: float, elbow_seen: bool = True) -> np.ndarray:
    """A person 3 m ahead facing the robot, her right hand raised above the image (wrist
    unseen); her right elbow at shoulder height swinging sideways by +-``elbow_swing`` [m] at
    2 Hz (or still), seen or not."""
    w = _window(np.tile([0.1, -0.3, 1.9], (T, 1)))
    w[0, :, Joint.RIGHT_WRIST, 3] = 0.0  # out of the image
    w[0, :, Joint.RIGHT_WRIST, :3] = np.nan
    t = np.arange(T) / 10.0
    y = -0.35 + elbow_swing * np.sin(2 * math.pi * 2.0 * t + 0.3)
    w[0, :, Joint.RIGHT_ELBOW, :3] = np.stack([np.full(T, 2.9), y, np.full(T, 1.5)], -1)
    w[0, :, Joint.RIGHT_ELBOW, 3] = 1.0 if elbow_seen else 0.0
    return w


def test_an_arm_whose_wrist_is_out_of_the_image_is_checked_at_its_elbow() -> None:
    """A raised hand held still with its wrist above the image looks like a wave to the network;
    the waving forearm rocks the elbow (here +-0.08 m: 0.4 shoulder widths peak to peak, above
    the 0.15 threshold), the held one does not. Without the elbow threshold, or with the elbow
    unseen too, the arm is unchecked (UNKNOWN) and the window passes, as before."""
    waving, held = _hand_out_of_view(0.08), _hand_out_of_view(0.0)
    assert swing_counts(waving, 0.25)[0, 1] == UNKNOWN == swing_counts(held, 0.25)[0, 1]
    assert swing_counts(waving, 0.25, elbow_amplitude=0.15)[0, 1] >= 2
    assert swing_counts(held, 0.25, elbow_amplitude=0.15)[0, 1] == 0
    assert swing_counts(_hand_out_of_view(0.08, elbow_seen=False), 0.25, elbow_amplitude=0.15)[0, 1] == UNKNOWN
    seen = _window(_swing(1, 0.12))  # a seen wrist is measured as ever, the elbow threshold unused
    assert swing_counts(seen, 0.25, elbow_amplitude=0.15)[0, 1] == swing_counts(seen, 0.25)[0, 1] >= 2
