"""``agribot navbench``: the navigation targets of issue 5, measured.

Three parts, one rich table (``--json PATH`` writes the same figures):

1. **Global plan time** on a 100 m x 100 m orchard at 0.2 m (500 x 500 cells; 21 rows of
   80 m, 4 m apart), start/goal pairs that cross rows: p50/p99/max [ms] of process CPU
   time against 100 ms. The planner is single-threaded (scikit-image's Cython MCP, numpy),
   so CPU time is one core's time; wall time is shown too (it includes waiting for a
   shared CPU).
2. **Navigation missions x seeds** (``missions/*`` that navigate) under each GNSS
   configuration: ``rtk`` (the missions' own), ``standard`` (metre-level GPS,
   navigation.gnss.GNSS_PRESETS) and ``rtk_dropout`` (RTK with outages, 0.05/s, mean 3 s).
   Per configuration: arrival error (true robot centre -> destination at arrival; mean,
   p95, max) against 0.3 m (RTK) / 2 m (standard); collisions (must be 0); smallest
   clearance to obstacles while navigating against the envelope's ``obstacle_margin``; the
   smallest gap to people against ``min_gap``; driven/shortest path length;
   runs that expected to reach their site but never did; failed expectations.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from agribot.mission import Mission, Row, World, load_mission
from agribot.output import write_json

MISSIONS_DIR = Path(__file__).resolve().parents[2] / "missions"
NAV_MISSIONS = ("orchard_navigate", "unreachable_site", "navigate_and_return", "navigate_crossing_worker",
                "navigate_blocked_alley", "gps_navigate")  # fmt: skip
PLAN_TARGET_MS = 100.0
ARRIVAL_TARGET_M = {"rtk": 0.3, "rtk_dropout": 0.3, "standard": 2.0}
CONFIGS: dict[str, dict[str, Any]] = {
    "rtk": {},
    "standard": {"gnss": "standard"},
    "rtk_dropout": {"gnss_dropout_rate": 0.05, "gnss_outage": 3.0},
}


def orchard_mission(size: float = 100.0, spacing: float = 4.0, headland: float = 10.0) -> Mission:
    """A ``size`` x ``size`` m orchard: rows along east, ``spacing`` apart, ``headland`` m clear at both ends."""
    ys = np.arange(headland, size - headland + 1e-6, spacing)
    rows = [Row.model_validate({"from": (headland, float(y)), "to": (size - headland, float(y)),
                                "width": 0.8, "height": 1.8}) for y in ys]  # fmt: skip
    return Mission(name="orchard_bench", duration=1.0, world=World(size=(size, size), rows=rows))


def plan_timing(repeats: int = 5) -> dict[str, Any]:
    """Plan time [ms] for row-crossing start/goal pairs on the 100 m orchard at 0.2 m."""
    from agribot.navigation.planner import GridPlanner

    mission = orchard_mission()
    t0 = time.perf_counter()
    planner = GridPlanner.from_mission(mission, resolution=0.2)
    build_ms = (time.perf_counter() - t0) * 1e3
    pairs = [((5.0, 5.0), (95.0, 95.0)), ((50.0, 12.0), (50.0, 88.0)), ((20.0, 12.0), (80.0, 88.0)),
             ((12.0, 48.0), (88.0, 52.0)), ((95.0, 30.0), (30.0, 72.0))]  # fmt: skip
    wall, cpu, ratios = [], [], []
    for start, goal in pairs:
        for _ in range(repeats):
            t, c = time.perf_counter(), time.process_time()
            plan = planner.plan(start, goal)
            wall.append((time.perf_counter() - t) * 1e3)
            cpu.append((time.process_time() - c) * 1e3)
        ratios.append(plan.length / planner.shortest_length(start, goal))
    ms, cpu_ms = np.asarray(wall), np.asarray(cpu)
    return {"grid": list(planner.grid.shape), "build_ms": build_ms, "p50_ms": float(np.percentile(cpu_ms, 50)),
            "p99_ms": float(np.percentile(cpu_ms, 99)), "max_ms": float(cpu_ms.max()),
            "wall_p50_ms": float(np.percentile(ms, 50)), "wall_max_ms": float(ms.max()), "target_ms": PLAN_TARGET_MS,
            "planned_over_shortest_max": float(max(ratios))}  # fmt: skip


def _expects_arrival(mission: Mission) -> bool:
    from agribot.mission import ExpectReached

    return any(isinstance(e, ExpectReached) for e in mission.expect)


def run_navigation(mission: Mission) -> dict[str, Any]:
    """Run one mission; its navigation legs, collisions and failed expectations."""
    from agribot.report.expectations import check_all
    from agribot.report.navigation import navigation_legs
    from agribot.runtime import MissionRunner

    rec = MissionRunner(mission).run()
    return {"legs": navigation_legs(rec), "collisions": sum(e["type"] == "collision" for e in rec.events),
            "failed": [c.name for c in check_all(rec) if not c.passed]}  # fmt: skip


def mission_sweep(config: str, seeds: int, missions: tuple[str, ...] = NAV_MISSIONS) -> dict[str, Any]:
    """Every navigation mission x ``seeds`` seeds (1..seeds) under GNSS configuration ``config``."""
    errors, ratios, clear, gaps = [], [], [], []
    collisions, unexpected, failed, runs = 0, 0, [], 0
    margin = gap_limit = math.nan
    for name in missions:
        base = load_mission(MISSIONS_DIR / f"{name}.yaml")
        nav = base.navigation.model_copy(update=CONFIGS[config])
        margin, gap_limit = base.safety.obstacle_margin, base.safety.min_gap
        for seed in range(1, seeds + 1):
            m = base.model_copy(update={"seed": seed, "navigation": nav})
            out = run_navigation(m)
            runs += 1
            collisions += out["collisions"]
            failed += [f"{name}/{seed}: {f}" for f in out["failed"]]
            if _expects_arrival(m) and not any(leg["outcome"] == "arrived" for leg in out["legs"]):
                unexpected += 1  # the mission expected to reach its site, and never did
            for leg in out["legs"]:
                if leg["arrival_error_m"] is not None:
                    errors.append(leg["arrival_error_m"])
                if leg["path_ratio"] is not None and leg["outcome"] == "arrived":
                    ratios.append(leg["path_ratio"])
                if leg["min_clearance_m"] is not None:
                    clear.append(leg["min_clearance_m"])
                if leg["min_gap_m"] is not None:
                    gaps.append(leg["min_gap_m"])
    e = np.asarray(errors) if errors else np.full(1, np.nan)
    return {
        "config": config, "runs": runs, "legs_arrived": len(errors),
        "arrival_mean_m": float(np.mean(e)), "arrival_p95_m": float(np.percentile(e, 95)),
        "arrival_max_m": float(np.max(e)), "arrival_target_m": ARRIVAL_TARGET_M[config],
        "collisions": collisions, "min_clearance_m": float(min(clear)) if clear else None,
        "clearance_target_m": margin, "min_gap_m": float(min(gaps)) if gaps else None, "gap_target_m": gap_limit,
        "path_ratio_max": float(max(ratios)) if ratios else None,
        "path_ratio_mean": float(np.mean(ratios)) if ratios else None,
        "never_arrived": unexpected, "failed_expectations": failed,
    }  # fmt: skip


def _table(plan: dict[str, Any], sweeps: list[dict[str, Any]], console: Console) -> None:
    t = Table(title="agribot navbench (issue 5 targets)")
    for col in ("figure", "value", "target", "ok"):
        t.add_column(col, justify="left" if col == "figure" else "right")

    def row(name: str, value: str, target: str, ok: bool | None) -> None:
        t.add_row(name, value, target, "" if ok is None else ("✔" if ok else "✘"))

    row(f"plan CPU time, 100 m orchard {plan['grid'][0]}x{plan['grid'][1]} cells (p50 / p99 / max)",
        f"{plan['p50_ms']:.0f} / {plan['p99_ms']:.0f} / {plan['max_ms']:.0f} ms", f"<= {PLAN_TARGET_MS:.0f} ms",
        plan["max_ms"] <= PLAN_TARGET_MS)  # fmt: skip
    row("plan wall time (p50 / max; includes waiting for a shared CPU)",
        f"{plan['wall_p50_ms']:.0f} / {plan['wall_max_ms']:.0f} ms", "", None)  # fmt: skip
    row("map build (rasterise + distance transform)", f"{plan['build_ms']:.0f} ms", "", None)
    row("planned / shortest path length (worst pair)", f"{plan['planned_over_shortest_max']:.3f}", "", None)
    for s in sweeps:
        c = s["config"]
        row(f"{c}: arrival error mean / p95 / max ({s['legs_arrived']} legs, {s['runs']} runs)",
            f"{s['arrival_mean_m']:.2f} / {s['arrival_p95_m']:.2f} / {s['arrival_max_m']:.2f} m",
            f"<= {s['arrival_target_m']:g} m", s["arrival_max_m"] <= s["arrival_target_m"])  # fmt: skip
        row(f"{c}: collisions", str(s["collisions"]), "0", s["collisions"] == 0)
        if s["min_clearance_m"] is not None:
            row(f"{c}: min clearance to obstacles while navigating", f"{s['min_clearance_m']:.2f} m",
                f">= {s['clearance_target_m']:g} m", s["min_clearance_m"] >= s["clearance_target_m"])  # fmt: skip
        if s["min_gap_m"] is not None:
            row(f"{c}: min gap to people while navigating", f"{s['min_gap_m']:.2f} m",
                f">= {s['gap_target_m']:g} m", s["min_gap_m"] >= s["gap_target_m"])  # fmt: skip
        if s["path_ratio_max"] is not None:
            row(f"{c}: driven / shortest path (mean / max)",
                f"{s['path_ratio_mean']:.3f} / {s['path_ratio_max']:.3f}", "", None)  # fmt: skip
        strict = c != "standard"  # metre-level GPS: alleys refused (planner keep-out), 0.4 m checks cannot hold
        row(f"{c}: runs that expected to arrive and never did", str(s["never_arrived"]),
            "0" if strict else "(info)", s["never_arrived"] == 0 if strict else None)  # fmt: skip
        row(f"{c}: failed mission expectations", str(len(s["failed_expectations"])), "0" if strict else "(info)",
            not s["failed_expectations"] if strict else None)  # fmt: skip
    console.print(t)
    for s in sweeps:
        for f in s["failed_expectations"][:10]:
            console.print(f"  {s['config']}: {f}", highlight=False, markup=False)


def main(argv: list[str] | None = None) -> int:
    """CLI: ``agribot navbench [--seeds 20] [--configs rtk,standard,rtk_dropout] [--json P]``."""
    p = argparse.ArgumentParser(prog="agribot navbench", description="navigation targets of issue 5")
    p.add_argument("--seeds", type=int, default=20, help="seeds per mission (1..N)")
    p.add_argument("--configs", default="rtk,standard,rtk_dropout", help=f"comma list of {', '.join(CONFIGS)}")
    p.add_argument("--missions", default=",".join(NAV_MISSIONS), help="comma list of mission names")
    p.add_argument("--plan-only", action="store_true", help="only the plan-time benchmark")
    p.add_argument("--json", help="write the figures to this JSON file")
    args = p.parse_args(argv)
    console = Console()
    plan = plan_timing()
    sweeps = []
    if not args.plan_only:
        missions = tuple(m for m in args.missions.split(",") if m)
        for config in args.configs.split(","):
            if config not in CONFIGS:
                console.print(f"[red]unknown config {config!r}; known: {', '.join(CONFIGS)}")
                return 2
            sweeps.append(mission_sweep(config, args.seeds, missions))
    _table(plan, sweeps, console)
    if args.json:
        write_json(Path(args.json), {"plan": plan, "sweeps": sweeps})
    ok = plan["max_ms"] <= PLAN_TARGET_MS and all(
        s["collisions"] == 0 and s["arrival_max_m"] <= s["arrival_target_m"] for s in sweeps
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
