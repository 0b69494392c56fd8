"""What the activity recogniser says on real people (``agribot eval activity --real``).

Streams real Kinect v1 recordings (UTKinect-Action3D pickUp / carry / walk segments; UTD-MHAD
a21 pick up and throw, a26 forward lunge, a27 squat) through the streaming recogniser and
tallies its labels per action. There is no harvesting in these recordings, so there is no
accuracy to compute: the table shows how the synthetic-trained model reads the closest
real motions (bending to lift, squatting, carrying). Subjects face the sensor, i.e. the
robot, as a worker does while loading.
Data: Xia et al. CVPR-W 2012; Chen et al. ICIP 2015 (see shared/data/README.md).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from agribot.core.skeleton import Joint
from agribot.core.vocabulary import NEAR_ACTIVITIES
from agribot.recognisers.activity import NeuralActivityRecogniser
from models.realdata import (
    Recording,
    data_root,
    load_utkinect_labels,
    utd_mhad_files,
    utkinect_recordings,
)

UTKINECT_ACTIONS = ("pickUp", "carry", "walk")
UTD_ACTIONS = {21: "a21 pick up and throw", 26: "a26 forward lunge", 27: "a27 squat"}
ANKLE_HEIGHT = 0.07  # [m] ankle joint above the floor, to place the unknown floor


def robot_frames(rec: Recording) -> np.ndarray:
    """COCO-17 robot-frame frames with the floor put under the recording's lowest ankles.

    The Kinect's height is not recorded; z = 0 is set 7 cm below the 5th percentile of the
    ankle heights. Shape: (T, 17, 4).
    """
    frames = rec.coco_robot(sensor_height=0.0)
    ankles = frames[:, [Joint.LEFT_ANKLE, Joint.RIGHT_ANKLE], 2]
    floor = float(np.nanpercentile(ankles, 5)) - ANKLE_HEIGHT
    frames[..., 2] -= floor
    return frames


def stream_labels(rec: NeuralActivityRecogniser, times: np.ndarray, frames: np.ndarray) -> list[str]:
    """Labels of the streaming recogniser at every frame (None -> "none")."""
    rec.forget(0)
    out = []
    for t, f in zip(times, frames, strict=True):
        e = rec.update(0, float(t), f)
        out.append("none" if e is None else e.label)
    rec.forget(0)
    return out


def predict_real(weights: Path, data: Path | None, console: Console) -> list[dict]:
    """Label shares per real action; raises FileNotFoundError when the data folder is absent."""
    root = data_root(data)
    if not root.is_dir():
        raise FileNotFoundError(f"real data folder {root} not found (pass --data PATH)")
    rec = NeuralActivityRecogniser.from_file(weights)
    tallies: dict[str, Counter[str]] = {}
    clips: Counter[str] = Counter()
    label_file = root / "utkinect" / "joints" / "actionLabel_modified.txt"
    if label_file.is_file():
        ranges = load_utkinect_labels(label_file)
        for r in utkinect_recordings(root):
            labels = stream_labels(rec, r.times, robot_frames(r))
            ids = np.round(r.times * 30.0)
            for action in UTKINECT_ACTIONS:
                span = ranges.get(r.name, {}).get(action)
                if span is None:
                    continue
                inside = (ids >= span[0]) & (ids <= span[1])
                key = f"UTKinect {action}"
                tallies.setdefault(key, Counter()).update(np.array(labels)[inside].tolist())
                clips[key] += 1
    from models.realdata import load_utd_mhad

    for action, title in UTD_ACTIONS.items():
        for _, _, _, path in utd_mhad_files(root, action):
            r = load_utd_mhad(path)
            labels = stream_labels(rec, r.times, robot_frames(r))
            key = f"UTD-MHAD {title}"
            tallies.setdefault(key, Counter()).update(labels)
            clips[key] += 1
    rows = []
    for key, tally in tallies.items():
        tally.pop("none", None)
        n = sum(tally.values())
        shares = {k: v / n for k, v in tally.most_common()}
        near = sum(v for k, v in shares.items() if k in NEAR_ACTIVITIES)
        rows.append({"action": key, "clips": clips[key], "frames": n, "near_share": near,
                     "label_shares": shares})  # fmt: skip
    table = Table(title=f"Activity recogniser on real people ({weights.name})")
    for col in ("Real action", "Clips", "Frames", "Predicted labels (share)", "Near (%)"):
        table.add_column(col)
    for r in rows:
        top = ", ".join(f"{k} {100 * v:.0f}%" for k, v in list(r["label_shares"].items())[:3])
        table.add_row(r["action"], str(r["clips"]), str(r["frames"]), top,
                      f"{100 * r['near_share']:.0f}")  # fmt: skip
    console.print(table)
    return rows
