"""Streaming calibration: distance-dependent hysteresis and margin, chosen on training subjects."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agribot.recognisers.gesture import (
    DEFAULT_WEIGHTS,
    FarHysteresis,
    LabelHysteresis,
    NeuralGestureRecogniser,
    window_distance,
)
from models.gesture.calibrate import (
    AGREE_SHARE_GRID,
    DETECTION_BUDGET,
    DETECTION_TARGET,
    ELBOW_GRID,
    FAR_AGREE_GRID,
    FAR_GRID_M,
    MARGIN_GRID,
    SWING_BUDGET,
    SWING_GRID,
    VERY_FAR_AGREE_GRID,
    VERY_FAR_BUDGET,
    VERY_FAR_GRID_M,
    both_false,
    calibrate,
)
from models.gesture.lstm import load_model

STANDING, WAVE = 1, 0
P_WAVE = np.array([0.9, 0.1])
P_UNSURE = np.array([0.55, 0.45])  # a wave only 0.1 above standing


def test_far_windows_need_the_longer_agreement() -> None:
    h = LabelHysteresis(agree=2, far=FarHysteresis(far_m=6.0, far_agree=5), idle=STANDING)
    assert [h.step(P_WAVE, 3.0) for _ in range(2)] == [None, WAVE]  # near: 2 windows
    h = LabelHysteresis(agree=2, far=FarHysteresis(far_m=6.0, far_agree=5), idle=STANDING)
    assert [h.step(P_WAVE, 9.0) for _ in range(5)] == [None] * 4 + [WAVE]  # far: 5 windows
    assert h.step(None) is None and h.stable is None  # an unreadable window restarts it


def test_very_far_windows_need_the_longest_agreement() -> None:
    far = FarHysteresis(far_m=6.0, far_agree=3, very_far_m=8.5, very_far_agree=6)
    assert [far.agree_at(d, 2) for d in (3.0, 7.0, 8.5, 9.0)] == [2, 3, 3, 6]
    h = LabelHysteresis(agree=2, far=far, idle=STANDING)
    assert [h.step(P_WAVE, 9.0) for _ in range(6)] == [None] * 5 + [WAVE]
    h = LabelHysteresis(agree=2, far=far, idle=STANDING)
    assert [h.step(P_WAVE, 7.0) for _ in range(3)] == [None] * 2 + [WAVE]
    assert FarHysteresis.from_meta({"streaming": {"far_m": 6.0, "far_agree": 3}}).very_far_m == math.inf


def test_a_window_not_clearly_above_standing_votes_standing() -> None:
    h = LabelHysteresis(agree=2, far=FarHysteresis(margin=0.3), idle=STANDING)
    assert [h.step(P_UNSURE, 2.0) for _ in range(3)] == [None, STANDING, STANDING]
    plain = LabelHysteresis(agree=2, idle=STANDING)
    assert [plain.step(P_UNSURE, 2.0) for _ in range(2)] == [None, WAVE]


def test_a_share_of_the_last_windows_is_enough_with_a_k_of_n_vote() -> None:
    """agree 5 at share 0.8: 4 of the last 5 windows -- one look-alike window in a wave no
    longer restarts the count; the label is the newest window's class only."""
    seq = [P_WAVE, P_WAVE, np.array([0.1, 0.9]), P_WAVE, P_WAVE]
    strict = LabelHysteresis(agree=5, far=FarHysteresis(agree_share=1.0), idle=STANDING)
    assert [strict.step(p, 2.0) for p in seq] == [None] * 5
    vote = LabelHysteresis(agree=5, far=FarHysteresis(agree_share=0.8), idle=STANDING)
    assert [vote.step(p, 2.0) for p in seq] == [None] * 4 + [WAVE]
    assert vote.step(np.array([0.1, 0.9]), 2.0) == WAVE  # 1 standing of 5: the wave holds


def test_window_distance_is_the_median_shoulder_range() -> None:
    w = np.zeros((2, 10, 17, 4))
    w[..., 3] = 1.0
    w[0, :, 5:7, 0] = 4.0  # shoulders 4 m ahead
    w[1, :, 5:7, 3] = 0.0  # shoulders never seen
    d = window_distance(w)
    assert d[0] == pytest.approx(4.0) and math.isnan(d[1])
    # Seen shoulders only, (x, y) range: four seen values 3, 4, 5, 10 m -> median (4 + 5) / 2.
    v = np.zeros((1, 10, 17, 4))
    v[0, :, 5:7, 3] = 0.0
    for k, (sample, joint, x, y) in enumerate([(0, 5, 3.0, 0.0), (2, 6, 0.0, 4.0), (5, 5, 3.0, 4.0), (9, 6, 6.0, 8.0)]):
        v[0, sample, joint] = (x, y, 1.5 + k, 1.0)
    assert window_distance(v)[0] == pytest.approx(4.5)


