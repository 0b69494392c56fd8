"""Extending trained gesture weights with a new class (models/gesture/extend.py): the base
classes' rows and everything below them stay exactly as they were."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import torch

from agribot.core.body import BodyDims
from agribot.gestures import GestureStyle
from agribot.recognisers.gesture import DEFAULT_WEIGHTS
from agribot.testing import ToyVocabulary
from models.gesture.extend import extend, hidden_features
from models.gesture.lstm import load_model

TOY = "toy_test_extend_hands_on_head"  # toy_: a name no user's gesture takes


def _hands_on_head(t: float, style: GestureStyle, d: BodyDims):  # type: ignore[no-untyped-def]
    a = d.arm_length
    w = min(1.0, t / 0.5)
    return (0.05 * a, -0.25 * a, (-0.9 + 1.5 * w) * a), (0.05 * a, 0.25 * a, (-0.9 + 1.5 * w) * a)


@pytest.fixture
def toy(toy_vocabulary: ToyVocabulary) -> Iterator[str]:
    toy_vocabulary.gesture(TOY, "pause", _hands_on_head, "test only: both hands on the head")
    yield TOY  # the fixture removes only what this test added


def test_extension_adds_a_row_and_leaves_every_base_logit_unchanged(toy: str) -> None:
    torch.manual_seed(0)
    base = load_model(DEFAULT_WEIGHTS)
    result = extend(base, [toy], seed=0, clips=6, replay_clips=2, subjects=6, steps=30)
    model = result.model
    assert model.classes == (*base.classes, toy)
    assert model.meta["extended"]["new_classes"] == [toy]
    assert result.windows[toy] > 0
    feats = np.random.default_rng(0).normal(size=(16, 10, 56)).astype(np.float32)
    # each network (every member of an ensemble) keeps its base logits and hidden layers exactly
    for grown, member in zip(model.members(), base.members(), strict=True):
        with torch.inference_mode():
            x = torch.from_numpy(member.standardise(feats))
            old = member.net(x).numpy()
            new = grown.net(x).numpy()
        assert np.allclose(new[:, :len(base.classes)], old, atol=1e-6)
        assert np.allclose(hidden_features(grown, feats), hidden_features(member, feats))


def test_extension_refuses_a_class_it_already_has_or_does_not_know(toy_vocabulary: ToyVocabulary) -> None:
    base = load_model(DEFAULT_WEIGHTS)
    still = "toy_test_extend_motionless"
    toy_vocabulary.gesture(still, None, None, "test only: no motion")
    with pytest.raises(ValueError, match="already"):
        extend(base, [base.classes[0]], clips=1)
    with pytest.raises(ValueError, match="unknown gesture"):
        extend(base, ["toy_test_no_such_gesture"], clips=1)
    with pytest.raises(ValueError, match="no synthesised motion"):
        extend(base, [still], clips=1)


def test_bias_calibration_lowers_the_new_row_until_it_wins_at_most_the_share_of_other_windows() -> None:
    """By hand: 100 windows of old classes, the new row leads the best old logit by 0..0.99 on
    them (and by more on its own windows); with share 0.05 the bias comes down by the 95th
    percentile of those leads, so the new class wins at most 5 % of the other windows."""
    from models.gesture.extend import _calibrate_bias

    lead = np.linspace(0.0, 0.99, 100)
    old = torch.zeros((110, 2))
    new = torch.from_numpy(np.r_[lead, np.full(10, 3.0)].astype(np.float32))[:, None]
    y = torch.from_numpy(np.r_[np.zeros(100, int), np.full(10, 2)])
    shift = _calibrate_bias(old, new, y, n_old=2, share=0.05)
    assert shift[0] == pytest.approx(np.quantile(lead, 0.95), abs=1e-6)
    assert int(((new[:100, 0] - float(shift[0])) > 0).sum()) <= 5
    assert _calibrate_bias(old, new - 5.0, y, n_old=2, share=0.05)[0] == 0.0  # never raised


def test_extending_an_ensemble_extends_each_member_as_alone(toy: str) -> None:
    from models.gesture.features import NUM_FEATURES
    from models.gesture.lstm import GestureLSTM, GestureModel, ensemble

    def member(seed: int) -> GestureModel:
        torch.manual_seed(seed)
        rng = np.random.default_rng(seed)
        return GestureModel(GestureLSTM(NUM_FEATURES, 2).eval(), ("standing", "walking"), "full",
                            rng.normal(size=NUM_FEATURES), rng.uniform(0.5, 2.0, NUM_FEATURES), {})  # fmt: skip

    a, b = member(8), member(9)
    kw = {"seed": 0, "clips": 4, "replay_clips": 2, "subjects": 4, "steps": 20}
    grown = extend(ensemble([a, b], {"seed": 8}), [toy], **kw).model
    alone = [extend(m, [toy], **kw).model for m in (a, b)]
    assert grown.classes == ("standing", "walking", toy)
    assert len(grown.members()) == 2
    assert len(grown.meta["extended"]["bias_shifts"]) == 2  # one list of shifts per member
    feats = np.random.default_rng(7).normal(size=(5, 10, NUM_FEATURES)).astype(np.float32)
    want = (alone[0].probabilities(feats) + alone[1].probabilities(feats)) / 2
    assert np.allclose(grown.probabilities(feats), want, atol=1e-5)
