"""Real people's motion in the gesture training data: UTD-MHAD training subjects s1-s5 only.

Every clip of the training subjects (:data:`models.gesture.real.TRAIN_SUBJECTS`, all 27
actions) becomes training windows: a3 "right hand wave" as ``right_hand_wave``, a23
"walking in place" as ``walking`` and every other action as ``other``, the open-set class
(:data:`agribot.gestures.NON_COMMAND`). The evaluation subjects s6-s8 and all of UTKinect
are never read here.

Each clip is used ``copies`` times, each copy a new random view of the same real motion as
the robot would see it (random stream ``[seed, 8, action, subject, trial, copy]``):

- body scale ×0.72-1.12 about the floor point under the pelvis (children to tall adults);
- tempo ×0.8-1.25 (the clip resampled to 10 Hz at a stretched time base);
- placed 1.3-8 m in front of the robot (half the copies nearer than 4 m) at a bearing inside
  the field of view, facing the robot turned by ±60°;
- seen through the simulated RGB-D camera (:func:`agribot.sim.camera.view_through_camera`):
  a random camera height, pitch and lens and random pixel/depth noise and dropouts, as the
  synthetic clips are (:mod:`models.gesture.synth`).

Windows: 1 s at 10 Hz every ``stride`` samples, labelled only when the whole window lies in
the central 80 % of the clip (the clips start and end at rest); unreadable windows dropped.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from agribot.gestures import IDLE_CLASSES, NON_COMMAND
from agribot.sim.camera import view_through_camera
from agribot.skeleton import Joint
from models.gesture.features import WINDOW_SAMPLES, arms_readable
from models.gesture.real import TRAIN_SUBJECTS, UTD_VOCABULARY, place, resample_to
from models.gesture.synth import HFOV_MARGIN, WindowSet, _camera_and_perception, _WindowParts
from models.realdata import data_root, load_utd_mhad, utd_mhad_files

SCALE_RANGE = (0.72, 1.12)
TEMPO_RANGE = (0.8, 1.25)
NEAR_M, FAR_M = (1.3, 4.0), (4.0, 8.0)
FACING_DEG = 60.0
EDGE = 0.1  # fraction of each clip's duration at either end left unlabelled
SUBJECT_OFFSET = 10_000  # real subject ids in a WindowSet: 10_000 + subject (apart from synthetic ids)


class RealDataMissingError(FileNotFoundError):
    """The UTD-MHAD folder needed for real training windows is absent."""


def utd_label(action: int) -> str:
    """The vocabulary class a UTD-MHAD action trains (``other`` unless a vocabulary class)."""
    return UTD_VOCABULARY.get(action, NON_COMMAND)


def _finite_joints(frames: np.ndarray) -> np.ndarray:
    """(T, 17, 4) -> (T, 17, 3) with the joints Kinect lacks (eyes, ears) put at the head and any
    joint missing in a frame carried over from the nearest frame that has it."""
    xyz = np.array(frames[..., :3], dtype=np.float64)
    nose = xyz[:, Joint.NOSE]
    for j in (Joint.LEFT_EYE, Joint.RIGHT_EYE, Joint.LEFT_EAR, Joint.RIGHT_EAR):
        xyz[:, j] = nose
    for j in range(xyz.shape[1]):
        ok = np.isfinite(xyz[:, j]).all(-1)
        if ok.all() or not ok.any():
            continue
        idx = np.flatnonzero(ok)
        nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(xyz))), 0, len(idx) - 1)]
        xyz[~ok, j] = xyz[nearest[~ok], j]
    return xyz


def augmented_view(times: np.ndarray, frames: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One random robot's-eye view (module docstring) of a real clip: ``times`` (N,) [s],
    ``frames`` (N, 17, 4) robot frame (:meth:`models.realdata.Recording.coco_robot`) ->
    perceived (T, 17, 4) at 10 Hz."""
    tempo = float(rng.uniform(*TEMPO_RANGE))
    _, grid = resample_to(np.asarray(times) / tempo, frames)
    xyz = _finite_joints(grid)
    if not np.isfinite(xyz).all():
        return np.empty((0, 17, 4))
    ankles = xyz[:, [Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE], 2]
    floor = float(np.min(ankles)) - 0.08  # ankle joints sit about 8 cm above the floor
    pelvis = 0.5 * (xyz[:, Joint.LEFT_HIP] + xyz[:, Joint.RIGHT_HIP])
    origin = np.array([*np.median(pelvis[:, :2], axis=0), floor])
    xyz = (xyz - origin) * float(rng.uniform(*SCALE_RANGE))
    xyz[..., :2] += origin[:2]
    dist = float(rng.uniform(*NEAR_M) if rng.random() < 0.5 else rng.uniform(*FAR_M))
    camera, perception = _camera_and_perception(rng)
    placed = np.concatenate([xyz, np.ones((*xyz.shape[:2], 1))], axis=-1)
    placed = place(placed, dist, float(rng.uniform(-FACING_DEG, FACING_DEG)))[..., :3]
    bearing = float(rng.uniform(-1.0, 1.0)) * math.atan(camera.cx / camera.fx) * HFOV_MARGIN
    c, s = math.cos(bearing), math.sin(bearing)
    rotated = placed.copy()
    rotated[..., 0] = c * placed[..., 0] - s * placed[..., 1]
    rotated[..., 1] = s * placed[..., 0] + c * placed[..., 1]
    return view_through_camera(rotated, camera, perception, rng, None)


