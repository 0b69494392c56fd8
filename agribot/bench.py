"""``agribot bench``: the performance budget of issue 8, beside the seed figures and the targets.

Measured in one process, one thread for every network, in this order:

1. the machine's float32 matrix-multiply rate (512 x 512 ``torch.mm``, :mod:`agribot.flops`);
2. per-stage p50/p99 latency of the tick with one and with five people in view, every
   recogniser neural (:mod:`agribot.tickbench`);
3. each model package's ``bench.measure()`` rows (gesture, activity with the reference
   full-window ST-GCN, tracking, pose on real frames), with every network's achieved GFLOP/s;
4. the real-time factor of the standard mission (``integrated_harvest``) with neural and with
   oracle recognisers (unprofiled runs).

Prints the tables and the targets (met or missed) and, with ``--json PATH``, writes every figure.
Timings depend on what else the CPU is doing; rerun on an idle machine before quoting them.
"""

from __future__ import annotations

import argparse
import importlib
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from agribot.output import write_json
from agribot.tickbench import (
    SEED_PREDICTION_MS,
    SEED_TICK_MS,
    TARGET_TICK_P50_MS,
    TARGET_TICK_P99_MS,
    measure_ticks,
)

MISSIONS_DIR = Path(__file__).resolve().parents[1] / "missions"
BENCH_MISSION = "integrated_harvest"
MODEL_BENCHES = ("models.gesture.bench", "models.activity.bench", "models.tracking.bench",
                 "agribot.pose.bench",  # pose + geometry on real frames (a "skipped" row without MediaPipe)
                 "agribot.livebench")  # loopback Zenoh latency; YOLO-pose sizes x threads ("skipped" without a model)
TARGET_RTF = {"neural": 20.0, "oracle": 500.0}
TARGET_ACTIVITY_SPEEDUP = 7.0
SEED_STAGE_MS = {"tracking": SEED_PREDICTION_MS, "stsgcn": SEED_PREDICTION_MS, "activity": 93.4, "robot": SEED_TICK_MS}


def _with_recognisers(mission: Any, family: str) -> Any:
    rec = mission.recognisers
    update = {k: getattr(rec, k).model_copy(update={"family": family}) for k in ("gesture", "activity")}
    return mission.model_copy(update={"recognisers": rec.model_copy(update=update)})


def real_time_factors(name: str = BENCH_MISSION, duration: float | None = None) -> dict[str, Any]:
    """Simulated seconds per wall second of mission ``name`` with neural and with oracle
    recognisers (one unprofiled run each, recogniser loading excluded)."""
    from agribot.mission import load_mission
    from agribot.runtime import MissionRunner

    mission = load_mission(MISSIONS_DIR / f"{name}.yaml")
    if duration is not None:
        mission = mission.model_copy(update={"duration": duration})
    out: dict[str, Any] = {"mission": name, "sim_seconds": mission.duration}
    for family in ("neural", "oracle"):
        runner = MissionRunner(_with_recognisers(mission, family))
        t0 = time.perf_counter()
        runner.run()
        wall = time.perf_counter() - t0
        out[family] = {"wall_s": wall, "real_time_factor": mission.duration / wall, "target": TARGET_RTF[family],
                       "met": mission.duration / wall >= TARGET_RTF[family]}  # fmt: skip
    return out


def network_rows(console: Console) -> list[dict[str, Any]]:
    """Every model package's bench rows plus the gesture LSTM's achieved GFLOP/s."""
    rows: list[dict[str, Any]] = []
    for mod in MODEL_BENCHES:
        try:
            rows.extend(importlib.import_module(mod).measure())
        except ModuleNotFoundError:
            continue
        except Exception as exc:  # a model without usable weights: say so, keep going
            console.print(f"[yellow]skipped {mod}:[/] {type(exc).__name__}: {exc}")
    try:
        rows.append(_gesture_forward())
    except Exception as exc:
        console.print(f"[yellow]skipped gesture LSTM GFLOP/s:[/] {type(exc).__name__}: {exc}")
    return rows


def _gesture_forward(repeats: int = 300) -> dict[str, Any]:
    import torch

    from agribot.export import NETWORKS
    from agribot.flops import lstm_stack_flops
    from agribot.timing import one_torch_thread, percentiles_ms, time_calls

    net, shape = NETWORKS["gesture"]()
    gflop = lstm_stack_flops(net, shape[1]) / 1e9
    x = torch.zeros(shape)
    with one_torch_thread(), torch.inference_mode():
        p50, p99 = percentiles_ms(time_calls(lambda _: net(x), repeats, warmup=20))
    return {"stage": f"gesture LSTM forward (torch eager, {shape[1]} frames, {gflop * 1e3:.2f} MFLOP, 1 core)",
            "p50_ms": p50, "p99_ms": p99, "gflop": gflop, "gflops": gflop / (p50 / 1e3)}  # fmt: skip


def _fmt(v: Any, digits: int = 3) -> str:
    return f"{v:.{digits}f}" if isinstance(v, (int, float)) else "-"


