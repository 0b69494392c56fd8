"""GNSS receiver error models: presets for RTK-like and standard (autonomous/SBAS) GPS.

A fix is truth + bias + white noise, per axis:

    b[k+1] = φ b[k] + sqrt(1 - φ²) σ_b n[k],   φ = exp(-T / τ)     (first-order Gauss-Markov)
    z[k]   = p_true[k] + b[k] + σ_w e[k],       n, e ~ N(0, 1)

The correlated term ``b`` matters: white noise alone would average away in the filter and
make standard GPS look far better than it is at a stop. Outages (trees, buildings, a
receiver restart) begin at ``dropout_rate`` per second and last an exponential time of
mean ``outage_mean``; no fix is reported during one.

Presets (per-axis σ [m]):
- ``rtk``: fixed-integer RTK, σ_w 0.015, σ_b 0.01, τ 60 s -- centimetre level.
- ``standard``: single-frequency code GPS with SBAS, σ_w 0.6, σ_b 0.8, τ 120 s, i.e. 1.0 m
  per axis in total (CEP ≈ 1.2 m; datasheets of consumer receivers give 1.5-2.5 m CEP, so
  this is the better end of "metre level").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from agribot.config.robot import Navigation

GNSS_PERIOD = 0.2  # [s] 5 Hz fixes


@dataclass(frozen=True)
class GnssModel:
    """Error model of a GNSS receiver (module docstring); σ per axis [m], times [s]."""

    white_sigma: float
    bias_sigma: float
    bias_tau: float
    period: float = GNSS_PERIOD
    dropout_rate: float = 0.0  # [1/s]
    outage_mean: float = 3.0  # [s]

    @property
    def sigma(self) -> float:
        """Total per-axis standard deviation of a fix [m]."""
        return math.hypot(self.white_sigma, self.bias_sigma)


GNSS_PRESETS: dict[str, GnssModel] = {
    "rtk": GnssModel(white_sigma=0.015, bias_sigma=0.01, bias_tau=60.0),
    "standard": GnssModel(white_sigma=0.6, bias_sigma=0.8, bias_tau=120.0),
}


def gnss_model(nav: Navigation) -> GnssModel:
    """The receiver model a mission's navigation settings select."""
    model = GNSS_PRESETS[nav.gnss]
    if nav.gnss_sigma is not None:
        model = replace(model, white_sigma=nav.gnss_sigma)
    return replace(model, dropout_rate=nav.gnss_dropout_rate, outage_mean=nav.gnss_outage)