def real_windows(classes: Sequence[str], seed: int, copies: int = 4, stride: int = 2,
                 root: str | os.PathLike[str] | None = None,
                 subjects: Sequence[int] = TRAIN_SUBJECTS, command_factor: int = 1) -> WindowSet:  # fmt: skip
    """Training windows from the real UTD-MHAD clips of ``subjects`` (module docstring).

    A clip of a command class (the real right-hand waves: 20 clips against 500 of other motion)
    gets ``copies * command_factor`` views.

    Raises :class:`RealDataMissingError` when the folder is absent. ``subjects`` must be
    training subjects (a :class:`ValueError` otherwise: s6-s8 are for evaluation only).
    Subject ids in the result are ``SUBJECT_OFFSET + subject``.
    """
    bad = sorted(set(subjects) - set(TRAIN_SUBJECTS))
    if bad:
        raise ValueError(f"UTD-MHAD subjects {bad} are evaluation-only; train on {TRAIN_SUBJECTS}")
    folder = data_root(root) / "utd_mhad" / "Skeleton"
    if not folder.is_dir():
        raise RealDataMissingError(f"{folder}: UTD-MHAD skeletons not found (set --data or AGRIBOT_DATA, "
                                   f"or train without real data: --real-copies 0)")  # fmt: skip
    index = {c: i for i, c in enumerate(classes)}
    parts = _WindowParts()
    T = WINDOW_SAMPLES
    for a, s, t, path in utd_mhad_files(root):
        label = utd_label(a)
        if s not in subjects or label not in index:
            continue
        rec = load_utd_mhad(path)
        frames = rec.coco_robot()
        for k in range(copies * (command_factor if label not in IDLE_CLASSES else 1)):
            view = augmented_view(rec.times, frames, np.random.default_rng([seed, 8, a, s, t, k]))
            n = len(view)
            lo, hi = math.ceil(EDGE * n), math.floor((1.0 - EDGE) * n)
            starts = np.arange(lo, hi - T + 1, stride)
            if not len(starts):
                continue
            windows = np.stack([view[i:i + T] for i in starts])
            windows = windows[arms_readable(windows)]
            if len(windows):
                parts.add(windows, np.full(len(windows), index[label]), SUBJECT_OFFSET + s)
    if not parts.feats:
        raise RealDataMissingError(f"{folder}: no UTD-MHAD clip of subjects {tuple(subjects)} found")
    f, y, sid, d, _ = parts.arrays()
    return WindowSet(f, y, sid, d, tuple(classes))

