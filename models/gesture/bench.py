"""``agribot bench``: per-update cost of the streaming gesture recogniser on one core.

Stages (one person, 10 Hz updates, a full 1 s window): ring buffer + resampling, the
seed-002 features, the LSTM forward pass with each inference backend (onnxruntime, the
run-time path, and TorchScript, the fallback), the whole ``update`` call with each, and
``update_many`` for four people in one call (cost per person). Target: the whole update
<= 1 ms for one person on one core (issue 3).

Run alone with ``python -m models.gesture.bench [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from agribot.mission import Camera, Perception
from agribot.recognisers.gesture import NeuralGestureRecogniser
from models.gesture.features import arms_readable, resample_window, window_features
from models.gesture.synth import Clip, make_clip, sample_subject

TARGET_UPDATE_MS = 1.0
BATCH_PEOPLE = 4
WARM = 60  # frames before timing: a full window plus the recogniser's first agreement, at most


def _timings(fn: Callable[[int], object], n: int) -> tuple[float, float]:
    out = np.empty(n)
    for i in range(n):
        t = time.perf_counter()
        fn(i)
        out[i] = (time.perf_counter() - t) * 1e3
    return float(np.percentile(out, 50)), float(np.percentile(out, 99))


def _readable_clip() -> Clip:
    """A default-noise "come" clip whose every window shows both arms (so each update runs
    the whole pipeline instead of stopping at the readability check)."""
    subject = sample_subject(np.random.default_rng(0))
    for seed in range(100):
        clip = make_clip("left_hand_come", np.random.default_rng(seed), subject,
                         perception=Perception(), camera=Camera(pitch_deg=5.0, height=1.4))
        windows = np.stack([clip.frames[i:i + 10] for i in range(len(clip.frames) - 9)])
        if arms_readable(windows).all():
            return clip
    raise RuntimeError("no readable benchmark clip found")


def _backends() -> list[str]:
    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        return ["torchscript"]
    return ["onnxruntime", "torchscript"]


def measure(n: int = 600, weights: str | Path | None = None) -> list[dict]:
    """Timings [ms] of each stage: dicts with stage, p50_ms, p99_ms and (for the whole
    one-person update) target_ms. ``weights``: the gesture weights (default the shipped; an
    ensemble's forward pass runs each member)."""
    torch.set_num_threads(1)
    clip = _readable_clip()
    frames = np.concatenate([clip.frames, clip.frames[::-1]] * (n // len(clip.frames) + 2))  # 10 Hz
    times = np.arange(len(frames)) * 0.1
    buf_t, buf_f = times[:13], frames[:13]
    window = resample_window(buf_t, buf_f, float(buf_t[-1]))[None]
    feats = window_features(window)
    rows: list[tuple[str, Callable[[int], object], bool]] = [
        ("gesture: resample window", lambda i: resample_window(buf_t, buf_f, float(buf_t[-1])), False),
        ("gesture: features", lambda i: window_features(window), False),
    ]
    for backend in _backends():
        rec = NeuralGestureRecogniser(weights, backend=backend)
        # warm up: fill the ring buffer and reach the first agreement (windows are readable by
        # construction; with the open-set class the first agreement may take a few more windows)
        got = [rec.update(0, float(times[i]), frames[i]) for i in range(WARM)]
        if got[-1] is None:
            raise RuntimeError(f"bench clip gave no estimate in its first {WARM / 10:g} s")
        classify = rec.model.streaming(backend)

        def update(i: int, r: NeuralGestureRecogniser = rec) -> object:
            return r.update(0, float(times[WARM + i]), frames[WARM + i])

        many = NeuralGestureRecogniser(weights, backend=backend)
        for i in range(WARM):
            many.update_many([(p, float(times[i]), frames[i]) for p in range(BATCH_PEOPLE)])

        def update_many(i: int, r: NeuralGestureRecogniser = many) -> object:
            return r.update_many([(p, float(times[WARM + i]), frames[WARM + i]) for p in range(BATCH_PEOPLE)])

        rows += [
            (f"gesture: LSTM forward ({backend})", lambda i, c=classify: c(feats), False),
            (f"gesture: update, one person ({backend})", update, True),
            (f"gesture: update_many, {BATCH_PEOPLE} people, per person ({backend})", update_many, False),
        ]
    out = []
    for stage, fn, target in rows:
        p50, p99 = _timings(fn, n)
        if "per person" in stage:
            p50, p99 = p50 / BATCH_PEOPLE, p99 / BATCH_PEOPLE
        row: dict = {"stage": stage, "p50_ms": p50, "p99_ms": p99}
        if target:
            row["target_ms"] = TARGET_UPDATE_MS
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the stage table; ``--json PATH`` writes the rows."""
    from rich.console import Console
    from rich.table import Table

    ap = argparse.ArgumentParser(prog="python -m models.gesture.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=600, help="timed calls per stage")
    ap.add_argument("--weights", type=Path, default=None, help="gesture weights (default: the shipped)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = measure(args.n, args.weights)
    table = Table(title="gesture recogniser, one core")
    for col in ("stage", "p50 [ms]", "p99 [ms]", "target [ms]"):
        table.add_column(col, justify="left" if col == "stage" else "right")
    for r in rows:
        verdict = ""
        if "target_ms" in r:
            verdict = f"{r['target_ms']:.1f} " + ("meets" if r["p50_ms"] <= r["target_ms"] else "MISSES")
        table.add_row(r["stage"], f"{r['p50_ms']:.3f}", f"{r['p99_ms']:.3f}", verdict)
    Console().print(table)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
