"""Identity evidence for the locked worker: is the person behind her track still her?

A tracker keeps ids by position only, so two people crossing can swap tracks; a command from
the locked *track* is then a command from the wrong *person*. Each detection therefore carries
an appearance descriptor: the chromaticity of the clothing over the torso (``top``) and the
legs (``bottom``), (6,) = (r, g, b) / (r + g + b) per part, NaN for a part not seen. Chromaticity
does not change with the brightness of the light, so sun and shade leave it alone. The
simulator renders it from each worker's clothing colours with per-frame noise; on a recording
it is the mean colour of the detection's torso and leg polygons (:func:`crop_appearance`).

:class:`IdentityGuard` keeps a short history of descriptors per track. When a worker locks, her
track's recent descriptors become the reference; afterwards the median of the track's last
``recent`` seconds must stay within ``tolerance`` of it (a mean chromaticity distance over the
parts both have), else there is *doubt* and the tree stops obeying that track until a new lock
gesture. Two people in the same colours cannot be told apart this way: that limit is stated in
the README, and the tracker's own continuity is then all there is.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

DESCRIPTOR = 6  # top (r, g, b) and bottom (r, g, b) chromaticity
CHEST_BAND = 0.5  # deepest chest band under the shoulders, in shoulder widths (about 0.2 m)
HANGING = 0.7  # an elbow hangs when it is this share of the upper arm's image length below its shoulder


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) colours -> (..., 3) chromaticity r/(r+g+b), g/(..), b/(..) (NaN for black)."""
    rgb = np.asarray(rgb, dtype=float)
    total = rgb.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 1e-6, rgb / total, np.nan)


def appearance_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean Euclidean chromaticity distance over the parts (top, bottom) both descriptors (6,)
    have; NaN when they share none."""
    dists = []
    for part in (slice(0, 3), slice(3, 6)):
        pa, pb = a[part], b[part]
        if np.isfinite(pa).all() and np.isfinite(pb).all():
            dists.append(float(np.linalg.norm(pa - pb)))
    return float(np.mean(dists)) if dists else math.nan


def crop_appearance(image_bgr: np.ndarray, keypoints: np.ndarray, min_conf: float = 0.5) -> np.ndarray:
    """The descriptor (6,) of one detection in a BGR image (H, W, 3): mean colour inside the polygons
    of :func:`part_polygons` (top, bottom). NaN for a part not seen."""
    out = np.full(DESCRIPTOR, np.nan)
    for k, poly in enumerate(part_polygons(keypoints, min_conf)):
        if poly is None:
            continue
        colour = _mean_inside(image_bgr, poly)
        if colour is not None:
            out[3 * k:3 * k + 3] = chromaticity(colour[::-1])  # BGR -> RGB
    return out


def part_polygons(kp: np.ndarray, min_conf: float = 0.5) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Pixel polygons (N, 2) of the clothing parts of one detection ``kp`` (17, 3) u, v [px], conf
    (COCO-17), None for a part not seen. The simulator's descriptor uses the same rule.

    * top: the torso, shoulders 5, 6 over hips 11, 12; with one side of the body out of the image,
      a strip along the side that is seen (shoulder to hip); with the hips hidden (a crop row in
      front of her), the chest band of :func:`_chest_band`;
    * bottom: the thighs, hips 11, 12 over knees 13, 14 (or the strip along one side)."""
    top = _part_polygon(kp, (5, 11), (6, 12), min_conf)
    if top is None:
        top = _chest_band(kp, min_conf)
    return top, _part_polygon(kp, (11, 13), (12, 14), min_conf)


def _ok(kp: np.ndarray, j: int, min_conf: float) -> bool:
    return bool(np.isfinite(kp[j, :2]).all() and kp[j, 2] >= min_conf)


def _chest_band(kp: np.ndarray, min_conf: float) -> np.ndarray | None:
    """The top when the hips are hidden (a crop row in front of her) but an elbow hangs below its
    seen shoulder, so the shirt above the elbow is above whatever hides the hips:

    * both shoulders (5, 6) seen: a band under the shoulder line down to the higher hanging elbow
      (7, 8), at most ``CHEST_BAND`` of the shoulder width deep;
    * one shoulder seen (she stands side-on): a strip a quarter of its length wide along the upper
      arm, shoulder to elbow, i.e. the sleeve (a worker in short sleeves reads as another top here).

    An elbow hangs when it is lower than its shoulder by at least ``HANGING`` of the upper arm's
    length in the image; None without one (arms up or forward) or without a seen shoulder."""
    hanging = {}
    for sh, el in ((5, 7), (6, 8)):
        if _ok(kp, sh, min_conf) and _ok(kp, el, min_conf):
            arm = kp[el, :2] - kp[sh, :2]
            length = float(np.hypot(*arm))
            if length > 0.0 and arm[1] >= HANGING * length:
                hanging[sh] = float(arm[1])
    if not hanging:
        return None
    if _ok(kp, 5, min_conf) and _ok(kp, 6, min_conf):
        left, right = kp[5, :2], kp[6, :2]
        width = float(np.linalg.norm(left - right))
        if width > 0.0:
            down = np.array([0.0, min(min(hanging.values()), CHEST_BAND * width)])
            return np.stack([left, right, right + down, left + down])
    sh = next(iter(hanging))
    return _strip(kp[sh, :2], kp[sh + 2, :2])


