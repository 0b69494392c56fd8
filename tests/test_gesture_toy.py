"""The documented path for a new gesture (docs/adding_a_gesture.md, which tests/test_docs.py also
runs as written), walked end to end in this process: registry entry -> synthesis -> tiny
retrain -> streaming recognition -> mission mapping. The toy's name starts with ``toy_``, so it
never meets a gesture a user registered, and only what this test added is removed."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import torch

from agribot.core.body import BodyDims
from agribot.gestures import GestureSpec, GestureStyle, default_command_map
from agribot.mission import Camera, Perception, parse_mission
from agribot.recognisers.gesture import NeuralGestureRecogniser
from agribot.testing import ToyVocabulary
from models.gesture.lstm import save_model
from models.gesture.synth import build_windows, make_clip, sample_subject
from models.gesture.train import TrainConfig, fit

TOY = "toy_test_both_hands_raise"
VIEW = Camera(pitch_deg=0.0, height=1.5)  # raised hands stay in the picture


def _both_hands_up(t: float, style: GestureStyle, d: BodyDims):  # type: ignore[no-untyped-def]
    """Both hands lifted straight above the shoulders and held."""
    a = d.arm_length
    lift = min(1.0, t / 0.4)
    up = -0.9 * a + lift * (1.8 * a + style.hand_height)
    return (0.1 * a, 0.05 * a, up), (0.1 * a, -0.05 * a, up)


@pytest.fixture
def toy_gesture(toy_vocabulary: ToyVocabulary) -> Iterator[GestureSpec]:
    yield toy_vocabulary.gesture(TOY, "pause", _both_hands_up, "both hands raised and held")
    # the fixture removes the toy (and nothing else): the vocabulary is global


def test_a_new_gesture_goes_from_registry_to_estimate_and_command(toy_gesture: GestureSpec,
                                                                  tmp_path: Path) -> None:  # fmt: skip
    torch.set_num_threads(1)
    assert default_command_map()[TOY] == "pause"
    classes = ("standing", "walking", TOY)
    data = build_windows(classes, clips_per_class=10, seed=0, n_subjects=6, camera=VIEW)
    assert set(np.unique(data.labels)) == {0, 1, 2}
    result = fit(data, TrainConfig(max_epochs=30, patience=8, lr_patience=4, input_noise=0.0))
    weights = tmp_path / "toy_gesture.pt"
    save_model(result.model, weights)

    rec = NeuralGestureRecogniser(weights)
    assert rec.classes == classes
    clip = make_clip(TOY, np.random.default_rng(123), sample_subject(np.random.default_rng(321)),
                     perception=Perception(), camera=VIEW)
    labels = [e.label for t, f in zip(clip.times, clip.frames, strict=True)
              if (e := rec.update(1, float(t), f)) is not None]  # fmt: skip
    assert labels.count(TOY) >= 3

    mission = parse_mission(f"name: toy\nduration: 10\ngestures: {{{TOY}: return}}\n")
    assert mission.command_map()[TOY] == "return"
    assert mission.command_map()["left_hand_wave"] == "lock"


def test_the_shipped_model_refuses_nothing_when_a_gesture_is_added(toy_gesture: GestureSpec) -> None:
    # A model trained before the new gesture simply cannot emit it; it still loads.
    rec = NeuralGestureRecogniser()
    assert TOY not in rec.classes
