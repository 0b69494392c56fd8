"""``agribot eval tracking`` and the tracking bench on a small budget."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from models.tracking.evaluate import BURSTS, SEED_PATTERN, EvalSpec, burst_mask, evaluate, main, pattern_mask
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor


def test_seed_pattern_mask_matches_seed_001() -> None:
    mask, pos = pattern_mask(60, start=20, period=20)
    first = mask[20:30]
    assert first[0].tolist() == [False, True, False, True, False, False]  # right hip and knee
    assert first[4].tolist() == [True, False, True, False, False, False]  # left hip and knee
    assert first[6].all() and not first[7].any()  # whole lower body, then clear
    assert first[8].tolist() == [False, False, False, True, True, True]  # right knee, both ankles
    assert sum(bool(len(j)) for j in SEED_PATTERN) == 7  # "7 of 10 frames exhibit joint loss"
    assert (pos[20:30] == np.arange(10)).all() and (pos[30:40] == -1).all()


def test_burst_mask_hides_the_whole_lower_body_for_the_burst() -> None:
    mask, pos = burst_mask(100, 5, start=10, gap=20)
    assert mask[10:15].all() and not mask[15:35].any() and mask[35:40].all()
    assert pos[12] == 2


def test_fusion_beats_observation_under_the_seed_pattern_and_gives_up_on_long_bursts() -> None:
    result = evaluate(STSGCNPredictor.from_file(DEFAULT_WEIGHTS), EvalSpec(walks=1, duration=14.0))
    c = result["scenarios"]["c_seed_pattern"]
    assert c["fused"]["coverage"] > 0.95
    assert c["fused"]["mean_x"] < c["observation"]["mean_x"]
    assert c["fused"]["within_tol"] >= 0.97 > c["observation"]["within_tol"]  # 0.1 m tolerance, seed 001
    assert c["fused"]["max_x"] < c["observation"]["max_x"]
    longest = result["bursts"][max(BURSTS)]
    assert longest["fused"]["coverage"] < 0.7  # 3 s hidden: the fuser says lost, it does not guess


def test_eval_cli_prints_table_and_writes_plot_and_json(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    png, js = tmp_path / "fig.png", tmp_path / "e.json"
    assert main(["--walks", "1", "--duration", "8", "--plot", str(png), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "c_seed_pattern" in out and str(png) in out.replace("\n", "")
    assert png.stat().st_size > 10_000
    data = json.loads(js.read_text())
    assert {t["target"] for t in data["targets"]} and "a_walking" in data["scenarios"]


def test_bench_rows_are_within_the_per_person_budget() -> None:
    from models.tracking.bench import measure

    rows = measure(repeats=200)
    step = next(r for r in rows if "fusion" in r["stage"])
    assert step["target_ms"] == 2.0 and step["p50_ms"] < 2.0
