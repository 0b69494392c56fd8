"""Table I / III plumbing of ``agribot eval activity`` on a tiny model and tiny data."""

from __future__ import annotations

from pathlib import Path

import torch
from rich.console import Console

from models.activity.checkpoint import save_checkpoint
from models.activity.evaluate import table_i, table_iii, targets
from models.activity.stgcn import STGCN, STGCNConfig
from models.activity.synth import CLASSES
from models.activity.train import DataSpec

torch.set_num_threads(1)
DATA = DataSpec(train_subjects=(0,), test_subjects=(100,), test_sequences=1)


def test_table_i_scores_the_strategies_it_finds_and_names_the_missing(tmp_path: Path) -> None:
    model = STGCN(STGCNConfig(partition="distance", num_classes=len(CLASSES), channels=(8,),
                              strides=(1,), window=4)).eval()  # fmt: skip
    save_checkpoint(model, CLASSES, tmp_path / "distance.pt", {"data": {"train_subjects": [0]}})
    console = Console(record=True, width=200)
    rows = table_i(tmp_path, DATA, console)
    assert [r["partition"] for r in rows] == ["distance"]
    r = rows[0]
    assert 0.0 <= r["frame_accuracy"] <= 1.0 and r["transitions"] > 0
    assert r["transition_time_s"] > 0.3
    text = console.export_text()
    assert "spatial.pt: file not found" in text and "Distance" in text

    block = table_iii([tmp_path / "distance.pt"], DATA, console, seen=1)
    assert [(r["subject"], r["kind"]) for r in block] == [(0, "seen"), (100, "unseen")]
    met = targets([r for r in block if r["kind"] == "unseen"], console)
    assert set(met) == {"frame_accuracy>=95%", "loading_accuracy>=95%", "delay<=0.3s",
                        "delay<transition_time"}  # fmt: skip
