"""Skeleton windows -> ST-GCN input tensors, shared by training and the streaming recogniser.

Normalisation (robot frame in, person-centred frame out): the horizontal origin moves to the
hip midpoint of the window's last frame and the axes turn about z so that +x points from the
robot to the person (the viewing bearing is removed, the person's own heading is kept);
z stays the height above the ground [m]. Missing joints (NaN or confidence 0) become zeros
with confidence 0.
"""

from __future__ import annotations

import numpy as np

from agribot.core.skeleton import HIP_JOINTS, NUM_JOINTS


def _reference_points(xyz: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per window the hip midpoint of the last frame, else any valid joint's mean. (N, 2)."""
    n = xyz.shape[0]
    ref = np.zeros((n, 2))
    found = np.zeros(n, dtype=bool)
    hips = list(HIP_JOINTS)
    for pts, ok in (
        (xyz[:, -1, hips, :2], valid[:, -1, hips]),  # last frame's hips
        (xyz[:, -1, :, :2], valid[:, -1, :]),  # last frame, any joint
        (xyz[:, :, hips, :2].reshape(n, -1, 2), valid[:, :, hips].reshape(n, -1)),
        (xyz[..., :2].reshape(n, -1, 2), valid.reshape(n, -1)),
    ):
        count = ok.sum(axis=1)
        take = ~found & (count > 0)
        if take.any():
            s = np.where(ok[..., None], pts, 0.0).sum(axis=1)
            ref[take] = s[take] / count[take, None]
            found |= take
    return ref


def normalise_windows(frames: np.ndarray) -> np.ndarray:
    """Robot-frame windows -> network input.

    Shape: (N, W, 17, 4) x, y, z [m], confidence -> (N, 4, W, 17) float32 (N, C, T, V).
    """
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 4 or frames.shape[2:] != (NUM_JOINTS, 4):
        raise ValueError(f"expected windows of shape (N, W, 17, 4), got {frames.shape}")
    xyz, conf = frames[..., :3], frames[..., 3]
    valid = np.isfinite(xyz).all(axis=-1) & np.isfinite(conf) & (conf > 0)
    ref = _reference_points(xyz, valid)
    phi = np.arctan2(ref[:, 1], ref[:, 0])
    c, s = np.cos(phi)[:, None, None], np.sin(phi)[:, None, None]
    dx = xyz[..., 0] - ref[:, 0, None, None]
    dy = xyz[..., 1] - ref[:, 1, None, None]
    out = np.stack([c * dx + s * dy, -s * dx + c * dy, xyz[..., 2], conf], axis=1)
    out = np.where(valid[:, None], out, 0.0)
    return out.astype(np.float32)


def window_indices(num_frames: int, window: int, ends: np.ndarray | None = None) -> np.ndarray:
    """Frame indices of the causal window ending at each frame; early windows repeat frame 0.

    Shape: (len(ends), window), int.
    """
    ends = np.arange(num_frames) if ends is None else np.asarray(ends)
    return np.clip(ends[:, None] - window + 1 + np.arange(window)[None, :], 0, num_frames - 1)


def sequence_windows(frames: np.ndarray, window: int, ends: np.ndarray | None = None) -> np.ndarray:
    """Normalised causal windows of one recording (T, 17, 4). Shape: (N, 4, window, 17)."""
    return normalise_windows(frames[window_indices(len(frames), window, ends)])
