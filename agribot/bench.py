"""``agribot bench``: per-stage tick latency and real-time factor, beside the seed figures.

Prints a table and, with ``--json PATH``, writes the same figures. Benchmarks of the neural
models come from each model package's ``bench.measure()`` when it is installed.
"""

from __future__ import annotations

import argparse
import importlib
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from agribot.report.output import write_json

MISSIONS_DIR = Path(__file__).resolve().parents[1] / "missions"
BENCH_MISSION = "integrated_harvest"
MODEL_BENCHES = ("models.gesture.bench", "models.activity.bench", "models.tracking.bench")


def _stage_rows(runner: Any) -> list[dict[str, Any]]:
    rows = []
    times = runner.times
    for stage in ("sim", "perception", "recognisers", "tree", "control"):
        ms = np.array([getattr(t, stage) for t in times]) * 1e3
        rows.append({"stage": f"tick: {stage}", "p50_ms": float(np.percentile(ms, 50)),
                     "p99_ms": float(np.percentile(ms, 99))})  # fmt: skip
    total = np.array([sum(vars(t).values()) for t in times]) * 1e3
    rows.append({"stage": "tick: whole (oracle recognisers)", "p50_ms": float(np.percentile(total, 50)),
                 "p99_ms": float(np.percentile(total, 99)), "seed_ms": 95.8})  # fmt: skip
    return rows


def _with_recognisers(mission: Any, family: str) -> Any:
    rec = mission.recognisers
    update = {k: getattr(rec, k).model_copy(update={"family": family}) for k in ("gesture", "activity")}
    return mission.model_copy(update={"recognisers": rec.model_copy(update=update)})


def measure_mission(name: str = BENCH_MISSION, duration: float | None = None) -> tuple[list[dict], dict]:
    """Time a shipped mission with oracle and with neural recognisers.

    Returns per-stage rows of the oracle run and a summary of both real-time factors
    (wall clock, one process; the profiled run is separate so its timers cost nothing).
    """
    from agribot.mission import load_mission
    from agribot.runtime import MissionRunner

    mission = load_mission(MISSIONS_DIR / f"{name}.yaml")
    if duration is not None:
        mission = mission.model_copy(update={"duration": duration})
    summary: dict[str, Any] = {"mission": name, "sim_seconds": mission.duration}
    rows: list[dict[str, Any]] = []
    for family, target in (("oracle", 200.0), ("neural", 20.0)):
        m = _with_recognisers(mission, family)
        profiled = MissionRunner(m, profile=True)
        profiled.run()
        for r in _stage_rows(profiled):
            if family == "oracle":
                rows.append(r)
            elif r["stage"] == "tick: recognisers":
                rows.append({**r, "stage": "tick: recognisers (neural)"})
            elif r["stage"].startswith("tick: whole"):
                rows.append({**r, "stage": "tick: whole (neural recognisers)"})
        plain = MissionRunner(m)
        t0 = time.perf_counter()
        plain.run()
        summary[f"real_time_factor_{family}"] = m.duration / (time.perf_counter() - t0)
        summary[f"target_real_time_factor_{family}"] = target
    return rows, summary


def bench_main(args: argparse.Namespace) -> int:
    console = Console()
    rows, summary = measure_mission(duration=60.0 if args.quick else None)
    for mod in MODEL_BENCHES:
        try:
            rows.extend(importlib.import_module(mod).measure())
        except ModuleNotFoundError:
            continue
        except Exception as exc:  # a model without shipped weights: say so, keep going
            console.print(f"[yellow]skipped {mod}:[/] {exc}")
    table = Table(title="agribot bench (this machine, one process)")
    for col in ("stage", "p50 [ms]", "p99 [ms]", "target [ms]", "seed [ms]"):
        table.add_column(col, justify="left" if col == "stage" else "right")
    for r in rows:
        def f(key: str, row: dict[str, Any] = r) -> str:
            v = row.get(key)
            return f"{v:.3f}" if isinstance(v, (int, float)) else "-"

        table.add_row(r["stage"], f("p50_ms"), f("p99_ms"), f("target_ms"), f("seed_ms"))
    console.print(table)
    for family in ("oracle", "neural"):
        console.print(f"real-time factor, {summary['mission']} with {family} recognisers: "
                      f"{summary[f'real_time_factor_{family}']:.0f}x "
                      f"(target >= {summary[f'target_real_time_factor_{family}']:.0f}x)")  # fmt: skip
    if args.json:
        write_json(Path(args.json), {"stages": rows, "summary": summary})
    return 0
