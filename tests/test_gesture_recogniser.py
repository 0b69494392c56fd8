"""The streaming neural gesture recogniser: registry, 10 Hz estimates, bad input, weights."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from agribot.mission import Camera, Perception, RecogniserChoice
from agribot.recognisers.base import RecogniserContext, build_recogniser
from agribot.recognisers.gesture import DEFAULT_WEIGHTS, FarHysteresis, NeuralGestureRecogniser
from agribot.skeleton import Joint
from models.gesture.features import NUM_FEATURES, SkeletonShapeError
from models.gesture.lstm import BACKENDS, GestureLSTM, GestureModel, GestureWeightsError, load_model, save_model
from models.gesture.synth import make_clip, sample_subject

torch.set_num_threads(1)
CLEAR_VIEW = Camera(pitch_deg=5.0, height=1.4)


@pytest.fixture(scope="module")
def recogniser() -> NeuralGestureRecogniser:
    return NeuralGestureRecogniser()


def _stream(rec: NeuralGestureRecogniser, frames: np.ndarray, times: np.ndarray, track: int = 1):
    rec.forget(track)
    return [rec.update(track, float(t), f) for t, f in zip(times, frames, strict=True)]


def test_missions_get_the_neural_recogniser_from_the_registry() -> None:
    ctx = RecogniserContext(kind="gesture", rng=np.random.default_rng(0))
    rec = build_recogniser(RecogniserChoice(family="neural"), ctx)
    assert isinstance(rec, NeuralGestureRecogniser)
    assert rec.weights == DEFAULT_WEIGHTS
    assert "left_hand_wave" in rec.classes and "walking" in rec.classes


def test_shipped_model_recognises_a_both_hands_wave(recogniser: NeuralGestureRecogniser) -> None:
    subject = sample_subject(np.random.default_rng(11))
    hits = total = 0
    for k in range(4):
        clip = make_clip("both_hands_wave", np.random.default_rng(100 + k), subject,
                         perception=Perception(), camera=CLEAR_VIEW)
        ests = _stream(recogniser, clip.frames, clip.times)
        for i, est in enumerate(ests):
            if i >= 10 and clip.envelope[i - 9:i + 1].min() > 0.95 and est is not None:
                total += 1
                hits += est.label == "both_hands_wave"
    assert total > 10 and hits / total > 0.8


def test_estimates_come_at_10_hz_from_30_hz_frames(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("standing", np.random.default_rng(3), sample_subject(np.random.default_rng(3)),
                     perception=Perception(), camera=CLEAR_VIEW)
    frames = np.repeat(clip.frames, 3, axis=0)  # the same motion at 30 Hz
    times = np.arange(len(frames)) / 30.0
    ests = [e for e in _stream(recogniser, frames, times) if e is not None]
    stamps = sorted({e.t for e in ests})
    assert np.allclose(np.diff(stamps), 0.1, atol=0.02)
    assert all(e.label in recogniser.classes and 0.0 <= e.confidence <= 1.0 for e in ests)


def test_no_estimate_before_a_full_window(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("standing", np.random.default_rng(4), sample_subject(np.random.default_rng(4)),
                     perception=Perception(), camera=CLEAR_VIEW)
    ests = _stream(recogniser, clip.frames, clip.times)
    assert all(e is None for e in ests[:8])


def test_missing_arm_joints_give_no_gesture_ever(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("left_hand_wave", np.random.default_rng(5), sample_subject(np.random.default_rng(5)),
                     perception=Perception(), camera=CLEAR_VIEW)
    frames = clip.frames.copy()
    frames[:, [Joint.LEFT_ELBOW, Joint.LEFT_WRIST], :3] = np.nan
    frames[:, [Joint.LEFT_ELBOW, Joint.LEFT_WRIST], 3] = 0.0
    assert all(e is None for e in _stream(recogniser, frames, clip.times))


def test_low_confidence_arm_joints_count_as_missing(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("right_fist", np.random.default_rng(6), sample_subject(np.random.default_rng(6)),
                     perception=Perception(), camera=CLEAR_VIEW)
    frames = clip.frames.copy()
    frames[:, Joint.RIGHT_ELBOW, 3] = 0.2  # an estimator's guess behind an occluder
    assert all(e is None for e in _stream(recogniser, frames, clip.times))


def test_a_wrist_outside_the_image_still_gives_estimates(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("left_fist", np.random.default_rng(6), sample_subject(np.random.default_rng(6)),
                     perception=Perception(), camera=CLEAR_VIEW)
    frames = clip.frames.copy()
    frames[:, Joint.RIGHT_WRIST, :3] = np.nan  # the hanging hand below the frame, close by
    frames[:, Joint.RIGHT_WRIST, 3] = 0.0
    ests = _stream(recogniser, frames, clip.times)
    assert all(e is None for e in ests[:8]) and all(e is not None for e in ests[9 + recogniser.agree:])


@pytest.mark.parametrize("shape", [(17, 3), (20, 4), (17,), (1, 17, 4)])
def test_wrongly_shaped_skeleton_raises_a_clear_error(recogniser: NeuralGestureRecogniser,
                                                      shape: tuple[int, ...]) -> None:  # fmt: skip
    with pytest.raises(SkeletonShapeError, match=r"\(17, 4\)"):
        recogniser.update(1, 0.0, np.zeros(shape))


def test_non_finite_time_is_rejected(recogniser: NeuralGestureRecogniser) -> None:
    with pytest.raises(ValueError, match="finite"):
        recogniser.update(1, math.nan, np.zeros((17, 4)))


def test_forget_drops_the_track_history(recogniser: NeuralGestureRecogniser) -> None:
    clip = make_clip("standing", np.random.default_rng(7), sample_subject(np.random.default_rng(7)),
                     perception=Perception(), camera=CLEAR_VIEW)
    ests = _stream(recogniser, clip.frames, clip.times, track=9)
    assert ests[-1] is not None
    recogniser.forget(9)
    assert recogniser.update(9, float(clip.times[-1]) + 0.1, clip.frames[-1]) is None


def test_missing_weights_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.pt"
    with pytest.raises(GestureWeightsError, match=r"nope\.pt.*does not exist"):
        NeuralGestureRecogniser(path)


def test_corrupt_weights_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.pt"
    path.write_bytes(b"definitely not a torch file")
    with pytest.raises(GestureWeightsError, match=r"broken\.pt.*corrupt"):
        NeuralGestureRecogniser(path)


def _model(classes: tuple[str, ...], n_out: int | None = None) -> GestureModel:
    net = GestureLSTM(NUM_FEATURES, n_out or len(classes))
    return GestureModel(net, classes, "full", np.zeros(NUM_FEATURES), np.ones(NUM_FEATURES), {})


def test_weights_with_unregistered_classes_are_rejected(tmp_path: Path) -> None:
    path = tmp_path / "alien.pt"
    save_model(_model(("standing", "moonwalk")), path)
    with pytest.raises(GestureWeightsError, match=r"alien\.pt.*moonwalk.*not registered"):
        NeuralGestureRecogniser(path)


def test_weights_whose_head_does_not_fit_the_classes_are_rejected(tmp_path: Path) -> None:
    path = tmp_path / "mismatch.pt"
    save_model(_model(("standing", "walking"), n_out=9), path)
    with pytest.raises(GestureWeightsError, match=r"mismatch\.pt.*does not fit.*2 classes"):
        NeuralGestureRecogniser(path)


def test_expected_class_list_is_enforced(tmp_path: Path) -> None:
    path = tmp_path / "two.pt"
    save_model(_model(("standing", "walking")), path)
    with pytest.raises(GestureWeightsError, match=r"two\.pt.*expected"):
        load_model(path, expected_classes=("standing", "walking", "left_fist"))


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_matches_the_torch_model(recogniser: NeuralGestureRecogniser, backend: str) -> None:
    if backend == "onnxruntime":
        pytest.importorskip("onnxruntime")
    feats = np.random.default_rng(0).normal(size=(3, 10, NUM_FEATURES))
    clf = recogniser.model.streaming(backend)
    assert clf.backend == backend
    want = recogniser.model.probabilities(feats)
    np.testing.assert_allclose(clf(feats[:1]), want[0], atol=1e-5)
    np.testing.assert_allclose(clf.many(feats), want, atol=1e-5)


def test_onnxruntime_is_the_run_time_path_when_installed(recogniser: NeuralGestureRecogniser) -> None:
    pytest.importorskip("onnxruntime")
    assert recogniser.backend == "onnxruntime"


def test_unknown_backend_is_rejected(recogniser: NeuralGestureRecogniser) -> None:
    with pytest.raises(ValueError, match="unknown gesture backend"):
        recogniser.model.streaming("tpu")


def test_update_many_equals_one_update_per_person() -> None:
    clips = [make_clip(g, np.random.default_rng(20 + k), sample_subject(np.random.default_rng(k)),
                       perception=Perception(), camera=CLEAR_VIEW)
             for k, g in enumerate(("left_hand_wave", "standing", "right_fist"))]  # fmt: skip
    n = min(len(c.times) for c in clips)
    one, many = NeuralGestureRecogniser(), NeuralGestureRecogniser()
    for i in range(n):
        single = [one.update(k, float(c.times[i]), c.frames[i]) for k, c in enumerate(clips)]
        batch = many.update_many([(k, float(c.times[i]), c.frames[i]) for k, c in enumerate(clips)])
        for a, b in zip(single, batch, strict=True):
            assert (a is None) == (b is None)
            if a is not None and b is not None:
                assert a.label == b.label and abs(a.confidence - b.confidence) < 1e-5


def test_window_on_the_tick_grid_equals_the_resampled_window(recogniser: NeuralGestureRecogniser) -> None:
    from agribot.recognisers.gesture import _Track
    from models.gesture.features import resample_window

    clip = make_clip("left_fist", np.random.default_rng(8), sample_subject(np.random.default_rng(8)),
                     perception=Perception(), camera=CLEAR_VIEW)
    track = _Track()
    for t, f in zip(clip.times[:15], clip.frames[:15], strict=True):
        track.times.append(float(t))
        track.frames.append(f)
    t_end = float(clip.times[14])
    fast = recogniser._window(track, t_end)
    slow = resample_window(np.array(track.times), np.stack(track.frames), t_end)
    seen = fast[..., 3] >= 0.5  # a joint missing in a frame: resampling borrows a neighbour
    np.testing.assert_allclose(fast[seen], slow[seen])
    assert fast.shape == slow.shape == (10, 17, 4)


def test_a_label_changes_only_after_agreeing_windows(recogniser: NeuralGestureRecogniser) -> None:
    """Hysteresis: a look-alike shorter than ``agree`` windows never reaches the gate (the plain
    rule: ``agree`` in a row, no swing check -- the calibrated extras have tests of their own)."""
    rec = NeuralGestureRecogniser(agree=4, far=FarHysteresis())
    feats_seen = []
    scripted = iter([0, 0, 0, 0, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1])  # class index per window

    def fake_many(feats: np.ndarray) -> np.ndarray:
        feats_seen.append(len(feats))
        out = np.full((len(feats), len(rec.classes)), 0.001)
        out[:, next(scripted)] = 0.99  # beats ``standing`` by more than any calibrated margin
        return out

    rec._classify.many = fake_many  # type: ignore[method-assign]
    clip = make_clip("standing", np.random.default_rng(7), sample_subject(np.random.default_rng(7)),
                     perception=Perception(), camera=CLEAR_VIEW)
    frames = np.concatenate([clip.frames] * 3)[:23]
    labels = [None if e is None else e.label for e in
              (rec.update(1, 0.1 * i, f) for i, f in enumerate(frames))]  # fmt: skip
    c0, c1 = rec.classes[0], rec.classes[1]
    assert labels[9:] == [None, None, None, c0, c0, c0, c0, c0, c0, c0, c0, c0, c1, c1]


def test_agribot_onnx_0_switches_to_torch(recogniser: NeuralGestureRecogniser,
                                          monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    monkeypatch.setenv("AGRIBOT_ONNX", "0")
    assert recogniser.model.streaming().backend == "torchscript"
