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
    """The descriptor (6,) of one detection in a BGR image (H, W, 3): mean colour inside the torso
    polygon (shoulders 5, 6 and hips 11, 12 of COCO-17 ``keypoints`` (17, 3) u, v [px], conf) and
    inside the thigh quadrilateral (hips 11, 12 and knees 13, 14); NaN for a part not seen."""
    import cv2

    out = np.full(DESCRIPTOR, np.nan)
    h, w = image_bgr.shape[:2]
    for k, joints in enumerate(((5, 6, 12, 11), (11, 12, 14, 13))):
        pts = keypoints[list(joints)]
        if not (np.isfinite(pts[:, :2]).all() and (pts[:, 2] >= min_conf).all()):
            continue
        poly = np.round(pts[:, :2]).astype(np.int32)
        x0, y0 = np.clip(poly.min(axis=0), 0, [w - 1, h - 1])
        x1, y1 = np.clip(poly.max(axis=0) + 1, 1, [w, h])
        if x1 - x0 < 2 or y1 - y0 < 2:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, poly - [x0, y0], 1)
        if mask.sum() < 4:
            continue
        b, g, r, _ = cv2.mean(image_bgr[y0:y1, x0:x1], mask=mask)
        out[3 * k:3 * k + 3] = chromaticity(np.array([r, g, b]))
    return out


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
