"""Generic loaders for the real Kinect v1 recordings in ``../shared/data`` (read in place).

Two public datasets (see ``shared/data/README.md``; cite them with any number they give):

- UTKinect-Action3D (Xia, Chen, Aggarwal, CVPR-W 2012): continuous recordings
  ``joints/joints_sXX_eYY.txt`` (frame id at 30 fps, 20 joints x, y, z in Kinect SDK order)
  with action ranges in ``joints/actionLabel_modified.txt``.
- UTD-MHAD (Chen, Jafari, Kehtarnavaz, ICIP 2015): ``Skeleton/aA_sS_tT_skeleton.mat`` with
  ``d_skel`` shaped (20, 3, T) at about 30 fps in the UTD joint order.

Everything here is dataset plumbing only: times [s], Kinect-20 joints, COCO-17 frames, and
the Kinect camera frame -> robot frame rotation. Recogniser-specific labelling lives with
each model (``models/gesture/real.py``, ``models/activity``).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agribot.core.skeleton import KINECT_SDK_ORDER, UTD_MHAD_ORDER, kinect_to_coco

UTKINECT_FPS = 30.0  # video frame rate the UTKinect frame ids count in [Hz]
UTD_MHAD_FPS = 30.0  # [Hz]
DEFAULT_SENSOR_HEIGHT = 1.0  # [m] assumed Kinect height above the floor (not recorded)


def data_root(path: str | os.PathLike[str] | None = None) -> Path:
    """The real-data folder: ``path``, else ``$AGRIBOT_DATA``, else ``<repo>/../shared/data``."""
    if path is not None:
        return Path(path)
    env = os.environ.get("AGRIBOT_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


@dataclass(frozen=True)
class Recording:
    """One real skeleton sequence.

    ``times`` (T,) [s] from the recording's start; ``joints`` (T, 20, 3) Kinect camera frame
    [m] (x to the sensor's left, y up, z away from the sensor); ``order`` the joint order.
    """

    name: str
    times: np.ndarray
    joints: np.ndarray
    order: tuple[str, ...]

    def coco_robot(self, sensor_height: float = DEFAULT_SENSOR_HEIGHT) -> np.ndarray:
        """COCO-17 frames in the robot frame (x forward, y left, z up). Shape (T, 17, 4)."""
        return kinect_camera_to_robot(kinect_to_coco(self.joints, self.order), sensor_height)


def kinect_camera_to_robot(frames: np.ndarray, sensor_height: float = DEFAULT_SENSOR_HEIGHT) -> np.ndarray:
    """Kinect camera frame (x left of the sensor, y up, z away) -> robot frame.

    X = z, Y = x, Z = y + ``sensor_height`` [m] (a proper rotation: both frames are
    right-handed). Shape (..., 17, 4) -> same; confidence and NaNs are kept.
    """
    out = np.array(frames, dtype=np.float64, copy=True)
    out[..., 0] = frames[..., 2]
    out[..., 1] = frames[..., 0]
    out[..., 2] = frames[..., 1] + sensor_height
    return out


def load_utkinect_recording(path: str | os.PathLike[str]) -> Recording:
    """One UTKinect ``joints_sXX_eYY.txt`` file.

    Rows whose frame id repeats keep the first occurrence; times are ``id / 30`` s.
    """
    path = Path(path)
    try:
        raw = np.loadtxt(path, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a UTKinect joints file: {exc}") from None
    if raw.ndim != 2 or raw.shape[1] != 61:
        raise ValueError(f"{path}: expected 61 columns (frame id + 20 x 3 joints), got {raw.shape}")
    ids, first = np.unique(raw[:, 0], return_index=True)
    rows = raw[first]
    joints = rows[:, 1:].reshape(-1, 20, 3)
    return Recording(path.stem.removeprefix("joints_"), ids / UTKINECT_FPS, joints, KINECT_SDK_ORDER)


def load_utkinect_labels(path: str | os.PathLike[str]) -> dict[str, dict[str, tuple[float, float] | None]]:
    """``actionLabel_modified.txt`` -> {recording: {action: (start id, end id) or None}}.

    Ids are video frame ids (divide by 30 for seconds); ``NaN NaN`` ranges become None.
    """
    labels: dict[str, dict[str, tuple[float, float] | None]] = {}
    current: dict[str, tuple[float, float] | None] | None = None
    for line in Path(path).read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        if re.fullmatch(r"s\d+_e\d+", line):
            current = labels.setdefault(line, {})
            continue
        if current is None or ":" not in line:
            raise ValueError(f"{path}: unexpected line {line!r}")
        action, rng = line.split(":", 1)
        parts = rng.split()
        start, end = float(parts[0]), float(parts[1])
        current[action.strip()] = None if np.isnan(start) or np.isnan(end) else (start, end)
    return labels


def utkinect_recordings(root: str | os.PathLike[str] | None = None) -> list[Recording]:
    """Every UTKinect recording under ``<root>/utkinect/joints``, sorted by name."""
    folder = data_root(root) / "utkinect" / "joints"
    return [load_utkinect_recording(p) for p in sorted(folder.glob("joints_s*_e*.txt"))]


UTD_NAME = re.compile(r"a(\d+)_s(\d+)_t(\d+)_skeleton\.mat")


def load_utd_mhad(path: str | os.PathLike[str]) -> Recording:
    """One UTD-MHAD ``aA_sS_tT_skeleton.mat`` file (``d_skel`` (20, 3, T), ~30 fps)."""
    from scipy.io import loadmat  # local: only real-data users pay for scipy.io

    path = Path(path)
    try:
        skel = np.asarray(loadmat(path)["d_skel"], dtype=np.float64)
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a UTD-MHAD skeleton file: {exc}") from None
    if skel.ndim != 3 or skel.shape[:2] != (20, 3):
        raise ValueError(f"{path}: d_skel must be shaped (20, 3, T), got {skel.shape}")
    joints = np.transpose(skel, (2, 0, 1))
    times = np.arange(len(joints)) / UTD_MHAD_FPS
    return Recording(path.name.removesuffix("_skeleton.mat"), times, joints, UTD_MHAD_ORDER)


def utd_mhad_files(
    root: str | os.PathLike[str] | None = None, action: int | None = None
) -> list[tuple[int, int, int, Path]]:
    """(action, subject, trial, path) of UTD-MHAD skeleton files, optionally of one action."""
    folder = data_root(root) / "utd_mhad" / "Skeleton"
    out = []
    for p in sorted(folder.glob("a*_s*_t*_skeleton.mat")):
        m = UTD_NAME.fullmatch(p.name)
        if m is None:
            continue
        a, s, t = (int(g) for g in m.groups())
        if action is None or a == action:
            out.append((a, s, t, p))
    return out
