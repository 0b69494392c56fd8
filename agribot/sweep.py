"""``agribot sweep``: Monte Carlo over missions x seeds x noise x occlusion, resumable.

Each trial is one mission run with a seed, a perception-noise scale (pixel, depth and
dropout multiplied together) and an occlusion level (the chance per tick of a camera stall
plus extra joint dropout). Trials run on a local process pool (all cores by default) or,
with ``--ray ADDRESS``, as Ray tasks (optional extra ``agribot[ray]``): ``local`` starts a
local Ray instance with ``--jobs`` CPUs, ``auto`` or an address joins a running cluster (trials
name mission files by path, so every node needs this checkout at the same path). Every
finished trial is appended to ``trials.jsonl`` in the output folder as it arrives, so an
interrupted sweep -- on either backend -- resumes without redoing finished trials. A trial
depends only on its mission, seed, noise and occlusion, and aggregates sort each figure's
values before summing, so the pool and Ray give identical aggregates whatever order trials
finish in. Aggregates carry 95 % confidence intervals (normal approximation: mean +- 1.96 s /
sqrt(n)).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from agribot.output import write_atomic, write_figure, write_json

MISSIONS_DIR = Path(__file__).resolve().parents[1] / "missions"
FIGURES = (
    "follow_rms_m", "min_gap_m", "collisions", "accepted_from_others", "violations",
    "command_latency_s", "harvest_misrecognition", "harvest_following_failure",
    "transition_misrecognition", "transition_following_failure",
)  # fmt: skip


def trial_key(mission: str, seed: int, noise: float, occlusion: float) -> str:
    return f"{mission}|{seed}|{noise:g}|{occlusion:g}"


def run_trial(spec: tuple[str, int, float, float]) -> dict[str, Any]:
    """Run one trial (mission path, seed, noise scale, occlusion level) -> its figures."""
    from agribot.mission import load_mission
    from agribot.report.expectations import check_all, metrics
    from agribot.runtime import MissionRunner

    path, seed, noise, occlusion = spec
    m = load_mission(path)
    p = m.perception
    per = p.model_copy(update={
        "pixel_sigma": p.pixel_sigma * noise, "depth_sigma": p.depth_sigma * noise,
        "joint_dropout": min(0.9, p.joint_dropout * noise + occlusion * 0.2),
        "stall_rate": min(1.0, p.stall_rate + occlusion * 0.02),
    })  # fmt: skip
    m = m.model_copy(update={"seed": seed, "perception": per})
    rec = MissionRunner(m).run()
    f = metrics(rec)
    rms = [e["rms"] for e in f["follow_distance_error"].values()]
    t4 = [row for row in f["table_iv"].values()]

    def t4_mean(key: str) -> float | None:
        vals = [r[key] for r in t4 if r[key] == r[key]]  # drop NaN
        return float(np.mean(vals)) if vals else None

    return {
        "key": trial_key(Path(path).stem, seed, noise, occlusion), "mission": Path(path).stem, "seed": seed,
        "noise": noise,
        "occlusion": occlusion,
        "expectations_passed": all(c.passed for c in check_all(rec)),
        "follow_rms_m": max(rms) if rms else None, "min_gap_m": f["min_gap_m"], "collisions": f["collisions"],
        "accepted_from_others": f["accepted_from_others"],
        "violations": sum(f["invariant_violations"].values()),
        "command_latency_s": f["command_latency_s"]["mean"],
        **{k: t4_mean(k) for k in ("harvest_misrecognition", "harvest_following_failure",
                                   "transition_misrecognition", "transition_following_failure")},
    }  # fmt: skip


def aggregate(trials: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and 95 % CI of every figure per (mission, noise, occlusion), in a stable order."""
    groups: dict[tuple[str, float, float], list[dict[str, Any]]] = {}
    for t in trials:
        groups.setdefault((t["mission"], t["noise"], t["occlusion"]), []).append(t)
    rows = []
    for (mission, noise, occ), ts in sorted(groups.items()):
        row: dict[str, Any] = {"mission": mission, "noise": noise, "occlusion": occ, "trials": len(ts),
                               "pass_rate": float(np.mean([t["expectations_passed"] for t in ts]))}  # fmt: skip
        for k in FIGURES:
            vals = np.array(sorted(float(t[k]) for t in ts if t[k] is not None))
            if len(vals):
                half = 1.96 * vals.std(ddof=1) / math.sqrt(len(vals)) if len(vals) > 1 else math.nan
                row[k] = {"mean": float(vals.mean()), "ci95": float(half), "n": len(vals)}
            else:
                row[k] = {"mean": None, "ci95": None, "n": 0}
        rows.append(row)
    return rows


