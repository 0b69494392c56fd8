"""This machine's matrix-multiply rate and FLOP counts of the networks (``agribot bench``).

FLOPs count a multiply-add as 2. :func:`matmul_gflops` is the reference an achieved GFLOP/s is
compared with: float32 ``torch.mm`` of two n x n matrices on one thread (2 n^3 FLOP each).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from agribot.timing import one_torch_thread, time_calls


def matmul_gflops(n: int = 512, repeats: int = 40) -> dict[str, Any]:
    """Median and best GFLOP/s of a float32 n x n ``torch.mm`` on one thread."""
    with one_torch_thread():
        g = torch.Generator().manual_seed(0)
        a, b = torch.randn(n, n, generator=g), torch.randn(n, n, generator=g)
        out = torch.empty(n, n)
        times = np.asarray(time_calls(lambda _: torch.mm(a, b, out=out), repeats, warmup=5))
    flop = 2.0 * n**3
    return {"n": n, "threads": 1, "dtype": "float32", "gflops_median": flop / float(np.median(times)) / 1e9,
            "gflops_best": flop / float(times.min()) / 1e9}  # fmt: skip


def lstm_stack_flops(net: nn.Module, steps: int) -> int:
    """FLOPs of one sequence of ``steps`` frames through every ``nn.LSTM`` and ``nn.Linear`` in
    ``net`` (4 gates x (input + hidden) x hidden multiply-adds per LSTM step; the last step only
    reaches the linear head, as in a many-to-one classifier)."""
    flops = 0
    for m in net.modules():
        if isinstance(m, nn.LSTM):
            size_in = m.input_size
            for _ in range(m.num_layers):
                flops += 2 * 4 * (size_in + m.hidden_size) * m.hidden_size * steps
                size_in = m.hidden_size
        elif isinstance(m, nn.Linear):
            flops += 2 * m.in_features * m.out_features
    return flops
