"""The ``agribot`` command line: run, tree, bench, train, eval.

Exit codes of ``agribot run``: 0 every expectation held, 1 one failed (named) or a safety
invariant was broken, 2 the
mission file, an override, an output path or a weights file is unusable (checked before
the run: nothing run, nothing written), 3 the run failed inside a tick or was interrupted
(SIGINT/SIGTERM: the robot was stopped; the events so far are written).
"""

from __future__ import annotations

import argparse
import importlib
import pickle
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from agribot.mission import Mission, MissionError, load_mission, with_overrides
from agribot.output import unwritable

console = Console()
errors = Console(stderr=True, soft_wrap=True, highlight=False)

#: ``agribot train NAME`` / ``agribot eval NAME`` -> module with ``main(argv) -> int``.
TRAINERS = {
    "gesture": "models.gesture.train",
    "activity": "models.activity.train",
    "tracking": "models.tracking.train",
}
EVALUATORS = {
    "gesture": "models.gesture.evaluate",
    "activity": "models.activity.evaluate",
    "tracking": "models.tracking.evaluate",
    "following": "agribot.trials",
    "behaviour": "agribot.behaviour_bench",
}


#: What building a run may raise for an unusable setup: files (OSError), a recogniser family
#: (KeyError), options (ValueError), weights files (the loaders' WeightsError classes are
#: RuntimeErrors naming the file; unpickling and truncation errors as a fallback).
SETUP_ERRORS = (OSError, ValueError, KeyError, RuntimeError, EOFError, pickle.UnpicklingError)

#: Commands with their own argument parsing: name -> module with ``main(argv) -> int``.
COMMANDS = {"fuzz": "agribot.fuzz", "soak": "agribot.soak", "sweep": "agribot.sweep", "export": "agribot.export",
            "live": "agribot.live.cli"}


def _run(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from agribot.output import write_json, write_jsonl
    from agribot.report.expectations import check_all, metrics
    from agribot.report.figure import render_report
    from agribot.runtime import MissionRunner, RunFailedError

    if args.mission is None and not args.source:
        errors.print("[bold red]error:[/] agribot run needs a MISSION file, --source PATH, or both")
        return 2
    try:
        mission = load_mission(args.mission) if args.mission else None
    except MissionError as exc:
        errors.print(f"[bold red]error:[/] {escape(str(exc))}")
        return 2
    if args.source or (mission is not None and mission.source is not None):  # a recording: agribot/replay
        from agribot.replay.cli import run_source

        return run_source(args, mission, Path(args.mission) if args.mission else None)
    assert mission is not None
    try:
        mission = _overridden(mission, args)
    except MissionError as exc:
        errors.print(f"[bold red]error:[/] {escape(str(exc))}")
        return 2
    out = Path(args.out) if args.out else Path("runs") / mission.name
    problems = _output_problems(args, out)
    if problems:
        for p in problems:
            errors.print(f"[bold red]error:[/] cannot write outputs: {escape(p)}")
        return 2
    try:
        runner = MissionRunner(mission)
    except SETUP_ERRORS as exc:  # e.g. a missing, truncated or wrong-model weights file (the message names it)
        errors.print(f"[bold red]error:[/] cannot set up {escape(str(args.mission))}: {escape(str(exc))}")
        return 2
    shown = 0
    t0 = time.perf_counter()
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                  TextColumn("{task.completed:.1f}/{task.total:.0f} s sim"), TimeElapsedColumn(),
                  console=console, disable=args.quiet, transient=True) as bar:  # fmt: skip
        task = bar.add_task(mission.name, total=mission.duration)

        def on_tick(t: float) -> None:
            nonlocal shown
            ev = runner.recorder.events
            while shown < len(ev):
                e = ev[shown]
                shown += 1
                if e["type"] == "mode_change" and not args.quiet:
                    who = f" ({e['locked_worker']})" if e.get("locked_worker") else ""
                    bar.console.print(f"  {e['t']:7.1f} s  → {e['to']}{who}: {e['why']}",
                                      markup=False, highlight=False)
            if int(t * 10) % 10 == 0:
                bar.update(task, completed=t)

        try:
            rec = runner.run(on_tick)
        except RunFailedError as exc:  # fail-safe: the robot was stopped; keep the log, say why
            write_jsonl(out / "events.jsonl", exc.recorder.events)
            write_json(out / "metrics.json", {"mission": mission.name, "failed_at_s": exc.t,
                                              "error": f"{type(exc.cause).__name__}: {exc.cause}"})  # fmt: skip
            errors.print(f"[bold red]error:[/] {exc} (robot stopped; log in {out}/events.jsonl)")
            return 3
    rec.wall_time = time.perf_counter() - t0
    checks = check_all(rec)
    figures = metrics(rec)
    figures["expectations"] = [{"name": c.name, "passed": c.passed, "detail": c.detail} for c in checks]
    write_jsonl(out / "events.jsonl", rec.events)
    write_json(out / "metrics.json", figures)
    if not args.no_report:
        render_report(rec, out / "report.png")
    if args.json:
        write_json(Path(args.json), figures)
    _summary(mission.name, figures, checks, out)
    failed = [c for c in checks if not c.passed]
    for c in failed:
        console.print(f"[bold red]FAILED[/] {c.name}: {c.detail}")
    return 1 if failed else 0


