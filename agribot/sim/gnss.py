"""Simulated GNSS receiver: fixes of the true position under a :class:`GnssModel`."""

from __future__ import annotations

import math

import numpy as np

from agribot.navigation.gnss import GnssModel


class GnssReceiver:
    """Produces a fix every ``model.period`` seconds, with correlated bias and outages.

    The white noise is drawn from ``rng_white`` (the simulator's sensor stream, two draws
    per fix as before bias and outages existed, so older missions keep their noise
    realisation); bias and outages come from their own stream ``rng``.
    """

    def __init__(self, model: GnssModel, rng: np.random.Generator, rng_white: np.random.Generator) -> None:
        self.model, self.rng, self.rng_white = model, rng, rng_white
        self._bias = rng.normal(size=2) * model.bias_sigma
        self._next = 0.0
        self._outage_until = -math.inf
        self.outages: list[tuple[float, float]] = []  # (start, end) [s], for the report

    def fix(self, t: float, x: float, y: float) -> tuple[float, float] | None:
        """The fix due at time ``t`` [s] for true position (x, y) [m], or None."""
        m = self.model
        if t < self._next - 1e-9:
            return None
        self._next += m.period
        phi = math.exp(-m.period / m.bias_tau)
        self._bias = phi * self._bias + math.sqrt(1.0 - phi * phi) * m.bias_sigma * self.rng.normal(size=2)
        if t < self._outage_until:
            return None
        if m.dropout_rate > 0.0 and self.rng.random() < m.dropout_rate * m.period:
            length = float(self.rng.exponential(m.outage_mean))
            self._outage_until = t + length
            self.outages.append((t, t + length))
            return None
        ex = m.white_sigma * float(self.rng_white.normal())
        ey = m.white_sigma * float(self.rng_white.normal())
        return float(x + self._bias[0] + ex), float(y + self._bias[1] + ey)