def _tick_table(ticks: dict[int, dict[str, Any]]) -> Table:
    people = sorted(ticks)
    table = Table(title="tick stages, every recogniser neural, 1 thread [ms]: "
                        + ", ".join(f"{n} in view over {ticks[n]['ticks']} ticks" for n in people))  # fmt: skip
    table.add_column("stage")
    for n in people:
        table.add_column(f"{n}p p50", justify="right")
        table.add_column(f"{n}p p99", justify="right")
    table.add_column("target (5p)", justify="right")
    table.add_column("seed", justify="right")
    by_key = {n: {s["key"]: s for s in ticks[n]["stages"]} for n in people}
    for stage in ticks[people[0]]["stages"]:
        k = stage["key"]
        cells = [c for n in people for c in (_fmt(by_key[n][k]["p50_ms"]), _fmt(by_key[n][k]["p99_ms"]))]
        target = f"p50 {TARGET_TICK_P50_MS:g} / p99 {TARGET_TICK_P99_MS:g}" if k == "robot" else "-"
        table.add_row(stage["stage"], *cells, target, _fmt(SEED_STAGE_MS.get(k), 1))
    return table


def _network_table(rows: list[dict[str, Any]], matmul: dict[str, Any]) -> Table:
    table = Table(title=f"networks, 1 thread; matmul reference {matmul['gflops_median']:.1f} GFLOP/s "
                        f"(float32 {matmul['n']}x{matmul['n']} torch.mm, median)")  # fmt: skip
    for col in ("stage", "p50 [ms]", "p99 [ms]", "target [ms]", "seed [ms]", "GFLOP/s", "% of matmul"):
        table.add_column(col, justify="left" if col == "stage" else "right")
    for r in rows:
        g = r.get("gflops")
        share = 100.0 * g / matmul["gflops_median"] if isinstance(g, float) else None
        table.add_row(r["stage"], _fmt(r.get("p50_ms")), _fmt(r.get("p99_ms")), _fmt(r.get("target_ms")),
                      _fmt(r.get("seed_ms"), 1), _fmt(g, 2), _fmt(share, 1))  # fmt: skip
    return table


def targets(ticks: dict[int, dict[str, Any]], rtf: dict[str, Any], rows: list[dict[str, Any]]) -> list[dict]:
    """Each issue-8 target with the measured figure and whether it is met."""
    out = []
    most = max(ticks)
    whole = next(s for s in ticks[most]["stages"] if s["key"] == "robot")
    out.append({"target": f"whole tick p50, {most} people, neural [ms]", "limit": TARGET_TICK_P50_MS,
                "measured": whole["p50_ms"], "met": whole["p50_ms"] <= TARGET_TICK_P50_MS})  # fmt: skip
    out.append({"target": f"whole tick p99, {most} people, neural [ms]", "limit": TARGET_TICK_P99_MS,
                "measured": whole["p99_ms"], "met": whole["p99_ms"] <= TARGET_TICK_P99_MS})  # fmt: skip
    out.append({"target": "times under seed 000's 95.8 ms per frame (p50)", "limit": 9.0,
                "measured": SEED_TICK_MS / whole["p50_ms"], "met": SEED_TICK_MS / whole["p50_ms"] >= 9.0})  # fmt: skip
    for family in ("neural", "oracle"):
        r = rtf[family]
        out.append({"target": f"real-time factor, {rtf['mission']}, {family} recognisers", "limit": r["target"],
                    "measured": r["real_time_factor"], "met": r["met"]})  # fmt: skip
    speed = next((r["speedup"] for r in rows if "speedup" in r), None)
    if speed is not None:
        out.append({"target": "activity update cheaper than the reference ST-GCN [x]",
                    "limit": TARGET_ACTIVITY_SPEEDUP, "measured": speed, "met": speed >= TARGET_ACTIVITY_SPEEDUP})
    return out


def bench_main(args: argparse.Namespace) -> int:
    from agribot.flops import matmul_gflops

    console = Console()
    started = time.perf_counter()
    matmul = matmul_gflops()
    duration = 20.0 if args.quick else 40.0
    ticks = {n: measure_ticks(n, duration) for n in (1, 5)}
    console.print(_tick_table(ticks))
    rows = network_rows(console)
    console.print(_network_table(rows, matmul))
    rtf = real_time_factors(duration=60.0 if args.quick else None)
    checks = targets(ticks, rtf, rows)
    table = Table(title="issue 8 targets (2-core CPU)")
    for col in ("target", "limit", "measured", "met"):
        table.add_column(col, justify="left" if col == "target" else "right")
    for c in checks:
        table.add_row(c["target"], _fmt(c["limit"], 1), _fmt(c["measured"], 1), "✔" if c["met"] else "✘")
    console.print(table)
    from agribot.replay.bench import replay_bench_row  # issue 7: bikes clip end to end; skipped without mediapipe

    replay = replay_bench_row(console)
    console.print(f"matmul reference: {matmul['gflops_median']:.1f} GFLOP/s median, {matmul['gflops_best']:.1f} best; "
                  f"bench took {time.perf_counter() - started:.0f} s (timings are noisy on a shared CPU)")  # fmt: skip
    if args.json:
        write_json(Path(args.json), {"matmul": matmul, "ticks": {str(n): v for n, v in ticks.items()},
                                     "networks": rows, "real_time_factor": rtf, "targets": checks,
                                     "replay": replay})  # fmt: skip
    return 0
