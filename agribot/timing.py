"""Wall-clock timing helpers shared by every ``bench`` module: repeat a call, report p50/p99.

All durations are seconds internally and milliseconds in the returned figures.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np


def percentiles_ms(samples_s: Sequence[float]) -> tuple[float, float]:
    """(p50, p99) [ms] of durations given in seconds."""
    a = np.asarray(samples_s, dtype=float) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def time_calls(fn: Callable[[int], object], repeats: int, warmup: int = 0) -> list[float]:
    """Durations [s] of ``fn(i)`` for i = 0 .. warmup + repeats - 1, the first ``warmup`` dropped."""
    out = []
    clock = time.perf_counter
    for i in range(warmup + repeats):
        t0 = clock()
        fn(i)
        out.append(clock() - t0)
    return out[warmup:]


class Accumulator:
    """Sums the time spent inside wrapped calls (``wrap``) until ``take`` reads and resets it."""

    def __init__(self) -> None:
        self.total = 0.0
        self.calls = 0

    def wrap(self, fn: Callable[..., object]) -> Callable[..., object]:
        """``fn`` with its wall time added to this accumulator on every call."""
        clock = time.perf_counter

        def timed(*args: object, **kwargs: object) -> object:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total += clock() - t0
                self.calls += 1

        return timed

    def take(self) -> float:
        """Seconds accumulated since the last ``take``; resets to zero."""
        total, self.total, self.calls = self.total, 0.0, 0
        return total


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run the block with torch on one intra-op thread (the robot's per-person batches; the
    benches' "1 core" figures), restoring the thread count afterwards."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
