"""What a replay writes: events.jsonl, metrics.json, report.png (all atomically).

metrics.json: the source, frames read and processed, wall time and frames per second,
time per mode, mode changes, commands accepted/ignored, per-stage p50/p99 [ms], how depth
was had, and the mission's mode expectations checked on the recording.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from agribot.core.vocabulary import MODE_NAMES, mode_colours
from agribot.mission import Mission
from agribot.output import write_figure, write_json, write_jsonl
from agribot.replay.runner import STAGES, ReplayLog

MODES = MODE_NAMES  # every registered mode (a live view of the vocabulary)


def check_modes(mission: Mission, log: ReplayLog) -> list[dict[str, Any]]:
    """Each ``{mode: M, at: T}`` expectation against the mode at the last tick at or before T."""
    out = []
    t = np.asarray(log.t)
    for exp in mission.expect:
        i = int(np.searchsorted(t, exp.at + 1e-9, side="right")) - 1  # type: ignore[union-attr]
        got = log.mode[i] if i >= 0 else None
        out.append({"name": f"mode {exp.mode} at {exp.at:g} s", "passed": got == exp.mode,  # type: ignore[union-attr]
                    "detail": f"mode was {got}"})  # fmt: skip
    return out


def metrics(mission: Mission, log: ReplayLog, source: str, backend: str) -> dict[str, Any]:
    """The figures of ``metrics.json`` (see the module docstring)."""
    n = len(log.t)
    dt = np.diff(log.t, append=log.t[-1] + mission.tick) if n else np.array([])
    per_mode = Counter()
    for m, d in zip(log.mode, dt, strict=True):
        per_mode[m] += float(d)
    ev = log.events
    stages = {}
    for s in STAGES:
        ms = np.asarray(log.times[s]) * 1e3
        if ms.size:
            stages[s] = {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)),
                         "mean_ms": float(ms.mean())}  # fmt: skip
    depth = Counter(p["depth"] for e in ev if e["type"] == "tick" for p in e["people"])
    return {
        "mission": mission.name, "source": source, "pose_backend": backend,
        "frames_read": log.frames_read, "frames_processed": n, "tick_s": mission.tick,
        "recording_s": float(log.t[-1]) if n else 0.0, "wall_s": log.wall_s,
        "fps": n / log.wall_s if log.wall_s > 0 else None,
        "time_in_mode_s": {m: round(per_mode[m], 3) for m in MODES if per_mode[m] > 0},
        "mode_changes": sum(e["type"] == "mode_change" for e in ev),
        "commands_accepted": [{k: e[k] for k in ("t", "track", "gesture", "command")}
                              for e in ev if e["type"] == "command_accepted"],
        "commands_ignored": sum(e["type"] == "command_ignored" for e in ev),
        "people_detections_by_depth": dict(depth),
        "depth_estimated": any(k not in ("measured",) for k in depth),
        "max_speed_command_m_s": float(np.max(np.abs(log.v))) if n else 0.0,
        "stages": stages,
        "expectations": check_modes(mission, log),
    }  # fmt: skip


def track_distances(log: ReplayLog) -> dict[int, tuple[list[float], list[float]]]:
    """Per track id, the tick times [s] and distances [m] at which it was seen (from the tick events)."""
    out: dict[int, tuple[list[float], list[float]]] = {}
    for e in log.events:
        if e["type"] != "tick":
            continue
        for p in e["people"]:
            if p["track"] is not None and p["distance_m"] is not None:
                tt, dd = out.setdefault(p["track"], ([], []))
                tt.append(e["t"])
                dd.append(p["distance_m"])
    return out


def render(log: ReplayLog, path: Path, title: str) -> None:
    """report.png: mode timeline; distance to everyone tracked (grey) and to the locked worker
    (estimated depth: dashed); the v and ω the robot would have been sent."""
    t = np.asarray(log.t)
    fig, (ax_m, ax_d, ax_v) = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True,
                                           gridspec_kw={"height_ratios": [1, 2, 2]})  # fmt: skip
    colours = mode_colours()  # each mode's registered colour, as in the simulator's report
    ends = np.append(t[1:], t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.1))
    for mode in MODES:
        spans = [(a, b - a) for a, b, m in zip(t, ends, log.mode, strict=True) if m == mode]
        if spans:
            ax_m.broken_barh(spans, (0, 1), color=colours[mode], label=mode)
    ax_m.set_yticks([])
    ax_m.legend(loc="upper right", ncol=4, fontsize=8)
    ax_m.set_title(title)
    for k, (tt, dd) in enumerate(track_distances(log).values()):
        ax_d.plot(tt, dd, ".", ms=3, color="0.6", label=None if k else "everyone tracked")
    d = np.asarray(log.distance)
    est = np.asarray(log.estimated, bool)
    ax_d.plot(t, np.where(~est, d, np.nan), "-", color="tab:blue", label="locked worker, measured depth")
    ax_d.plot(t, np.where(est, d, np.nan), "--", color="tab:orange", label="locked worker, estimated (no depth)")
    ax_d.set_ylabel("distance [m]")
    ax_d.legend(loc="upper right", fontsize=8)
    ax_d.grid(alpha=0.3)
    ax_v.plot(t, log.v, label="v [m/s]")
    ax_v.plot(t, log.w, label="ω [rad/s]")
    ax_v.set_ylabel("command sent")
    ax_v.set_xlabel("recording time [s]")
    ax_v.legend(loc="upper right", fontsize=8)
    ax_v.grid(alpha=0.3)
    fig.tight_layout()
    write_figure(fig, Path(path), dpi=100)


def write_outputs(out: Path, mission: Mission, log: ReplayLog, source: str, backend: str,
                  report: bool = True, extra: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """Write events.jsonl, metrics.json (with ``extra`` figures) and, unless ``report`` is
    False, report.png; return the metrics."""
    figures = metrics(mission, log, source, backend) | (extra or {})
    write_jsonl(out / "events.jsonl", log.events)
    write_json(out / "metrics.json", figures)
    if report and log.t:
        render(log, out / "report.png", f"{mission.name}: {source} ({backend})")
    return figures
