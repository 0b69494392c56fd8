"""Per-update cost of the activity recogniser on one CPU core (``agribot bench``).

Stages: the shipped streaming update (history sampling + normalisation + ST-GCN forward, per
person per 10 Hz tick; target <= 5 ms) and, for comparison (issue 8), a reference
full-window ST-GCN as in the original network (10 units, 64-64-64-64-128-128-128-256-256-256
channels, temporal kernel 9, strides 2 at units 5 and 8, 30-frame window recomputed every
update). FLOPs per forward come from torch's FLOP counter and are named in the stage; each
network's achieved GFLOP/s is its FLOPs over its forward's median time (compare with the
machine's own matrix-multiply rate, ``agribot.flops.matmul_gflops``).
"""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from agribot.recognisers.activity import DEFAULT_WEIGHTS, NeuralActivityRecogniser
from agribot.timing import one_torch_thread, percentiles_ms, time_calls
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


def time_updates(rec: NeuralActivityRecogniser, frames: np.ndarray, repeats: int) -> list[float]:
    """Wall time [s] of each streaming update over ``frames`` (T, 17, 4) at 10 Hz (first 20 dropped)."""
    return time_calls(lambda k: rec.update(0, 0.1 * k, frames[k % len(frames)]), repeats - 20, warmup=20)


@torch.inference_mode()
def time_forward(model: STGCN, repeats: int) -> list[float]:
    """Wall time [s] of single-person full-window torch forwards (first 10 dropped)."""
    x = torch.randn(1, 4, model.config.window, 17)
    return time_calls(lambda _: model(x), repeats - 10, warmup=10)


def measure(repeats: int = 300) -> list[dict]:
    """Bench rows: ``stage``, ``p50_ms``, ``p99_ms``, optional ``target_ms``, ``seed_ms``, ``gflop``
    and ``gflops`` (achieved GFLOP/s of a network forward)."""
    with one_torch_thread():
        frames = simulate_sequence(make_subjects([900])[0], np.random.default_rng(0), cycles=1).frames
        rec = NeuralActivityRecogniser.from_file(DEFAULT_WEIGHTS)
        shipped_gflop = forward_gflop(rec.model)  # type: ignore[arg-type]
        p50, p99 = percentiles_ms(time_updates(rec, frames, repeats))
        x = np.random.default_rng(0).standard_normal((1, 4, rec.window, 17)).astype(np.float32)
        f50, f99 = percentiles_ms(time_calls(lambda _: rec.forward(x), repeats - 20, warmup=20))
        reference = STGCN(REFERENCE).eval()
        ref_gflop = forward_gflop(reference)
        r50, r99 = percentiles_ms(time_forward(reference, max(repeats // 3, 40)))
        w = rec.window
        return [
            {"stage": f"activity update, shipped ST-GCN ({w} frames, {shipped_gflop:.3f} GFLOP, 1 core)",
             "p50_ms": p50, "p99_ms": p99, "target_ms": TARGET_MS, "seed_ms": SEED_MS},
            {"stage": f"activity shipped ST-GCN forward ({rec.backend})", "p50_ms": f50, "p99_ms": f99,
             "gflop": shipped_gflop, "gflops": shipped_gflop / (f50 / 1e3)},
            {"stage": f"activity reference ST-GCN full window (10 units, 30 frames, "
                      f"{ref_gflop:.2f} GFLOP, torch, 1 core)", "p50_ms": r50, "p99_ms": r99,
             "gflop": ref_gflop, "gflops": ref_gflop / (r50 / 1e3)},
            {"stage": f"activity speed-up vs reference: {r50 / p50:.1f}x time, "
                      f"{ref_gflop / shipped_gflop:.1f}x FLOP (target >= 7x)", "p50_ms": p50, "p99_ms": p99,
             "target_ms": r50 / 7.0, "speedup": r50 / p50},
        ]  # fmt: skip


if __name__ == "__main__":
    for row in measure():
        print(row)
