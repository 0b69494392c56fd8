"""Per-keypoint depth for real images: sampled from a depth image, or estimated from the body.

Measured: the median of the valid pixels (finite, > 0) in a (2r+1)^2 window around each
keypoint -- robust to the holes and edge pixels of a real depth camera.

Estimated (plain video, no depth image), in order of preference:

1. ``metric`` landmarks (the pose backend's metric skeleton about the hip centre, e.g.
   MediaPipe's world landmarks): weak perspective, u_j - ū = fx (X_j - X̄) / Z, v_j - v̄ =
   fy (Y_j - Ȳ) / Z over the visible joints; the least-squares 1/Z is
   s = Σ(fx du dX + fy dv dY) / Σ(fx² dX² + fy² dY²), and joint j gets Z + (Z_j - Z̄)
   (Z where it has no metric landmark).
2. An assumed body height H (default :data:`ASSUMED_BODY_HEIGHT`): the summed pixel length of
   the visible torso (shoulder-hip), thigh and shank segments against their anthropometric
   lengths (agribot.core.body, Drillis & Contini): Z = f Σ L_m / Σ L_px with f = (fx + fy) / 2,
   the same Z for every joint. Leaning or turned bodies foreshorten segments: the estimate
   then reads too far. A worker whose height differs from H by k % is misjudged by k %.

Fused (:func:`fuse_person_depth`, every measured or estimated detection, in
:func:`agribot.perception.geometry.keypoints_to_robot`): a stereo camera's depth noise grows
as σ(z) = k z², 0.25-0.5 m per keypoint at 7 m for k = 0.005-0.01, far more than a body's own
depth. Each keypoint's offset from the person's median depth is shrunk by the Gaussian
posterior weight w = s² / (s² + σ(Z̄)²) (prior spread s of a joint's depth about the body's,
:data:`BODY_DEPTH_SPREAD`), so far away the pixel rays and one body depth carry the pose.
"""

from __future__ import annotations

import numpy as np

from agribot.core.body import HIP_HEIGHT, SHANK, SHOULDER_HEIGHT, THIGH
from agribot.core.sensing import Intrinsics
from agribot.core.skeleton import Joint

ASSUMED_BODY_HEIGHT = 1.7  # [m] an adult's, when nothing better is known
MIN_CONFIDENCE = 0.5  # keypoints used by the estimators
MIN_EXTENT_PX = 8.0  # less summed segment length than this: too small to estimate from
BODY_DEPTH_SPREAD = 0.15  # [m] s: a joint's depth about the body's median (torso 0.1 m, a hand forward 0.5)
MIN_FUSED_JOINTS = 3  # fewer confident keypoints with a depth than this: depths are left as measured

#: (joint, joint, length as a fraction of body height): the segments the height estimate uses.
SEGMENTS: tuple[tuple[int, int, float], ...] = (
    (Joint.LEFT_SHOULDER, Joint.LEFT_HIP, SHOULDER_HEIGHT - HIP_HEIGHT),
    (Joint.RIGHT_SHOULDER, Joint.RIGHT_HIP, SHOULDER_HEIGHT - HIP_HEIGHT),
    (Joint.LEFT_HIP, Joint.LEFT_KNEE, THIGH),
    (Joint.RIGHT_HIP, Joint.RIGHT_KNEE, THIGH),
    (Joint.LEFT_KNEE, Joint.LEFT_ANKLE, SHANK),
    (Joint.RIGHT_KNEE, Joint.RIGHT_ANKLE, SHANK),
)


def sample_depth(depth: np.ndarray, keypoints: np.ndarray, radius: int = 2) -> np.ndarray:
    """Median depth [m] of the valid pixels around each keypoint. (H, W), (17, 3) -> (17,).

    Keypoints outside the image, without a finite position or without any valid pixel in
    their window get NaN.
    """
    h, w = depth.shape
    out = np.full(keypoints.shape[0], np.nan)
    for j, (u, v) in enumerate(keypoints[:, :2]):
        if not (np.isfinite(u) and np.isfinite(v)):
            continue
        ui, vi = round(float(u)), round(float(v))
        if not (0 <= ui < w and 0 <= vi < h):
            continue
        win = depth[max(vi - radius, 0): vi + radius + 1, max(ui - radius, 0): ui + radius + 1]
        ok = win[np.isfinite(win) & (win > 0)]
        if ok.size:
            out[j] = float(np.median(ok))
    return out


