"""ONNX export of the shipped networks matches torch."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("onnxruntime", reason="optional extra agribot[onnx] not installed")

from agribot.export import TOLERANCE, WEIGHTS, export_one


@pytest.mark.parametrize("name", ["gesture", "activity", "tracking"])
def test_onnx_matches_torch(name: str, tmp_path: Path) -> None:
    if not (WEIGHTS / f"{name}.pt").exists():
        pytest.skip(f"no shipped {name} weights")
    row = export_one(name, tmp_path)
    assert Path(row["file"]).stat().st_size > 1000
    assert row["max_abs_diff"] <= TOLERANCE
