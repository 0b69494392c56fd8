"""The run report figure (``report.png``): top view, distance vs goal (seed 000 Fig. 8), v and w."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from agribot.core.vocabulary import NEAR_ACTIVITIES, mode_colours
from agribot.output import write_figure
from agribot.report.recorder import Recorder


def _box_corners(b) -> np.ndarray:  # type: ignore[no-untyped-def]
    c, s = np.cos(b.yaw), np.sin(b.yaw)
    hl, hw = b.length / 2, b.width / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    return np.stack([b.cx + c * local[:, 0] - s * local[:, 1], b.cy + s * local[:, 0] + c * local[:, 1]], 1)


def _mode_spans(t: np.ndarray, modes: list[str]) -> list[tuple[float, float, str]]:
    spans, start = [], 0
    for i in range(1, len(modes) + 1):
        if i == len(modes) or modes[i] != modes[start]:
            spans.append((float(t[start]), float(t[min(i, len(t) - 1)]), modes[start]))
            start = i
    return spans


def render_report(rec: Recorder, path: Path) -> None:
    """Draw the three-panel report of a finished run into ``path`` (PNG)."""
    s, m = rec.series, rec.mission
    colours = mode_colours()  # every registered mode's colour (ModeSpec.colour)
    fig = plt.figure(figsize=(13, 9), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1])
    ax_map = fig.add_subplot(grid[:, 0])
    ax_d = fig.add_subplot(grid[0:2, 1])
    ax_v = fig.add_subplot(grid[2, 1], sharex=ax_d)

    for b in rec.sim.boxes:
        colour = "#7cb342" if b.solid else "#c5e1a5"
        ax_map.add_patch(Polygon(_box_corners(b), closed=True, fc=colour, ec="#33691e", alpha=0.7))
    for name, (x, y) in rec.sim.sites.items():
        ax_map.plot(x, y, "k*", ms=14)
        ax_map.annotate(name, (x, y), textcoords="offset points", xytext=(6, 6))
    if rec.nav_start is not None:
        ax_map.plot(*rec.nav_start, "kx", ms=10)
        ax_map.annotate("nav start", rec.nav_start, textcoords="offset points", xytext=(6, -12))
    for wid, pts in s.workers.items():
        arr = np.asarray(pts)
        if len(arr):
            ax_map.plot(arr[:, 0], arr[:, 1], "-", color="#6d4c41", lw=1, alpha=0.8)
            ax_map.annotate(wid, arr[0], textcoords="offset points", xytext=(4, 4), color="#6d4c41")
            ax_map.plot(*arr[0], "o", color="#6d4c41", ms=4)
    for k, (_, mode, plan) in enumerate(getattr(rec, "plans", [])):  # planned paths, dashed
        ax_map.plot(plan[:, 0], plan[:, 1], "--o", color=colours.get(mode, "k"), lw=1.2, ms=2.5,
                    alpha=0.9, label="planned path" if k == 0 else None)  # fmt: skip
    for a, b_, mode in _mode_spans(s.t, s.mode):
        sel = (s.t >= a) & (s.t <= b_)
        ax_map.plot(s.x[sel], s.y[sel], "-", color=colours.get(mode, "k"), lw=2.5)
    for mode, colour in colours.items():
        if mode in s.mode:
            ax_map.plot([], [], color=colour, lw=3, label=mode)
    ax_map.plot(s.x[0], s.y[0], "ks", ms=6)
    ax_map.set_aspect("equal")
    w_, h_ = m.world.size
    ax_map.set_xlim(0, w_)
    ax_map.set_ylim(0, h_)
    ax_map.set_xlabel("east [m]")
    ax_map.set_ylabel("north [m]")
    ax_map.set_title(f"{m.name}: robot track by mode, workers in brown")
    ax_map.legend(loc="upper right", fontsize=8)

    near = np.array([a in NEAR_ACTIVITIES for a in s.activity_seen])
    for a, b_, mode in _mode_spans(s.t, ["near" if n else "far" for n in near]):
        if mode == "near":
            ax_d.axvspan(a, b_, color="#ffcc80", alpha=0.5, lw=0)
    ax_d.axvspan(0, 0, color="#ffcc80", alpha=0.5, label="recognised transition/loading")
    ax_d.plot(s.t, s.distance, color="#1565c0", label="robot-worker distance")
    ax_d.plot(s.t, s.d_goal, "--", color="#e65100", label="distance goal (Eq 15)")
    for a, b_, mode in _mode_spans(s.t, s.mode):
        ax_d.axvspan(a, b_, ymin=0.0, ymax=0.03, color=colours.get(mode, "k"))
    ax_d.set_ylabel("distance [m]")
    ax_d.set_title("following distance vs goal (cf. seed 000 Fig. 8); bottom strip: mode")
    ax_d.legend(loc="upper right", fontsize=8)
    ax_d.grid(alpha=0.3)

    ax_v.plot(s.t, s.v, color="#2e7d32", label="v [m/s]")
    ax_v.plot(s.t, s.w, color="#6a1b9a", label="ω [rad/s]", alpha=0.8)
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("command")
    ax_v.legend(loc="upper right", fontsize=8)
    ax_v.grid(alpha=0.3)
    write_figure(fig, Path(path))  # a unique temporary name: concurrent runs never splice
