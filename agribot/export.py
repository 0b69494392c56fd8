"""``agribot export``: the three networks as ONNX, each checked against torch (parity).

For the gesture LSTM (input (1, T, F) feature columns, standardised inside the graph; an ensemble
of LSTMs outputs the log of its members' mean probability), the activity ST-GCN
((1, 4, W, 17) normalised window) and the tracking STS-GCN ((1, 4, T, 6) lower-limb
history) it writes ``<name>.onnx``, runs the same random inputs through torch and
onnxruntime, and prints the largest absolute difference and both latencies (one thread).
Needs the optional extra ``agribot[onnx]`` (onnx, onnxruntime, onnxscript).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.console import Console
from rich.table import Table

from agribot.output import write_json

WEIGHTS = Path(__file__).resolve().parents[1] / "models" / "weights"
TOLERANCE = 1e-4


def _gesture() -> tuple[torch.nn.Module, tuple[int, ...]]:
    from agribot.gestures import GESTURES
    from models.gesture.lstm import WINDOW_SAMPLES, load_model

    model = load_model(WEIGHTS / "gesture.pt", known_classes=set(GESTURES))
    return model.raw_net().eval(), (1, WINDOW_SAMPLES, len(model.columns))


def _activity() -> tuple[torch.nn.Module, tuple[int, ...]]:
    from models.activity.checkpoint import load_checkpoint
    from models.activity.synth import CLASSES

    model, _ = load_checkpoint(WEIGHTS / "activity.pt", CLASSES)
    return model.eval(), (1, 4, model.config.window, 17)


def _tracking() -> tuple[torch.nn.Module, tuple[int, ...]]:
    from models.tracking.predictor import load_checkpoint

    model, _ = load_checkpoint(WEIGHTS / "tracking.pt")
    return model.eval(), (1, model.config.in_channels, model.config.frames_in, 6)


NETWORKS: dict[str, Callable[[], tuple[torch.nn.Module, tuple[int, ...]]]] = {
    "gesture": _gesture,
    "activity": _activity,
    "tracking": _tracking,
}


def _time(fn: Callable[[], Any], n: int = 50) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e3


def export_one(name: str, out: Path, seed: int = 0) -> dict[str, Any]:
    """Export network ``name`` to ``out/<name>.onnx`` and measure parity and speed."""
    import onnxruntime as ort

    net, shape = NETWORKS[name]()
    torch.set_num_threads(1)
    x = torch.from_numpy(np.random.default_rng(seed).standard_normal(shape).astype(np.float32))
    path = out / f"{name}.onnx"
    out.mkdir(parents=True, exist_ok=True)
    torch.onnx.export(net, (x,), str(path), input_names=["input"], output_names=["output"], dynamo=False)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    with torch.inference_mode():
        ref = net(x).numpy()
    got = session.run(None, {"input": x.numpy()})[0]
    diff = float(np.max(np.abs(ref - got)))
    with torch.inference_mode():
        torch_ms = _time(lambda: net(x))
    ort_ms = _time(lambda: session.run(None, {"input": x.numpy()}))
    return {"network": name, "file": str(path), "input_shape": list(shape), "max_abs_diff": diff,
            "parity": diff <= TOLERANCE, "torch_ms": torch_ms, "onnxruntime_ms": ort_ms}  # fmt: skip


def main(argv: list[str]) -> int:
    """``agribot export``: ONNX files of the shipped networks with a torch parity check."""
    ap = argparse.ArgumentParser(prog="agribot export", description=main.__doc__)
    ap.add_argument("--out", default="runs/onnx", help="folder for the .onnx files")
    ap.add_argument("--only", choices=sorted(NETWORKS), action="append", help="export just these")
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    try:
        import onnxruntime  # noqa: F401
    except ModuleNotFoundError:
        Console(stderr=True).print("agribot export needs the optional extra: pip install 'agribot[onnx]'")
        return 2
    rows = []
    for name in args.only or sorted(NETWORKS):
        try:
            rows.append(export_one(name, Path(args.out)))
        except Exception as exc:  # a missing weights file: report it, export the rest
            rows.append({"network": name, "error": f"{type(exc).__name__}: {exc}"})
    table = Table(title=f"ONNX export (parity tolerance {TOLERANCE:g})")
    for col in ("network", "input", "max |torch - onnx|", "parity", "torch [ms]", "onnxruntime [ms]"):
        table.add_column(col, justify="left" if col == "network" else "right")
    for r in rows:
        if "error" in r:
            table.add_row(r["network"], "-", r["error"], "no", "-", "-")
        else:
            table.add_row(r["network"], "x".join(map(str, r["input_shape"])), f"{r['max_abs_diff']:.2e}",
                          "yes" if r["parity"] else "NO", f"{r['torch_ms']:.3f}", f"{r['onnxruntime_ms']:.3f}")
    Console().print(table)
    if args.json:
        write_json(Path(args.json), rows)
    return 0 if all(r.get("parity") for r in rows) else 1