def _strip(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quad (4, 2) [px] a quarter of |b - a| wide along the segment a -> b."""
    along = b - a
    half = 0.125 * np.array([-along[1], along[0]])
    return np.stack([a - half, a + half, b + half, b - half])


def _part_polygon(kp: np.ndarray, left: tuple[int, int], right: tuple[int, int],
                  min_conf: float) -> np.ndarray | None:  # fmt: skip
    """Pixel polygon (N, 2) of a body part bounded by two (upper, lower) joint pairs: the quad
    when both sides are seen, else a strip a quarter of its length wide along the seen side."""
    if all(_ok(kp, j, min_conf) for j in (*left, *right)):
        return kp[[left[0], right[0], right[1], left[1]], :2]
    seen = [pair for pair in (left, right) if _ok(kp, pair[0], min_conf) and _ok(kp, pair[1], min_conf)]
    if not seen:
        return None
    return _strip(kp[seen[0][0], :2], kp[seen[0][1], :2])


def _mean_inside(image: np.ndarray, poly: np.ndarray) -> np.ndarray | None:
    """Mean colour (3,) of the pixels inside ``poly`` (N, 2) [px], or None if it covers too few."""
    import cv2

    h, w = image.shape[:2]
    pts = np.round(poly).astype(np.int32)
    x0, y0 = np.clip(pts.min(axis=0), 0, [w - 1, h - 1])
    x1, y1 = np.clip(pts.max(axis=0) + 1, 1, [w, h])
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillConvexPoly(mask, pts - [x0, y0], 1)
    if mask.sum() < 4:
        return None
    return np.array(cv2.mean(image[y0:y1, x0:x1], mask=mask)[:3])


@dataclass
class _History:
    times: deque[float] = field(default_factory=lambda: deque(maxlen=60))
    descriptors: deque[np.ndarray] = field(default_factory=lambda: deque(maxlen=60))


@dataclass
class IdentityGuard:
    """Per-track appearance history and the lock owner's reference.

    ``recent`` [s]: the window whose median is compared; ``min_frames``: descriptors a window
    needs before it says anything; ``tolerance``: chromaticity distance beyond which the track
    no longer looks like its owner.
    """

    tolerance: float = 0.06
    recent: float = 1.0
    min_frames: int = 4
    _tracks: dict[int, _History] = field(default_factory=dict)
    reference: np.ndarray | None = None  # the lock owner's descriptor (6,)
    owner_track: int | None = None
    owner_seen: tuple[float, tuple[float, float]] | None = None  # (t [s], world xy [m]) she was last tracked

    def observe(self, track_id: int, t: float, descriptor: np.ndarray | None) -> None:
        """Record this tick's descriptor (6,) of ``track_id`` (None or all-NaN: nothing seen)."""
        if descriptor is None or not np.isfinite(descriptor).any():
            return
        h = self._tracks.setdefault(track_id, _History())
        h.times.append(t)
        h.descriptors.append(np.asarray(descriptor, dtype=float))

    def signature(self, track_id: int, t: float, window: float | None = None) -> np.ndarray | None:
        """Median descriptor (6,) of ``track_id`` over the last ``window`` [s] (default ``recent``),
        or None with fewer than ``min_frames`` descriptors there."""
        h = self._tracks.get(track_id)
        if h is None:
            return None
        since = t - (self.recent if window is None else window) - 1e-9
        rows = [d for ti, d in zip(h.times, h.descriptors, strict=True) if ti >= since]
        if len(rows) < self.min_frames:
            return None
        stack = np.stack(rows)
        cols = np.isfinite(stack).sum(axis=0) >= self.min_frames
        if not cols.any():
            return None
        med = np.full(DESCRIPTOR, np.nan)
        med[cols] = np.nanmedian(stack[:, cols], axis=0)
        return med

    def enrol(self, track_id: int, t: float) -> None:
        """``track_id`` has just locked: its last few seconds of appearance become the reference."""
        self.owner_track = track_id
        self.reference = self.signature(track_id, t, window=3.0)

    def release(self) -> None:
        """The lock ended by the owner's own command or an operator reset: forget the owner."""
        self.owner_track, self.reference, self.owner_seen = None, None, None

    def distance(self, track_id: int, t: float) -> float:
        """Chromaticity distance of the track's recent window to the owner's reference (NaN: unknown)."""
        sig = self.signature(track_id, t)
        if sig is None or self.reference is None:
            return math.nan
        return appearance_distance(sig, self.reference)

    def doubt(self, track_id: int, t: float) -> str | None:
        """Why the locked ``track_id`` may no longer be its owner, or None. A track enrolled
        without enough appearance gets its reference from its first full window."""
        if self.owner_track != track_id:
            return None
        if self.reference is None:
            self.reference = self.signature(track_id, t, window=3.0)
            return None
        d = self.distance(track_id, t)
        if math.isfinite(d) and d > self.tolerance:
            return (f"track {track_id} no longer looks like the worker who locked "
                    f"(appearance {d:.2f} > {self.tolerance:.2f})")
        return None

    def looks_like_owner(self, track_id: int, t: float) -> bool:
        """Whether ``track_id`` (e.g. a new track after the owner was lost) matches the reference."""
        d = self.distance(track_id, t)
        return math.isfinite(d) and d <= self.tolerance

    def forget(self, track_id: int) -> None:
        """Drop the history of a deleted track (the owner's reference is kept)."""
        self._tracks.pop(track_id, None)
        if self.owner_track == track_id:
            self.owner_track = None
