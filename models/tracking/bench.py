"""Per-tick cost of lower-limb prediction + fusion for one person on one core (``agribot bench``).

Stages: the STS-GCN forward alone, and a whole ``LowerLimbFuser.step`` (history to the robot
frame, prediction, Eq 1-2 fusion, following point, ring-buffer push), the per-person cost the
tracker pays every 10 Hz tick. Target: at most 2 ms per tick per person; seed 001 reports
29-33 ms for prediction and 0.1 ms for merging per frame (RTX 4090 desktop).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import FusionConfig, LowerLimbFuser
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor
from models.tracking.stsgcn import normalise
from models.tracking.synth import perceive, simulate_walk

TARGET_MS = 2.0
SEED_MS = 31.1  # seed 001: 29-33 ms prediction + 0.1 ms merging per frame


def _pct(samples: list[float]) -> tuple[float, float]:
    a = np.asarray(samples) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def measure(repeats: int = 600, weights: str | None = None) -> list[dict]:
    """Bench rows: ``stage``, ``p50_ms``, ``p99_ms``, optional ``target_ms``, ``seed_ms``."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        predictor = STSGCNPredictor.from_file(weights or DEFAULT_WEIGHTS)
        rng = np.random.default_rng(0)
        walk = simulate_walk("turns", rng, 30.0, follow=2.0, static_robot=False)
        skels = perceive(walk, None, rng)
        fuser = LowerLimbFuser(predictor, FusionConfig(), 0.1)
        steps, forwards = [], []
        for k in range(repeats):
            i = k % len(walk)
            pose = PoseEstimate(*map(float, walk.robot[i]), 0.0)
            t0 = time.perf_counter()
            fuser.step(0.1 * k, skels[i], pose)
            steps.append(time.perf_counter() - t0)
            if fuser.history:
                x, _ = normalise(fuser._history_in_robot_frame(pose))
                t0 = time.perf_counter()
                predictor.net(x)
                forwards.append(time.perf_counter() - t0)
        s50, s99 = _pct(steps[20:])
        f50, f99 = _pct(forwards[20:])
        return [
            {"stage": "tracking STS-GCN forward (NumPy, 1 person, 1 core)", "p50_ms": f50, "p99_ms": f99},
            {"stage": "tracking prediction + fusion per person per tick (1 core)", "p50_ms": s50, "p99_ms": s99,
             "target_ms": TARGET_MS, "seed_ms": SEED_MS},
        ]  # fmt: skip
    finally:
        torch.set_num_threads(threads)


if __name__ == "__main__":
    for row in measure():
        print(row)
