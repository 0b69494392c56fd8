"""Open-set rejection (issue 15): the non-command movement library, the ``other`` class, the
margin over every non-command class, and the public per-window probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.core.body import BodyDims
from agribot.gestures import GESTURES, IDLE_CLASSES, NON_COMMAND, default_command_map, sample_gesture_style
from agribot.recognisers.gesture import FarHysteresis, LabelHysteresis, NeuralGestureRecogniser, idle_indices
from agribot.sim.nocommand import NON_COMMAND_MOTIONS, sample_non_command
from models.gesture.synth import clip_windows, idle_stream, make_clip, sample_subject


def test_other_is_a_registered_idle_class_without_a_command() -> None:
    assert NON_COMMAND in GESTURES and NON_COMMAND in IDLE_CLASSES
    assert NON_COMMAND not in default_command_map()


@pytest.mark.parametrize("name", sorted(NON_COMMAND_MOTIONS))
def test_every_non_command_motion_keeps_the_hands_within_arm_reach(name: str) -> None:
    dims = BodyDims.from_height(1.7)
    style = sample_gesture_style(np.random.default_rng(3))
    motion = NON_COMMAND_MOTIONS[name].motion
    moved = 0.0
    first = None
    for t in np.arange(0.0, 3.0, 0.1):
        hands = motion(float(t), style, dims)
        assert any(h is not None for h in hands)
        for h in hands:
            if h is None:
                continue
            assert np.isfinite(h).all()
            assert np.linalg.norm(h) < 1.3 * dims.arm_length + 0.2  # the IK clamps beyond reach
        flat = np.concatenate([np.asarray(h) for h in hands if h is not None])
        first = flat if first is None else first
        moved = max(moved, float(np.abs(flat - first).max()))
    assert moved > 0.02 or name.startswith("point") or name in ("arms_out", "stretch")  # held poses may be still


def test_mirrors_of_the_left_hand_commands_are_non_commands() -> None:
    assert {"right_hand_raise", "right_hand_come"} <= set(NON_COMMAND_MOTIONS)
    hands = NON_COMMAND_MOTIONS["right_hand_raise"].motion(1.0, sample_gesture_style(np.random.default_rng(0)),
                                                          BodyDims.from_height(1.7))  # fmt: skip
    assert hands[0] is None and hands[1] is not None and hands[1][2] > 0  # the right hand, raised


def test_sampling_draws_one_and_two_armed_movements() -> None:
    rng = np.random.default_rng(0)
    names = {sample_non_command(rng).name for _ in range(400)}
    assert len(names) > 20


def test_other_clips_label_the_movement_other_and_the_rest_standing() -> None:
    clip = make_clip(NON_COMMAND, np.random.default_rng(5), sample_subject(np.random.default_rng(1)))
    _, labels = clip_windows(clip)
    assert NON_COMMAND in labels and set(labels) <= {NON_COMMAND, "standing", None}


def test_gesticulating_streams_mix_non_command_movement_and_standing() -> None:
    _, frames, labels = idle_stream("gesticulate", 60.0, np.random.default_rng(2),
                                    sample_subject(np.random.default_rng(1)))  # fmt: skip
    assert frames.shape == (600, 17, 4)
    assert set(labels) == {NON_COMMAND, "standing"}


def test_margin_votes_for_the_likeliest_non_command_class() -> None:
    classes = ("left_hand_wave", "standing", "other")
    idle = idle_indices(classes)
    assert idle == (1, 2)
    h = LabelHysteresis(agree=1, far=FarHysteresis(far_agree=1, margin=0.3), idle=idle)
    assert h.step(np.array([0.5, 0.1, 0.4])) == 2  # leads "other" by 0.1 < 0.3: votes "other"
    h.reset()
    assert h.step(np.array([0.7, 0.1, 0.2])) == 0  # leads every non-command class by 0.5
    h.reset()
    assert h.step(np.array([0.1, 0.2, 0.7])) == 2  # a non-command class on top stays itself


def test_estimates_expose_the_windows_class_probabilities() -> None:
    rec = NeuralGestureRecogniser()
    _, frames, _ = idle_stream("gesticulate", 20.0, np.random.default_rng(4), sample_subject(np.random.default_rng(2)))
    ests = [rec.update(1, 0.1 * k, f) for k, f in enumerate(frames)]
    got = [e for e in ests if e is not None]
    assert got
    for e in got:
        assert e.probabilities is not None and set(e.probabilities) == set(rec.classes)
        assert abs(sum(e.probabilities.values()) - 1.0) < 1e-4
        assert e.confidence == pytest.approx(e.probabilities[e.label], abs=1e-6)


def test_a_library_movement_registered_as_a_command_is_no_longer_a_negative() -> None:
    from agribot.gestures import GestureSpec, register_gesture, unregister_gesture
    from agribot.sim.nocommand import NON_COMMAND_MOTIONS

    name = "right_hand_raise"  # a library movement's own name: that is the point of the test
    added = name not in GESTURES  # a user may have made it a gesture already: then it is not ours to remove
    if added:
        register_gesture(GestureSpec(name, "unlock", NON_COMMAND_MOTIONS[name].motion, "test: a command now"))
    try:
        rng = np.random.default_rng(0)
        assert all(sample_non_command(rng).name != name for _ in range(500))
    finally:
        if added:
            unregister_gesture(name)  # only what this test added