def _ray_init(address: str, jobs: int):  # type: ignore[no-untyped-def]
    """Connect to Ray: ``local`` starts a local instance with ``jobs`` CPUs (or reuses one this
    process already started), anything else (``auto``, ``ray://host:10001``, ``host:6379``) is a
    cluster address. Returns the ``ray`` module and whether this call started Ray."""
    try:
        import ray
    except ModuleNotFoundError:
        raise SystemExit("--ray needs the optional extra: pip install 'agribot[ray]'") from None
    if ray.is_initialized():
        return ray, False
    if address == "local":
        ray.init(num_cpus=max(jobs, 1), include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)
    return ray, True


def ray_map(fn: Callable[[Any], dict[str, Any]], specs: list[Any], jobs: int,
            address: str) -> Iterator[dict[str, Any]]:  # fmt: skip
    """Yield ``fn(spec)`` for every spec, in completion order, from Ray tasks (``_ray_init``)."""
    ray, started = _ray_init(address, jobs)
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(fn)
        pending = [remote.remote(s) for s in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=min(len(pending), 8), timeout=1.0)
            yield from ray.get(done)
    finally:
        if started:
            ray.shutdown()


def load_trials(log: Path) -> dict[str, dict[str, Any]]:
    """Finished trials in a ``trials.jsonl`` by key. A line cut short by a kill is dropped (that
    trial runs again) and the file gets a final newline so the next trial starts a line of its own."""
    text = log.read_text() if log.exists() else ""
    if text and not text.endswith("\n"):
        with log.open("a") as f:
            f.write("\n")
    done: dict[str, dict[str, Any]] = {}
    for line in text.splitlines():
        try:
            t = json.loads(line)
        except json.JSONDecodeError:  # blank, or cut short when a run was killed: run it again
            continue
        done[t["key"]] = t
    return done


