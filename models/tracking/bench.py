"""Per-tick cost of lower-limb prediction + fusion for one person on one core (``agribot bench``).

Stages: the STS-GCN forward alone, and a whole ``LowerLimbFuser.step`` (history to the robot
frame, prediction, Eq 1-2 fusion, following point, ring-buffer push), the per-person cost the
tracker pays every 10 Hz tick. Target: at most 2 ms per tick per person; seed 001 reports
29-33 ms for prediction and 0.1 ms for merging per frame (RTX 4090 desktop). The forward's
FLOPs are counted from the NumPy network's matmuls (:func:`forward_flops`) for its GFLOP/s.
"""

from __future__ import annotations

import time

import numpy as np

from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import FusionConfig, LowerLimbFuser
from agribot.timing import one_torch_thread, percentiles_ms
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor
from models.tracking.stsgcn import NumpySTSGCN, normalise
from models.tracking.synth import perceive, simulate_walk

TARGET_MS = 2.0
SEED_MS = 31.1  # seed 001: 29-33 ms prediction + 0.1 ms merging per frame


def forward_flops(net: NumpySTSGCN) -> int:
    """FLOPs (multiply + add = 2) of one single-person forward of the NumPy STS-GCN."""
    t, q = net.config.frames_in, net.config.frames_out
    tv = t * 6
    flops = 2 * 3 * t * q * 6  # kinematic path, per joint T -> T'
    for m_t, w, _, _, _ in net.layers:
        c_out, c_in = w.shape
        flops += 2 * c_in * tv * m_t.shape[1] + 2 * c_out * c_in * tv
    flops += 2 * 3 * 6 * (t * net.h1w.shape[1] + net.h2w.shape[0] * net.h2w.shape[1])  # temporal head
    return flops


def measure(repeats: int = 600, weights: str | None = None) -> list[dict]:
    """Bench rows: ``stage``, ``p50_ms``, ``p99_ms``, optional ``target_ms``, ``seed_ms``."""
    with one_torch_thread():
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
        s50, s99 = percentiles_ms(steps[20:])
        f50, f99 = percentiles_ms(forwards[20:])
        gflop = forward_flops(predictor.net) / 1e9
        return [
            {"stage": f"tracking STS-GCN forward (NumPy float64, {gflop * 1e3:.2f} MFLOP, 1 person, 1 core)",
             "p50_ms": f50, "p99_ms": f99, "gflop": gflop, "gflops": gflop / (f50 / 1e3)},
            {"stage": "tracking prediction + fusion per person per tick (1 core)", "p50_ms": s50, "p99_ms": s99,
             "target_ms": TARGET_MS, "seed_ms": SEED_MS},
        ]  # fmt: skip


if __name__ == "__main__":
    for row in measure():
        print(row)
