"""Subject-wise cross-validation of the real figures (models/gesture/crossfit.py, `--cross-subject`)."""

from __future__ import annotations

import json
import math

import pytest

from models.gesture.crossfit import fold_subjects, pooled
from models.gesture.lstm import load_model
from models.gesture.real import available
from models.gesture.train import DEFAULT_WEIGHTS, main
from models.realdata import data_root

TINY = ["--clips-per-class", "4", "--subjects", "8", "--stream-seconds", "10", "--hard-negatives", "0",
        "--max-epochs", "1", "--real-copies", "1", "--real-command-factor", "1", "--quiet"]  # fmt: skip


def test_a_fold_trains_on_every_other_training_subject() -> None:
    assert fold_subjects(3) == (1, 2, 4, 5)
    assert fold_subjects(1) == (2, 3, 4, 5)


@pytest.mark.parametrize("subject", [6, 7, 8, 0])
def test_evaluation_subjects_are_never_a_fold(subject: int) -> None:
    with pytest.raises(ValueError, match="evaluation only"):
        fold_subjects(subject)


def test_pooled_sums_counts_before_taking_shares() -> None:
    per = {
        1: {"waves": 4, "fired": 3, "wrong": 0, "nothing": 1, "minutes": 2.0, "false": 1,
            "by_command": {"navigate": 1}},
        2: {"waves": 4, "fired": 2, "wrong": 1, "nothing": 1, "minutes": 3.0, "false": 2,
            "by_command": {"emergency_stop": 2}},
    }  # fmt: skip
    p = pooled(per)
    assert (p["waves"], p["fired"], p["wrong"], p["nothing"], p["false"]) == (8, 5, 1, 2, 3)
    assert p["fired_share"] == pytest.approx(5 / 8)
    assert p["false_per_min"] == pytest.approx(3 / 5)
    assert p["by_command_per_min"] == pytest.approx({"emergency_stop": 0.4, "navigate": 0.2})
    assert p["by_command"] == {"emergency_stop": 2, "navigate": 1}


def test_pooled_of_nothing_is_nan_not_a_division_error() -> None:
    p = pooled({})
    assert p["waves"] == 0 and math.isnan(p["fired_share"]) and math.isnan(p["false_per_min"])


@pytest.mark.parametrize("flags, says", [(["--held-out", "6"], "evaluation only"),
                                         (["--real-copies", "0"], "--real-copies")])  # fmt: skip