def test_the_recogniser_reads_the_calibration_stored_with_the_weights() -> None:
    meta = load_model(DEFAULT_WEIGHTS).meta
    rec = NeuralGestureRecogniser()
    assert rec.far == FarHysteresis.from_meta(meta)
    if "streaming" in meta:
        s = meta["streaming"]
        assert (rec.far.far_m, rec.far.far_agree, rec.far.margin) == (s["far_m"], s["far_agree"], s["margin"])
        assert (rec.far.very_far_m, rec.far.very_far_agree) == (s.get("very_far_m", math.inf),
                                                                s.get("very_far_agree", rec.agree))  # fmt: skip
        assert rec.far.swing_amplitude == s.get("swing_amplitude", 0.0)
        assert rec.far.agree_share == s.get("agree_share", 1.0)
        assert rec.far.swing_elbow == s.get("swing_elbow", 0.0)
    with pytest.raises(ValueError, match="far_agree"):
        NeuralGestureRecogniser(far=FarHysteresis(6.0, 99))


def test_calibration_keeps_detection_within_budget_and_is_deterministic(tmp_path: Path) -> None:
    model = load_model(DEFAULT_WEIGHTS)
    no_real = tmp_path / "absent"  # synthetic calibration only (the real clips: test_gesture_real)
    a = calibrate(model, seed=0, n_subjects=8, streams=1, seconds=20.0, clips=2, real_root=no_real)
    b = calibrate(model, seed=0, n_subjects=8, streams=1, seconds=20.0, clips=2, real_root=no_real)
    assert a == b
    cal = a["calibration"]
    assert len(cal["grid"]) == len(FAR_GRID_M) * len(FAR_AGREE_GRID) * len(MARGIN_GRID)
    assert len(cal["very_far_grid"]) == 1 + len(VERY_FAR_GRID_M) * len(VERY_FAR_AGREE_GRID)
    assert len(cal["swing_grid"]) == len(AGREE_SHARE_GRID) * len(SWING_GRID) * len(MARGIN_GRID)  # stage 2's too
    chosen, stage1, stage2, plain = cal["chosen"], cal["stage1"], cal["stage2"], cal["plain"]
    assert stage1["detection_min"] >= min(plain["detection_min"] - DETECTION_BUDGET, DETECTION_TARGET) - 1e-9
    assert stage1["detection_min"] - stage2["detection_min"] <= VERY_FAR_BUDGET + 1e-9
    # each command, not only the worst, keeps its detection within the budgets (the far beckon)
    assert all(stage1["detection_by_class"][c] >= d - DETECTION_BUDGET - 1e-9
               for c, d in plain["detection_by_class"].items())  # fmt: skip
    assert all(stage2["detection_by_class"][c] >= d - VERY_FAR_BUDGET - 1e-9
               for c, d in stage1["detection_by_class"].items())  # fmt: skip
    assert stage2["false_per_10_min"] <= stage1["false_per_10_min"] <= plain["false_per_10_min"]
    assert (stage2["far_m"], stage2["far_agree"], stage2["margin"]) == (stage1["far_m"], stage1["far_agree"],
                                                                         stage1["margin"])  # fmt: skip
    # stage 3: the swing check, the share and the margin, never losing any command's detection
    assert stage2["detection_min"] - chosen["detection_min"] <= SWING_BUDGET + 1e-9
    assert all(chosen["detection_by_class"][c] >= d - SWING_BUDGET - 1e-9
               for c, d in stage2["detection_by_class"].items())  # fmt: skip
    assert both_false(chosen) <= both_false(stage2)
    assert (a["far_m"], a["far_agree"], a["very_far_m"], a["very_far_agree"]) == (
        stage2["far_m"], stage2["far_agree"], stage2["very_far_m"], stage2["very_far_agree"])
    assert (a["margin"], a["swing_amplitude"], a["agree_share"]) == (chosen["margin"], chosen["swing_amplitude"],
                                                                      chosen["agree_share"])  # fmt: skip
    # stage 4: the elbow threshold on top of stage 3's point, by the same rule
    stage3 = cal["stage3"]
    assert len(cal["elbow_grid"]) == (len(ELBOW_GRID) if stage3["swing_amplitude"] > 0.0 else 1)
    assert all(chosen["detection_by_class"][c] >= d - SWING_BUDGET - 1e-9
               for c, d in stage3["detection_by_class"].items())  # fmt: skip
    assert both_false(chosen) <= both_false(stage3)
    assert a["swing_elbow"] == chosen["swing_elbow"] and (chosen["swing_amplitude"] > 0.0 or not a["swing_elbow"])
