"""GNSS presets, outages and the fused pose navigation uses (never the true pose)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agribot.core.geodesy import LocalFrame
from agribot.mission import Navigation
from agribot.navigation.gnss import GNSS_PRESETS, gnss_model
from agribot.navigation.localisation import Localiser
from agribot.sim.gnss import GnssReceiver


def _drive(preset: str, seed: int, dropout: float = 0.0, seconds: float = 60.0) -> tuple[np.ndarray, Localiser, int]:
    """Drive east at 0.8 m/s; returns (estimate errors per tick (N,), localiser, fixes missing)."""
    model = gnss_model(Navigation(gnss=preset, gnss_dropout_rate=dropout))
    rng = np.random.default_rng(seed)
    rx = GnssReceiver(model, np.random.default_rng(seed + 1), rng)
    loc = Localiser((0.0, 0.0, 0.0), model.sigma, 0.02)
    x, dt, errs, missing = 0.0, 0.1, [], 0
    for k in range(int(seconds / dt)):
        t = k * dt
        v_meas = 0.8 * (1.0 + 0.02 * rng.normal())
        loc.predict(v_meas, 0.003 * rng.normal(), dt)
        x += 0.8 * dt
        fix = rx.fix(t, x, 0.0)
        if fix is not None:
            loc.correct(fix)
        elif abs(t / model.period - round(t / model.period)) < 1e-6:
            missing += 1
        errs.append(math.hypot(loc.pose.x - x, loc.pose.y))
    return np.asarray(errs), loc, missing


def test_rtk_pose_is_centimetre_level() -> None:
    errs, _, _ = _drive("rtk", 1)
    assert errs[100:].max() < 0.06


def test_standard_gps_pose_is_metre_level_not_better() -> None:
    finals = np.array([_drive("standard", s, seconds=30.0)[0][-1] for s in range(8)])
    assert 0.2 < finals.mean() < 2.5  # the correlated bias does not average away


def test_outages_drop_fixes_and_the_filter_dead_reckons_through_them() -> None:
    errs, _loc, missing = _drive("rtk", 3, dropout=0.2)
    assert missing > 20
    assert errs.max() < 0.3  # odometry carries the pose through outages of a few seconds


def test_sigma_grows_during_an_outage_and_shrinks_after() -> None:
    loc = Localiser((0.0, 0.0, 0.0), GNSS_PRESETS["rtk"].sigma, 0.02)
    for _ in range(20):
        loc.predict(0.8, 0.0, 0.1)
        loc.correct((loc.pose.x, 0.0))
    settled = loc.pose.sigma
    for _ in range(50):  # 5 s without fixes
        loc.predict(0.8, 0.0, 0.1)
    assert loc.pose.sigma > 2 * settled
    loc.correct((loc.pose.x, 0.0))
    assert loc.pose.sigma < 0.8 * math.sqrt(settled * loc.pose.sigma) + settled


def test_outlier_fix_is_gated_unless_it_persists() -> None:
    loc = Localiser((0.0, 0.0, 0.0), 0.02, 0.02, max_rejects=3)
    for _ in range(10):
        loc.predict(0.0, 0.0, 0.1)
        loc.correct((0.0, 0.0))
    assert not loc.correct((5.0, 0.0))  # multipath jump: rejected
    assert loc.pose.x == pytest.approx(0.0, abs=0.01)
    for _ in range(3):
        loc.correct((5.0, 0.0))
    assert loc.fixes_rejected == 3 and loc.pose.x > 1.0  # it persisted: trusted again


def test_geodesy_round_trip_is_millimetre_exact() -> None:
    f = LocalFrame(39.3621, 22.9420)
    lat, lon = f.to_geodetic(123.4, -56.7)
    e, n = f.to_local(lat, lon)
    assert (e, n) == pytest.approx((123.4, -56.7), abs=1e-3)
