"""Per-update cost of the activity recogniser on one CPU core (``agribot bench``).

Stages: the shipped streaming update (history sampling + normalisation + ST-GCN forward, per
person per 10 Hz tick; target <= 5 ms) and, for comparison (issue 8), a reference
full-window ST-GCN as in the original network (10 units, 64-64-64-64-128-128-128-256-256-256
channels, temporal kernel 9, strides 2 at units 5 and 8, 30-frame window recomputed every
update). FLOPs per forward come from torch's FLOP counter and are named in the stage.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from agribot.recognisers.activity import DEFAULT_WEIGHTS, NeuralActivityRecogniser
from models.activity.stgcn import STGCN, STGCNConfig
from models.activity.synth import CLASSES, make_subjects, simulate_sequence

SEED_MS = 93.4  # seed 000 §IV-A: action recognition and output per update (laptop GPU)
TARGET_MS = 5.0
REFERENCE = STGCNConfig(
    partition="spatial", num_classes=len(CLASSES),
    channels=(64, 64, 64, 64, 128, 128, 128, 256, 256, 256),
    strides=(1, 1, 1, 1, 2, 1, 1, 2, 1, 1), temporal_kernel=9, window=30, dropout=0.0,
)  # fmt: skip


def forward_gflop(model: STGCN) -> float:
    """GFLOP of one single-person forward pass."""
    x = torch.zeros(1, 4, model.config.window, 17)
    with FlopCounterMode(display=False) as counter, torch.no_grad():
        model(x)
    return counter.get_total_flops() / 1e9


def _percentiles(samples: list[float]) -> tuple[float, float]:
    a = np.asarray(samples) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def time_updates(rec: NeuralActivityRecogniser, frames: np.ndarray, repeats: int) -> list[float]:
    """Wall time [s] of each streaming update over ``frames`` (T, 17, 4) at 10 Hz."""
    out = []
    for k in range(repeats):
        f = frames[k % len(frames)]
        t0 = time.perf_counter()
        rec.update(0, 0.1 * k, f)
        out.append(time.perf_counter() - t0)
    return out[20:]


@torch.no_grad()
def time_forward(model: STGCN, repeats: int) -> list[float]:
    """Wall time [s] of single-person full-window forwards."""
    x = torch.randn(1, 4, model.config.window, 17)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        model(x)
        out.append(time.perf_counter() - t0)
    return out[10:]


def measure(repeats: int = 300) -> list[dict]:
    """Bench rows: ``stage``, ``p50_ms``, ``p99_ms``, optional ``target_ms``, ``seed_ms``."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        frames = simulate_sequence(make_subjects([900])[0], np.random.default_rng(0), cycles=1).frames
        rec = NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS)
        shipped_gflop = forward_gflop(rec.model)  # type: ignore[arg-type]
        p50, p99 = _percentiles(time_updates(rec, frames, repeats))
        reference = STGCN(REFERENCE).eval()
        ref_gflop = forward_gflop(reference)
        r50, r99 = _percentiles(time_forward(reference, max(repeats // 3, 30)))
        w = rec.window
        return [
            {"stage": f"activity update, shipped ST-GCN ({w} frames, "
                      f"{shipped_gflop:.3f} GFLOP, 1 core)",
             "p50_ms": p50, "p99_ms": p99, "target_ms": TARGET_MS, "seed_ms": SEED_MS},
            {"stage": f"activity reference ST-GCN full window (10 units, 30 frames, "
                      f"{ref_gflop:.2f} GFLOP, 1 core)", "p50_ms": r50, "p99_ms": r99},
            {"stage": f"activity speed-up vs reference: {r50 / p50:.1f}x time, "
                      f"{ref_gflop / shipped_gflop:.1f}x FLOP", "p50_ms": p50, "p99_ms": p99,
             "target_ms": r50 / 7.0},
        ]  # fmt: skip
    finally:
        torch.set_num_threads(threads)


if __name__ == "__main__":
    for row in measure():
        print(row)
