"""``agribot soak``: one long simulated mission; memory and tick time, minute by minute.

The worker repeats harvest -> transition -> load cycles with walks and gestures for the
whole run, followed by the robot with the chosen recognisers. Resident memory (VmRSS) and
the tick-time distribution are sampled every simulated minute; the summary compares the
last minute with the first one after warm-up.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from agribot.mission import Mission
from agribot.output import write_json


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def soak_mission(minutes: float, gesture: str, activity: str, seed: int = 0) -> Mission:
    """A furrow mission lasting ``minutes`` of simulated time with a never-ending work loop."""
    cycle: list[dict[str, Any]] = []
    for posture, side in (("semi_squat", "left"), ("crouch", "right"), ("standing", "left")):
        cycle += [{"harvest": posture, "side": side, "for": 14, "drift": 0.05},
                  {"transition": {}}, {"load": {"for": 5}}]  # fmt: skip
    cycle += [{"turn": 0}, {"walk_to": [0, 3.5], "speed": 0.6}]  # placeholder x set below
    script: list[dict[str, Any]] = [{"at": 1, "gesture": "left_hand_wave"}, {"gesture": "left_hand_come"},
                                    {"turn": 0}]  # fmt: skip
    x, t = 8.0, 10.0
    while t < minutes * 60.0:
        for step in cycle:
            if "walk_to" in step:
                x = 8.0 if x > 30.0 else x + 2.0
                if x == 8.0:  # back to the start of the furrow, then face along it again
                    script += [{"walk_to": [x, 3.5], "speed": 0.8}, {"turn": 0}]
                    t += 30.0
                    continue
                step = {"walk_to": [x, 3.5], "speed": 0.6}
            script.append(step)
        t += 3 * (14 + 0.8 + 5) + 6.0
    return Mission.model_validate({
        "name": "soak", "seed": seed, "duration": minutes * 60.0,
        "world": {"size": [45, 10], "rows": [{"from": [5, 2], "to": [45, 2]}, {"from": [5, 5], "to": [45, 5]}]},
        "robot": {"pose": [5.0, 3.5, 0.0], "camera": {"pitch_deg": 26}},
        "workers": [{"id": "ana", "pose": [7.5, 3.5, 3.14159], "script": script}],
        "recognisers": {"gesture": gesture, "activity": activity},
    })  # fmt: skip


def soak(minutes: float, gesture: str, activity: str, progress: bool = True) -> dict[str, Any]:
    """Run the soak mission; per-minute RSS [MB] and tick time [ms] percentiles."""
    from agribot.runtime import MissionRunner

    mission = soak_mission(minutes, gesture, activity)
    runner = MissionRunner(mission)
    rows: list[dict[str, float]] = []
    per_minute = round(60.0 / mission.tick)
    ticks: list[float] = []
    t_start = time.perf_counter()
    console = Console()
    end = mission.duration - 1e-9
    while runner.sim.t < end:
        t0 = time.perf_counter()
        runner.tick()
        ticks.append(time.perf_counter() - t0)
        if len(ticks) == per_minute:
            ms = np.array(ticks) * 1e3
            rows.append({"minute": len(rows) + 1, "rss_mb": rss_mb(), "p50_ms": float(np.percentile(ms, 50)),
                         "p99_ms": float(np.percentile(ms, 99))})  # fmt: skip
            ticks = []
            if progress:
                console.print(f"  minute {len(rows):3d}: {rows[-1]['rss_mb']:.0f} MB, "
                              f"tick p50 {rows[-1]['p50_ms']:.2f} ms", highlight=False)  # fmt: skip
    wall = time.perf_counter() - t_start
    base = rows[min(1, len(rows) - 1)] if rows else {"rss_mb": float("nan"), "p50_ms": float("nan")}
    last = rows[-1] if rows else base
    return {"minutes": minutes, "gesture": gesture, "activity": activity, "per_minute": rows,
            "rss_growth_pct": 100.0 * (last["rss_mb"] - base["rss_mb"]) / base["rss_mb"],
            "tick_p50_change_pct": 100.0 * (last["p50_ms"] - base["p50_ms"]) / base["p50_ms"],
            "real_time_factor": mission.duration / wall}  # fmt: skip


def main(argv: list[str]) -> int:
    """``agribot soak``: a long mission; prints memory and tick-time drift."""
    ap = argparse.ArgumentParser(prog="agribot soak", description=main.__doc__)
    ap.add_argument("--minutes", type=float, default=60.0, help="simulated minutes")
    ap.add_argument("--gesture", default="neural", choices=("neural", "oracle"))
    ap.add_argument("--activity", default="neural", choices=("neural", "oracle"))
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    res = soak(args.minutes, args.gesture, args.activity)
    table = Table(title=f"soak: {args.minutes:g} simulated minutes, gesture {args.gesture}, "
                        f"activity {args.activity}")  # fmt: skip
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_column("target", justify="right")
    table.add_row("memory growth (after minute 1)", f"{res['rss_growth_pct']:.1f} %", "< 10 %")
    table.add_row("tick p50 change", f"{res['tick_p50_change_pct']:.1f} %", "steady")
    table.add_row("real-time factor", f"{res['real_time_factor']:.0f}x", "")
    Console().print(table)
    if args.json:
        write_json(Path(args.json), res)
    return 0 if res["rss_growth_pct"] < 10.0 else 1
