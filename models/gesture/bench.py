"""``agribot bench``: per-update cost of the streaming gesture recogniser on one core.

Stages (one person, 10 Hz updates, a full 1 s window): ring buffer + resampling, the
seed-002 features, the LSTM forward pass, and the whole ``update`` call. Target: the whole
update <= 1 ms (issue 3).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from agribot.mission import Camera, Perception
from agribot.recognisers.gesture import NeuralGestureRecogniser
from models.gesture.features import arms_readable, resample_window, window_features
from models.gesture.synth import Clip, make_clip, sample_subject

TARGET_UPDATE_MS = 1.0


def _timings(fn, n: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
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


def measure(n: int = 600) -> list[dict]:
    """Timings [ms] of each stage: dicts with stage, p50_ms, p99_ms and target_ms."""
    torch.set_num_threads(1)
    rec = NeuralGestureRecogniser()
    clip = _readable_clip()
    frames = np.concatenate([clip.frames, clip.frames[::-1]] * (n // len(clip.frames) + 2))  # 10 Hz
    times = np.arange(len(frames)) * 0.1
    for i in range(12):  # warm up: fill the ring buffer
        rec.update(0, float(times[i]), frames[i])
    track = rec._tracks[0]
    buf_t, buf_f = np.fromiter(track.times, float), np.stack(track.frames)
    window = resample_window(buf_t, buf_f, float(buf_t[-1]))[None]
    feats = window_features(window)
    classify = rec.model.streaming()
    assert rec.update(0, float(times[12]), frames[12]) is not None, "bench clip must be readable"
    rows = [
        ("gesture: resample window", lambda i: resample_window(buf_t, buf_f, float(buf_t[-1]))),
        ("gesture: features", lambda i: window_features(window)),
        ("gesture: LSTM forward", lambda i: classify(feats)),
        ("gesture: update (one person)", lambda i: rec.update(0, float(times[13 + i]), frames[13 + i])),
    ]
    out = []
    for stage, fn in rows:
        p50, p99 = _timings(fn, n)
        row: dict = {"stage": stage, "p50_ms": p50, "p99_ms": p99}
        if stage.startswith("gesture: update"):
            row["target_ms"] = TARGET_UPDATE_MS
        out.append(row)
    return out


if __name__ == "__main__":
    for r in measure():
        print(f"{r['stage']:32s} p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms"
              + (f"  target {r['target_ms']} ms" if "target_ms" in r else ""))