def test_cross_subject_refuses_evaluation_subjects_and_no_real_data(
        flags: list[str], says: str, capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    assert main(["--cross-subject", *flags]) == 2
    assert says in capsys.readouterr().err


@pytest.mark.skipif(not available(), reason=f"real data folder {data_root()} not found")
def test_cross_subject_streams_the_held_out_subject_through_its_own_fold(tmp_path, capsys) -> None:
    out = tmp_path / "cs.json"
    assert main(["--cross-subject", "--held-out", "5", *TINY, "--folds-dir", str(tmp_path / "folds"),
                 "--json", str(out)]) == 0  # fmt: skip
    figures = json.loads(out.read_text())
    s5 = figures["per_subject"]["s5"]
    assert s5["waves"] == 4  # UTD-MHAD a3, subject 5, trials 1-4
    assert s5["fired"] + s5["nothing"] <= 4 and s5["minutes"] > 1.0
    assert figures["pooled"]["waves"] == 4
    fold = load_model(tmp_path / "folds" / "fold_s5.pt")
    assert fold.meta["held_out_subject"] == 5 and fold.meta["real_train_subjects"] == [1, 2, 3, 4]
    assert fold.meta["streaming"] == load_model(DEFAULT_WEIGHTS).meta["streaming"]  # streamed as the shipped
    assert "never saw" in capsys.readouterr().out
    # the same folds again, untrained this time, with the recipe's operating curve over two margins
    curve_json = tmp_path / "curve.json"
    assert main(["--cross-subject", "--held-out", "5", *TINY, "--folds-dir", str(tmp_path / "folds"),
                 "--reuse-folds", "--margins", "0", "1", "--json", str(curve_json)]) == 0  # fmt: skip
    again = json.loads(curve_json.read_text())
    assert again["per_subject"] == figures["per_subject"]  # the folds streamed, not retrained
    curve = again["margin_curve"]
    assert set(curve) == {"0", "1"} and curve["0"]["waves"] == curve["1"]["waves"] == 4
    assert curve["1"]["fired"] == 0 <= curve["0"]["fired"]  # softmax: no command beats the idle classes by 1
    assert "Operating curve" in capsys.readouterr().out


def test_reused_folds_must_be_there(tmp_path, capsys) -> None:
    assert main(["--cross-subject", "--held-out", "5", *TINY, "--reuse-folds"]) == 2
    assert "--folds-dir" in capsys.readouterr().err
    assert main(["--cross-subject", "--held-out", "5", *TINY, "--reuse-folds", "--folds-dir", str(tmp_path)]) == 2
    assert "fold_s5.pt" in capsys.readouterr().err


def test_real_folds_must_all_be_there(tmp_path) -> None:
    from models.gesture.train import load_folds

    with pytest.raises(FileNotFoundError, match=r"fold_s1\.pt"):
        load_folds(tmp_path)


@pytest.mark.skipif(not available(), reason=f"real data folder {data_root()} not found")
def test_calibration_reads_each_subjects_real_clips_through_its_own_fold() -> None:
    """``--real-folds``: subject s's clips are classified by the network trained without them."""
    import numpy as np

    from models.gesture.calibrate import calibration_sequences, real_sequences

    model = load_model(DEFAULT_WEIGHTS)
    walking = model.classes.index("walking")

    class Walker:  # a fold that reads every readable window as walking
        classes = model.classes

        def streaming(self):
            return self

        def many(self, features):
            return np.tile(np.eye(len(model.classes))[walking], (len(features), 1))

    seqs = calibration_sequences(model, 0, 4, streams=0, clips=0, real_folds={1: Walker(), 2: model})
    n1 = len(real_sequences(model.streaming(), model.classes, subjects=(1,)))
    plain = real_sequences(model.streaming(), model.classes, subjects=(2,))
    assert len(seqs) == n1 + len(plain) and all(s.real for s in seqs)
    for s in seqs[:n1]:  # subject 1 through the walker
        read = np.isfinite(s.probs).all(axis=1) & ~s.overhead
        assert read.any() and (s.probs[read].argmax(axis=1) == walking).all()
    for a, b in zip(seqs[n1:], plain, strict=True):  # subject 2 through the weights themselves
        np.testing.assert_array_equal(a.probs, b.probs)


def test_the_folds_and_the_full_training_make_their_real_views_alike() -> None:
    """Every real-view setting of the recipe reaches both callers (the folds once missed one)."""
    import inspect

    from models.gesture.realtrain import real_windows
    from models.gesture.train import TrainConfig, real_view_options

    config = TrainConfig(real_command_factor=3, hidden_arm_windows=True, real_arm_yaw=10.0, real_arm_lift=5.0,
                         real_arm_style_for="other", real_tempo=(0.9, 1.1))  # fmt: skip
    opts = real_view_options(config)
    assert opts == {"command_factor": 3, "hidden_low": True, "arm_yaw": 10.0, "arm_lift": 5.0,
                    "arm_style_for": "other", "tempo": (0.9, 1.1)}  # fmt: skip
    params = inspect.signature(real_windows).parameters
    recipe = set(params) - {"classes", "seed", "copies", "stride", "root", "subjects"}
    assert set(opts) == recipe  # a new real_windows setting must be passed on here


@pytest.mark.skipif(not available(), reason=f"real data folder {data_root()} not found")
def test_a_fold_of_an_ensemble_recipe_is_an_ensemble(tmp_path) -> None:
    assert main(["--cross-subject", "--held-out", "4", *TINY, "--members", "2",
                 "--folds-dir", str(tmp_path / "folds")]) == 0  # fmt: skip
    fold = load_model(tmp_path / "folds" / "fold_s4.pt")
    assert len(fold.members()) == 2 and len(fold.meta["best_epoch"]) == 2
    assert fold.meta["real_train_subjects"] == [1, 2, 3, 5]