def sweep(missions: list[Path], seeds: int, noise: list[float], occlusion: list[float], out: Path,
          jobs: int, ray_address: str | None = None, progress: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """Run (or resume) a sweep; returns every trial's figures."""
    out.mkdir(parents=True, exist_ok=True)
    log = out / "trials.jsonl"
    done = load_trials(log)
    specs = [(str(p), s, n, o) for p, s, n, o in itertools.product(missions, range(seeds), noise, occlusion)]
    todo = [sp for sp in specs if trial_key(Path(sp[0]).stem, sp[1], sp[2], sp[3]) not in done]
    with Progress(disable=not progress, transient=True) as bar, log.open("a") as f, ExitStack() as stack:
        task = bar.add_task(f"sweep ({len(done)} done, {len(todo)} to run)", total=len(todo))
        results: Iterable[dict[str, Any]]
        if not todo:
            results = []
        elif ray_address:
            results = ray_map(run_trial, todo, jobs, ray_address)
        elif jobs > 1:
            pool = stack.enter_context(ProcessPoolExecutor(jobs))
            results = pool.map(run_trial, todo, chunksize=2)
        else:
            results = map(run_trial, todo)
        for r in results:  # each finished trial is on disk before the next is awaited (resumable)
            f.write(json.dumps(r, sort_keys=True) + "\n")
            f.flush()
            done[r["key"]] = r
            bar.advance(task)
    keys = [trial_key(Path(sp[0]).stem, sp[1], sp[2], sp[3]) for sp in specs]
    return [done[k] for k in keys if k in done]


def _plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    labels = [f"{r['mission']}\nn{r['noise']:g} o{r['occlusion']:g}" for r in rows]
    for ax, key, title in zip(axes, ("follow_rms_m", "min_gap_m", "command_latency_s"),
                              ("follow RMS error [m]", "min gap to people [m]", "command latency [s]"),
                              strict=True):  # fmt: skip
        means = [r[key]["mean"] if r[key]["mean"] is not None else np.nan for r in rows]
        cis = [r[key]["ci95"] if r[key]["ci95"] is not None else 0.0 for r in rows]
        ax.bar(range(len(rows)), means, yerr=np.nan_to_num(cis), capsize=3, color="#6a9f58")
        ax.set_xticks(range(len(rows)), labels, rotation=60, fontsize=7, ha="right")
        ax.set_title(title + " (95 % CI)")
    write_figure(fig, path)


def main(argv: list[str]) -> int:
    """``agribot sweep``: missions x seeds x noise x occlusion with 95 % CIs."""
    ap = argparse.ArgumentParser(prog="agribot sweep", description=main.__doc__)
    ap.add_argument("missions", nargs="*", help="mission files (default: every missions/*.yaml)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--noise", default="1", help="comma-separated noise scales, e.g. 0.5,1,2")
    ap.add_argument("--occlusion", default="0", help="comma-separated occlusion levels in [0, 1]")
    ap.add_argument("--out", default="runs/sweep", help="folder for trials.jsonl, summary.csv, sweep.png")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="local worker processes")
    ap.add_argument("--ray", metavar="ADDRESS",
                    help="run the trials on Ray instead: 'local' starts a local instance with --jobs CPUs; "
                         "'auto' or an address joins a running cluster (extra agribot[ray])")
    ap.add_argument("--json", help="write the aggregates to this JSON file")
    args = ap.parse_args(argv)
    missions = [Path(p) for p in args.missions] or sorted(MISSIONS_DIR.glob("*.yaml"))
    noise = [float(x) for x in args.noise.split(",")]
    occ = [float(x) for x in args.occlusion.split(",")]
    out = Path(args.out)
    trials = sweep(missions, args.seeds, noise, occ, out, args.jobs, args.ray)
    rows = aggregate(trials)
    table = Table(title=f"sweep: {len(trials)} trials (95 % CI)")
    for col in ("mission", "noise", "occl.", "n", "pass", "follow RMS [m]", "min gap [m]", "latency [s]",
                "harvest misrec. %", "trans. fail %", "violations"):  # fmt: skip
        table.add_column(col, justify="left" if col == "mission" else "right")

    def fmt(cell: dict[str, Any], digits: int = 2) -> str:
        if cell["mean"] is None:
            return "-"
        ci = "" if math.isnan(cell["ci95"]) else f" ±{cell['ci95']:.{digits}f}"
        return f"{cell['mean']:.{digits}f}{ci}"

    for r in rows:
        table.add_row(r["mission"], f"{r['noise']:g}", f"{r['occlusion']:g}", str(r["trials"]),
                      f"{100 * r['pass_rate']:.0f} %", fmt(r["follow_rms_m"], 3), fmt(r["min_gap_m"]),
                      fmt(r["command_latency_s"]), fmt(r["harvest_misrecognition"], 1),
                      fmt(r["transition_following_failure"], 1), fmt(r["violations"], 1))  # fmt: skip
    Console().print(table)
    header = ["mission", "noise", "occlusion", "trials", "pass_rate"] + [f"{k}_{s}" for k in FIGURES
                                                                         for s in ("mean", "ci95")]  # fmt: skip
    lines = [",".join(header)]
    for r in rows:
        vals = [r["mission"], r["noise"], r["occlusion"], r["trials"], r["pass_rate"]]
        vals += [r[k][s] for k in FIGURES for s in ("mean", "ci95")]
        lines.append(",".join("" if v is None else str(v) for v in vals))
    write_atomic(out / "summary.csv", ("\n".join(lines) + "\n").encode())
    _plot(rows, out / "sweep.png")
    write_json(out / "summary.json", rows)
    if args.json:
        write_json(Path(args.json), rows)
    Console().print(f"wrote {out}/trials.jsonl, summary.csv, summary.json, sweep.png")
    return 0
