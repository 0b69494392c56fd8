"""A real benchmark in place of seed 000's NTU RGB+D Table II: UTD-MHAD, 27 actions.

Standard cross-subject protocol (Chen et al. ICIP 2015): subjects 1, 3, 5, 7 train,
2, 4, 6, 8 test. Each clip is mapped Kinect-20 -> COCO-17 (robot frame, floor under the
ankles), resampled to ``CLIP_FRAMES`` frames over its whole length and normalised like the
harvest recogniser's input. The same ST-GCN (small, for 2 shared CPU cores) is trained from
scratch for every partition strategy with light augmentation (rotation about the vertical,
scale, temporal crop); top-1 accuracy on the test subjects is reported per strategy.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from rich.console import Console
from rich.table import Table
from torch import nn

from models.activity.features import normalise_windows
from models.activity.graph import PARTITION_TITLES
from models.activity.real import robot_frames
from models.activity.stgcn import STGCN, STGCNConfig
from models.realdata import data_root, load_utd_mhad, utd_mhad_files

CLIP_FRAMES = 32
NUM_ACTIONS = 27
TRAIN_SUBJECTS = (1, 3, 5, 7)
CHANNELS = (32, 32, 64, 64)
STRIDES = (1, 2, 1, 2)


def resample(frames: np.ndarray, n: int, start: float = 0.0, end: float = 1.0) -> np.ndarray:
    """Nearest-frame resampling of the fraction [start, end] of a clip to ``n`` frames."""
    t = len(frames)
    idx = np.round(np.linspace(start * (t - 1), end * (t - 1), n)).astype(int)
    return frames[idx]


def load_split(root: Path) -> tuple[list[np.ndarray], np.ndarray, list[np.ndarray], np.ndarray]:
    """(train clips, train labels, test clips, test labels); clips (T, 17, 4) robot frame."""
    xs: dict[bool, list[np.ndarray]] = {True: [], False: []}
    ys: dict[bool, list[int]] = {True: [], False: []}
    for action, subject, _, path in utd_mhad_files(root):
        train = subject in TRAIN_SUBJECTS
        xs[train].append(robot_frames(load_utd_mhad(path)))
        ys[train].append(action - 1)
    return xs[True], np.array(ys[True]), xs[False], np.array(ys[False])


def augment(clip: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random temporal crop, rotation about z (+-20 deg) and scale (0.9-1.1)."""
    a = rng.uniform(0.0, 0.15)
    b = 1.0 - rng.uniform(0.0, 0.15)
    out = resample(clip, CLIP_FRAMES, a, b).copy()
    th = rng.uniform(-0.35, 0.35)
    c, s = np.cos(th), np.sin(th)
    x, y = out[..., 0].copy(), out[..., 1].copy()
    out[..., 0], out[..., 1] = c * x - s * y, s * x + c * y
    out[..., :3] *= rng.uniform(0.9, 1.1)
    return out


def train_and_test(partition: str, data: tuple, epochs: int, seed: int = 0) -> tuple[float, float]:
    """Train on the train subjects, return (top-1 accuracy on the test subjects, seconds)."""
    train_x, train_y, test_x, test_y = data
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    config = STGCNConfig(
        partition=partition, num_classes=NUM_ACTIONS, channels=CHANNELS, strides=STRIDES,
        temporal_kernel=5, window=CLIP_FRAMES, dropout=0.2,
    )  # fmt: skip
    model = STGCN(config)
    batch = 32
    steps = epochs * int(np.ceil(len(train_y) / batch))
    opt = torch.optim.Adam(model.parameters(), lr=3e-3, weight_decay=5e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=3e-3, total_steps=steps)
    loss_fn = nn.CrossEntropyLoss(label_smoothing=0.1)
    t0 = time.perf_counter()
    for _ in range(epochs):
        model.train()
        order = rng.permutation(len(train_y))
        for i in range(0, len(order), batch):
            rows = order[i : i + batch]
            x = torch.from_numpy(normalise_windows(np.stack([augment(train_x[r], rng) for r in rows])))
            loss = loss_fn(model(x), torch.from_numpy(train_y[rows]))
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
    model.eval()
    with torch.no_grad():
        x = torch.from_numpy(normalise_windows(np.stack([resample(c, CLIP_FRAMES) for c in test_x])))
        pred = model(x).argmax(1).numpy()
    return float((pred == test_y).mean()), time.perf_counter() - t0


def table_ii(data: Path | None, epochs: int, console: Console) -> list[dict]:
    """Train/test every partition strategy; print top-1 accuracy in Table II's shape."""
    root = data_root(data)
    if not (root / "utd_mhad" / "Skeleton").is_dir():
        raise FileNotFoundError(f"UTD-MHAD skeletons not found under {root} (pass --data PATH)")
    split = load_split(root)
    console.print(f"UTD-MHAD: {len(split[1])} train clips (subjects 1,3,5,7), {len(split[3])} "
                  f"test clips (2,4,6,8); {CLIP_FRAMES} frames/clip, channels {list(CHANNELS)}, "
                  f"{epochs} epochs, CPU threads {torch.get_num_threads()}")  # fmt: skip
    rows = []
    for name, title in PARTITION_TITLES.items():
        acc, secs = train_and_test(name, split, epochs)
        rows.append({"partition": name, "x_sub_top1": acc, "train_seconds": round(secs, 1)})
        console.print(f"  {title}: {100 * acc:.1f} % ({secs:.0f} s)")
    table = Table(title="Table II shape: UTD-MHAD 27 actions, cross-subject top-1 (X-View: n/a)")
    for col in ("Partitioning strategy", "X-Sub (%)", "Train time (s)"):
        table.add_column(col)
    for r in rows:
        table.add_row(PARTITION_TITLES[r["partition"]], f"{100 * r['x_sub_top1']:.1f}",
                      f"{r['train_seconds']:.0f}")  # fmt: skip
    console.print(table)
    return rows