def fuse_person_depth(depth: np.ndarray, confidence: np.ndarray, noise: float,
                      spread: float = BODY_DEPTH_SPREAD) -> np.ndarray:  # fmt: skip
    """One person's per-keypoint depths (17,) [m] fused with the body's median depth.

    Z̄ is the median depth of the keypoints with ``confidence`` >= :data:`MIN_CONFIDENCE`
    and a finite, positive depth; each depth becomes Z̄ + w (d_j - Z̄) with
    w = spread² / (spread² + σ²), σ = ``noise`` Z̄² [m] (``noise``: the sensor's k [1/m]).
    NaN depths stay NaN. With ``noise`` 0 or fewer than :data:`MIN_FUSED_JOINTS` confident
    depths the input is returned unchanged (a copy).
    """
    d = np.array(depth, dtype=float)
    ok = (np.asarray(confidence) >= MIN_CONFIDENCE) & np.isfinite(d) & (d > 0)
    if noise <= 0.0 or int(ok.sum()) < MIN_FUSED_JOINTS:
        return d
    z = float(np.median(d[ok]))
    sigma = noise * z * z
    w = spread * spread / (spread * spread + sigma * sigma)
    return z + w * (d - z)


def _visible(keypoints: np.ndarray) -> np.ndarray:
    return np.isfinite(keypoints[:, :2]).all(axis=1) & (keypoints[:, 2] >= MIN_CONFIDENCE)


def depth_from_metric(keypoints: np.ndarray, metric: np.ndarray, intr: Intrinsics) -> np.ndarray | None:
    """Per-joint depth (17,) [m] by weak perspective against metric landmarks (method 1), or None."""
    ok = _visible(keypoints) & np.isfinite(metric).all(axis=1)
    if ok.sum() < 3:
        return None
    du = keypoints[ok, 0] - keypoints[ok, 0].mean()
    dv = keypoints[ok, 1] - keypoints[ok, 1].mean()
    dx = metric[ok, 0] - metric[ok, 0].mean()
    dy = metric[ok, 1] - metric[ok, 1].mean()
    den = float(np.sum((intr.fx * dx) ** 2 + (intr.fy * dy) ** 2))
    num = float(np.sum(intr.fx * du * dx + intr.fy * dv * dy))
    if den <= 0.0 or num <= 0.0 or np.hypot(du, dv).sum() < MIN_EXTENT_PX:
        return None
    z = den / num
    rel = np.where(np.isfinite(metric[:, 2]), metric[:, 2] - metric[ok, 2].mean(), 0.0)
    return z + rel


def depth_from_height(keypoints: np.ndarray, intr: Intrinsics,
                      body_height: float = ASSUMED_BODY_HEIGHT) -> float | None:  # fmt: skip
    """Distance Z [m] of a person of ``body_height`` from their segment lengths (method 2), or None."""
    ok = _visible(keypoints)
    metres = pixels = 0.0
    for a, b, frac in SEGMENTS:
        if ok[a] and ok[b]:
            pixels += float(np.hypot(*(keypoints[a, :2] - keypoints[b, :2])))
            metres += frac * body_height
    if pixels < MIN_EXTENT_PX:
        return None
    return 0.5 * (intr.fx + intr.fy) * metres / pixels


def estimate_depth(keypoints: np.ndarray, intr: Intrinsics, metric: np.ndarray | None = None,
                   body_height: float = ASSUMED_BODY_HEIGHT) -> tuple[np.ndarray, str | None]:  # fmt: skip
    """Per-joint depth (17,) [m] without a depth image, and the method used.

    Returns ``(depth, "metric" | "body_height")``, or all-NaN depth and None when neither
    method has enough of the body to go on.
    """
    if metric is not None:
        d = depth_from_metric(keypoints, np.asarray(metric, float), intr)
        if d is not None:
            return d, "metric"
    z = depth_from_height(keypoints, intr, body_height)
    if z is not None:
        return np.full(keypoints.shape[0], z), "body_height"
    return np.full(keypoints.shape[0], np.nan), None