def _overridden(mission: Mission, args: argparse.Namespace) -> Mission:
    """``mission`` with ``--duration`` and ``--seed`` applied and validated again (MissionError)."""
    changes = {k: v for k, v in (("duration", args.duration), ("seed", args.seed)) if v is not None}
    return with_overrides(mission, changes) if changes else mission


def _output_problems(args: argparse.Namespace, out: Path) -> list[str]:
    """Why the outputs of a run cannot be written (empty: they can); creates nothing."""
    checks = [unwritable(out, files=("events.jsonl", "metrics.json", "report.png"))]
    if args.json:
        checks.append(unwritable(args.json, kind="file"))
    return [c for c in checks if c is not None]


def _summary(name: str, f: dict, checks: list, out: Path) -> None:  # type: ignore[type-arg]
    table = Table(title=f"mission {name}", show_header=True)
    table.add_column("figure")
    table.add_column("value", justify="right")
    rtf = f["real_time_factor"]
    rows = [
        ("simulated time", f"{f['duration_s']:.0f} s ({f['ticks']} ticks)"),
        ("real-time factor", f"{rtf:.0f}x" if rtf else "-"),
        ("mode changes", str(f["mode_changes"])),
        ("commands accepted / ignored", f"{f['commands_accepted']} / {f['commands_ignored']}"),
        ("obeyed from others", str(f["accepted_from_others"])),
        ("safety interventions", str(f["safety_interventions"])),
        ("collisions", f"{f['collisions']}" + (f" ({f['collisions_robot_still']} a person walking into the "
                                                 f"standing robot)" if f["collisions_robot_still"] else "")),
        ("min gap to people", f"{f['min_gap_m']:.2f} m"),
        ("min clearance to obstacles", f"{f['min_clearance_m']:.2f} m"),
    ]
    for act, e in f["follow_distance_error"].items():
        rows.append((f"follow RMS error: {act}", f"{e['rms']:.3f} m (n={e['n']})"))
    it = f["intent"]
    g, ride, ges = it["goal"], it["ride"], it["gestures"]

    def share(x: dict) -> str:  # type: ignore[type-arg]
        return f"{x['share']:.3f} (n={x['n']})" if x["share"] is not None else "-"

    rows += [
        ("near goal while loading", share(g["near_goal_loading"])),
        ("far goal while harvesting", share(g["far_goal_harvest"])),
        ("wrong near goal (standing/walking)", share(g["wrong_near"])),
        ("reversing from a still worker: loading / harvesting",
         f"{g['away_from_still']['loading']} / {g['away_from_still']['harvest']} ticks"),
    ]
    for act, q in g["standoff_error_m"].items():
        if q["median"] is not None:
            rows.append((f"stand-off error: {act}", f"median {q['median']:.3f} m, p95 {q['p95']:.3f} m"))
    if ride["accel_reversals_per_s"] is not None:
        rows.append(("ride: accel reversals / jerk / |dv|",
                     f"{ride['accel_reversals_per_s']:.2f}/s, {ride['rms_jerk']:.2f} m/s³, {ride['mean_dv']:.3f} m/s"))
    if ges["attempts"]:
        rows.append(("gestures obeyed within 3 s", f"{ges['obeyed_3s']:.2f} of {ges['attempts']}"))
    rows.append(("lock drops in range / track splits (healed)",
                 f"{it['lock']['lock_drops']} / {it['lock']['locked_splits']} ({it['lock']['locked_splits_healed']})"))
    for site, when in f["site_reached_s"].items():
        rows.append((f"reached {site}", f"{when:.1f} s" if when is not None else "no"))
    for leg in f.get("navigation", {}).get("legs", []):  # agribot/report/navigation.py
        err = f", error {leg['arrival_error_m']:.2f} m" if leg["arrival_error_m"] is not None else ""
        ratio = f", path x{leg['path_ratio']:.2f} of shortest" if leg["path_ratio"] is not None else ""
        rows.append((f"{leg['mode']} -> {leg['destination']} at {leg['t_start']:.0f} s",
                     f"{leg['outcome']} in {leg['time_s']:.0f} s{err}{ratio}"))  # fmt: skip
    for c in checks:
        rows.append((("✔ " if c.passed else "✘ ") + c.name, c.detail))
    for r in rows:
        table.add_row(*r)
    console.print(table)
    console.print(f"outputs: {out}/events.jsonl, metrics.json, report.png")


def _tree(args: argparse.Namespace) -> int:
    import py_trees

    from behaviours.tree import create_root

    root = create_root()
    print(py_trees.display.unicode_tree(root))
    if args.dot:
        Path(args.dot).write_text(py_trees.display.dot_tree(root).to_string())
        print(f"wrote {args.dot}")
    return 0


