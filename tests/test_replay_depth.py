"""Per-keypoint depth: window medians of a depth image, and the two estimates without one."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.core.skeleton import Joint
from agribot.perception.depth import (
    SEGMENTS,
    depth_from_height,
    depth_from_metric,
    estimate_depth,
    sample_depth,
)
from agribot.sources.base import Intrinsics

INTR = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)


def _kp(points: dict[int, tuple[float, float]]) -> np.ndarray:
    kp = np.full((17, 3), np.nan)
    kp[:, 2] = 0.0
    for j, (u, v) in points.items():
        kp[j] = (u, v, 0.9)
    return kp


def test_window_median_ignores_holes_and_outliers() -> None:
    depth = np.full((20, 20), 2.0, np.float32)
    depth[8:13, 8:13] = [[0, 0, 0, 3.0, 3.0], [0, 0, 2.5, 2.5, 3.0], [2.5, 2.5, 2.5, 2.5, 9.0],
                         [np.nan, 2.5, 2.5, 2.5, 2.5], [2.5, 2.5, 2.5, 2.5, 2.5]]  # fmt: skip
    kp = _kp({0: (10.0, 10.0), 1: (0.4, 0.4), 2: (19.4, 19.4)})
    kp[3] = (np.nan, np.nan, 0.0)
    kp[4] = (25.0, 5.0, 0.9)  # outside the image
    d = sample_depth(depth, kp, radius=2)
    # the 25-pixel window around (10, 10) has 5 zeros and one NaN -> 19 valid: 2.5 x14, 3.0 x4, 9.0 -> median 2.5
    assert d[0] == pytest.approx(2.5)
    assert d[1] == pytest.approx(2.0) and d[2] == pytest.approx(2.0)  # clipped windows at the corners
    assert np.isnan(d[3]) and np.isnan(d[4])
    empty = np.zeros((20, 20), np.float32)
    assert np.isnan(sample_depth(empty, kp)).all()


def test_height_estimate_by_hand() -> None:
    # H = 1.7 m: torso 0.288 H = 0.4896 m, thigh 0.245 H = 0.4165 m, shank 0.246 H = 0.4182 m.
    # A person 2.5 m away with f = 500 px shows them as 97.92, 83.30 and 83.64 px.
    s, h, k, a = 100.0, 197.92, 281.22, 364.86
    kp = _kp({Joint.LEFT_SHOULDER: (300, s), Joint.RIGHT_SHOULDER: (340, s), Joint.LEFT_HIP: (305, h),
              Joint.RIGHT_HIP: (335, h), Joint.LEFT_KNEE: (305, k), Joint.RIGHT_KNEE: (335, k),
              Joint.LEFT_ANKLE: (305, a), Joint.RIGHT_ANKLE: (335, a)})  # fmt: skip
    # torso segments are slanted: sqrt(97.92^2 + 5^2) = 98.048 px each
    pixels = 2 * np.hypot(97.92, 5.0) + 2 * 83.30 + 2 * 83.64
    metres = 2 * (0.4896 + 0.4165 + 0.4182)
    assert depth_from_height(kp, INTR, 1.7) == pytest.approx(500.0 * metres / pixels, rel=1e-4)
    assert depth_from_height(kp, INTR, 1.7) == pytest.approx(2.5, rel=0.01)
    assert depth_from_height(kp, INTR, 1.87) == pytest.approx(2.75, rel=0.01)  # 10 % taller: 10 % farther
    # legs hidden: the torso alone (both sides) still gives the distance
    legs_gone = kp.copy()
    legs_gone[[Joint.LEFT_KNEE, Joint.RIGHT_KNEE, Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE], 2] = 0.1
    assert depth_from_height(legs_gone, INTR) == pytest.approx(500 * 0.4896 / np.hypot(97.92, 5.0), rel=1e-4)
    # only a head: nothing to go on
    assert depth_from_height(_kp({0: (320, 100), 1: (315, 95)}), INTR) is None
    depth, how = estimate_depth(kp, INTR)
    assert how == "body_height" and np.allclose(depth, depth[0])


def test_metric_estimate_by_hand() -> None:
    # Four joints 0.4 m apart in a square about the hip centre, 3 m away with f = 500 px:
    # 0.4 m shows as 500 * 0.4 / 3 = 66.67 px; the right pair sits 0.1 m nearer (z offsets).
    metric = np.full((17, 3), np.nan)
    metric[5] = (-0.2, -0.2, 0.0)
    metric[6] = (0.2, -0.2, -0.1)
    metric[11] = (-0.2, 0.2, 0.0)
    metric[12] = (0.2, 0.2, -0.1)
    half = 500 * 0.2 / 3.0
    kp = _kp({5: (320 - half, 240 - half), 6: (320 + half, 240 - half),
              11: (320 - half, 240 + half), 12: (320 + half, 240 + half)})  # fmt: skip
    d = depth_from_metric(kp, metric, INTR)
    assert d is not None
    # Z of the centroid = 3; joint depth = 3 + (z_j - mean z) = 3 +- 0.05
    assert d[5] == pytest.approx(3.05) and d[6] == pytest.approx(2.95)
    assert d[0] == pytest.approx(3.0)  # no metric landmark: the centroid depth
    depth, how = estimate_depth(kp, INTR, metric)
    assert how == "metric" and depth[11] == pytest.approx(3.05)
    # too few joints with metric landmarks: falls back to the body height (torso 0.288 H over 2 half px)
    metric[[6, 11, 12]] = np.nan
    depth, how = estimate_depth(kp, INTR, metric)
    assert how == "body_height" and depth[5] == pytest.approx(500 * 0.288 * 1.7 / (2 * half))
    depth, how = estimate_depth(_kp({0: (320, 100)}), INTR, metric)
    assert how is None and np.isnan(depth).all()


def test_segment_table_is_the_simulator_body() -> None:
    # torso, thigh, shank of both sides, lengths as fractions of body height
    assert len(SEGMENTS) == 6
    assert sum(f for *_, f in SEGMENTS) == pytest.approx(2 * (0.288 + 0.245 + 0.246))
