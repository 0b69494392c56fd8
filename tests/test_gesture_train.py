"""Training: deterministic for a seed, seed-002 early stopping, weights + model card."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from models.gesture.lstm import load_model
from models.gesture.synth import build_windows
from models.gesture.train import TrainConfig, fit, main, subject_split

CLASSES = ("left_fist", "standing", "walking")


def _data():  # type: ignore[no-untyped-def]
    return build_windows(CLASSES, clips_per_class=5, seed=1, n_subjects=8)


def test_training_is_deterministic_for_a_seed() -> None:
    data = _data()
    a = fit(data, TrainConfig(max_epochs=2))
    b = fit(data, TrainConfig(max_epochs=2))
    for (k, va), vb in zip(a.model.net.state_dict().items(), b.model.net.state_dict().values(), strict=True):
        assert torch.equal(va, vb), k


def test_early_stopping_restores_the_best_validation_epoch() -> None:
    result = fit(_data(), TrainConfig(max_epochs=60, patience=3, lr_patience=2))
    losses = [h["val_loss"] for h in result.history]
    assert len(losses) < 60
    assert result.best_epoch == int(np.argmin(losses)) + 1
    assert len(losses) - result.best_epoch == 3


def test_validation_holds_out_a_quarter_of_the_subjects() -> None:
    subjects = np.repeat(np.arange(20), 5)
    val = subject_split(subjects, 0.25, seed=0)
    assert len(np.unique(subjects[val])) == 5
    assert not set(subjects[val]) & set(subjects[~val])


def test_train_command_writes_weights_and_a_model_card(tmp_path: Path) -> None:
    out = tmp_path / "g.pt"
    rc = main(["--clips-per-class", "3", "--subjects", "4", "--stream-seconds", "0", "--max-epochs", "2",
               "--hard-negatives", "2", "--real-copies", "0", "--classes", *CLASSES, "--no-eval", "--no-calibrate",
               "--quiet",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    model = load_model(out)
    assert model.classes == CLASSES
    assert model.meta["config"]["hard_negative_clips"] == 2
    card = out.with_suffix(".md").read_text()
    assert str(out) not in card  # the card names the command that makes the weights, not where they went
    for needle in ("agribot train gesture", "left_fist", "seed 0", "Validation", "Trained:",
                   "2 extra `standing` clips"):  # fmt: skip
        assert needle in card
    out.with_suffix(".md").unlink()
    assert main(["--card-only", "--no-eval", "--out", str(out)]) == 0  # the card again, from the weights
    assert out.with_suffix(".md").read_text() == card


def test_the_card_command_drops_only_the_flags_that_do_not_change_the_weights() -> None:
    from models.gesture.train import reproducing_command

    argv = ["--hard-negatives", "500", "--out", "/tmp/x.pt", "--no-eval", "--seed", "3", "--out=/y.pt", "--quiet"]
    assert reproducing_command(argv) == "agribot train gesture --hard-negatives 500 --seed 3"
    assert reproducing_command([]) == "agribot train gesture"


def test_the_card_says_which_windows_the_weights_were_trained_on(tmp_path: Path) -> None:
    # The shipped weights were trained on windows with both elbows seen (TrainConfig.hidden_arm_windows
    # off); a run with it on was trained on hidden-arm windows too. The card's coverage line follows.
    import copy
    import json

    from agribot.recognisers.gesture import DEFAULT_WEIGHTS
    from models.gesture.train import write_card

    model = load_model(DEFAULT_WEIGHTS)
    card = (Path(DEFAULT_WEIGHTS).parent / "gesture.md").read_text()
    block = card[card.index("```\n{") + 4:]
    metrics = json.loads(block[:block.index("```")])
    lines = {}
    for flag in (False, True):
        meta = copy.deepcopy(model.meta)
        meta.setdefault("config", {})["hidden_arm_windows"] = flag
        write_card(tmp_path / f"{flag}.md", meta, model.classes, metrics)
        text = (tmp_path / f"{flag}.md").read_text()
        lines[flag] = next(ln for ln in text.splitlines() if ln.startswith("- Coverage"))
    assert "trained on windows with both shoulders and elbows seen" in lines[False]
    assert "the other seen or hidden low" in lines[True] and "elbows seen (" not in lines[True]


def test_a_rewritten_card_keeps_its_hand_written_provenance_only_for_the_same_network(tmp_path: Path) -> None:
    """``--card-only`` / ``--calibrate-only`` re-measure the same network: the card's hand-written
    sections (from "How these weights were chosen" on) survive; a new training starts afresh."""
    import copy
    import json

    from agribot.recognisers.gesture import DEFAULT_WEIGHTS
    from models.gesture.train import NOTES_HEADING, write_card

    model = load_model(DEFAULT_WEIGHTS)
    shipped = (Path(DEFAULT_WEIGHTS).parent / "gesture.md").read_text()
    block = shipped[shipped.index("```\n{") + 4:]
    metrics = json.loads(block[:block.index("```")])
    notes = f"{NOTES_HEADING} (honest provenance)\n\nRun 1 was rejected.\n\n## Later\n\nA recalibration.\n"
    card = tmp_path / "gesture.md"
    for keep in (True, False):
        card.write_text("# old generated part\n\n- Macro F1 0.1\n\n" + notes)
        write_card(card, copy.deepcopy(model.meta), model.classes, metrics, keep_notes=keep)
        text = card.read_text()
        assert "Macro F1 0.1" not in text and text.startswith("# Gesture recogniser")
        assert (notes.strip() in text) is keep and text.count(NOTES_HEADING) == int(keep)


def test_members_trains_one_network_per_seed_into_one_file(tmp_path: Path) -> None:
    out = tmp_path / "ens.pt"
    flags = ["--clips-per-class", "3", "--subjects", "4", "--stream-seconds", "0", "--max-epochs", "1",
             "--hard-negatives", "0", "--real-copies", "0", "--classes", *CLASSES, "--no-eval", "--no-calibrate",
             "--quiet"]  # fmt: skip
    assert main([*flags, "--seed", "3", "--members", "2", "--out", str(out)]) == 0
    model = load_model(out)
    assert [m["seed"] for m in model.meta["members"]] == [3, 4]
    assert model.meta["config"]["members"] == 2
    # each member is the network that recipe trains alone with its seed
    alone = tmp_path / "seed4.pt"
    assert main([*flags, "--seed", "4", "--out", str(alone)]) == 0
    second = model.members()[1].net.state_dict()
    for k, v in load_model(alone).net.state_dict().items():
        assert torch.equal(second[k], v), k
    card = out.with_suffix(".md").read_text()
    assert "Ensemble of 2 networks" in card and "seeds 3, 4" in card