def _dispatch(table: dict[str, str], what: str, argv: list[str]) -> int:
    if not argv or argv[0] not in table:
        console.print(f"usage: agribot {what} {{{','.join(table)}}} [options]")
        return 2
    try:
        module = importlib.import_module(table[argv[0]])
    except ModuleNotFoundError as exc:
        console.print(f"[bold red]error:[/] agribot {what} {argv[0]} is not available: {exc}")
        return 2
    return int(module.main(argv[1:]))


def _load_plugins(argv: list[str]) -> list[str]:
    """Import the leading ``--plugin FILE.py|MODULE`` options (vocabulary for any command, e.g.
    ``agribot --plugin my_gesture.py eval gesture --weights W``); returns the rest of ``argv``."""
    from agribot.plugins import load_plugin

    while argv and (argv[0] == "--plugin" or argv[0].startswith("--plugin=")):
        spec = argv[0].split("=", 1)[1] if "=" in argv[0] else (argv[1] if len(argv) > 1 else "")
        argv = argv[1:] if "=" in argv[0] else argv[2:]
        if not spec:
            raise SystemExit("agribot: --plugin needs a FILE.py or a MODULE")
        load_plugin(spec)
    return argv


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``agribot`` console script. Leading ``--plugin FILE.py|MODULE`` options
    (repeatable) are imported first: they register modes, commands, gestures and behaviours."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        argv = _load_plugins(argv)
    except Exception as exc:  # PluginError names the plugin and why
        errors.print(f"[bold red]error:[/] {escape(str(exc))}")
        return 2
    if argv and argv[0] == "navbench":  # navigation targets (agribot/navbench.py)
        from agribot.navbench import main as navbench_main

        return navbench_main(argv[1:])
    if argv and argv[0] in ("train", "eval"):
        return _dispatch(TRAINERS if argv[0] == "train" else EVALUATORS, argv[0], argv[1:])
    if argv[:1] == ["live"] and "--bench" in argv:  # loopback latency and pose timings (a tool, agribot/livebench.py)
        from agribot.livebench import main as livebench_main

        return livebench_main([a for a in argv[1:] if a != "--bench"])
    if argv and argv[0] in COMMANDS:
        return int(importlib.import_module(COMMANDS[argv[0]]).main(argv[1:]))
    parser = argparse.ArgumentParser(prog="agribot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_run = sub.add_parser("run", help="run a YAML mission in the simulator")
    p_run.add_argument("mission", nargs="?", help="mission YAML (optional with --source)")
    p_run.add_argument("--out", help="output folder (default runs/<mission>)")
    p_run.add_argument("--json", help="also write the metrics to this JSON file")
    p_run.add_argument("--duration", type=float, help="override the mission duration [s]")
    p_run.add_argument("--seed", type=int, help="override the mission seed")
    p_run.add_argument("--no-report", action="store_true", help="skip report.png")
    p_run.add_argument("--quiet", action="store_true", help="no progress bar or live mode log")
    p_run.add_argument("--source", help="run on a recording: video, camera:N, realsense, .bag/.db3, ROS 2 bag folder")
    p_run.add_argument("--pose", help="pose backend for --source (default mediapipe)")
    p_run.add_argument("--pose-model", help="model file of the pose backend (yolo-onnx)")
    p_run.add_argument("--frames", help="folder for annotated PNG frames (default <out>/frames)")
    p_run.add_argument("--every", type=int, help="keep every N-th processed frame as a PNG (default 10)")
    p_run.add_argument("--max-frames", type=int, help="process at most this many frames of the source")
    p_run.add_argument("--no-video", action="store_true", help="with --source: no annotated.mp4")
    p_tree = sub.add_parser("tree", help="print the behaviour tree")
    p_tree.add_argument("--dot", help="also write it as Graphviz dot to this file")
    p_bench = sub.add_parser("bench", help="time the pipeline and print the performance table")
    p_bench.add_argument("--json", help="write the figures to this JSON file")
    p_bench.add_argument("--quick", action="store_true", help="fewer repetitions")
    sub.add_parser("fuzz", help="random missions under the safety monitor: agribot fuzz --n 1000")
    sub.add_parser("soak", help="a long mission: memory and tick time over time")
    sub.add_parser("live", help="the stack as a Zenoh peer of a ROS 2 robot: agribot live --connect tcp/HOST:7447")
    sub.add_parser("export", help="ONNX export of the three networks with a torch parity check")
    sub.add_parser("sweep", help="Monte Carlo over missions x seeds x noise x occlusion: agribot sweep --seeds 10")
    sub.add_parser("train", help="train a model: agribot train {gesture,activity,tracking} ...")
    sub.add_parser("eval", help="evaluate a model: agribot eval {gesture,activity,tracking} ...")
    sub.add_parser("navbench", help="navigation targets: plan time, arrival error, clearance (--seeds N --json P)")
    args = parser.parse_args(argv)
    if args.cmd == "run":
        return _run(args)
    if args.cmd == "tree":
        return _tree(args)
    if args.cmd == "bench":
        from agribot.bench import bench_main

        return bench_main(args)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
