"""``agribot run --source PATH`` (or a mission with a ``source:`` block): the stack on a recording.

Prints each mode change and recognised command as it happens, then a summary table; writes
``events.jsonl``, ``metrics.json``, ``report.png``, ``annotated.mp4`` and every N-th
annotated frame as a PNG. Exit codes as ``agribot run``: 0 ok, 1 a mode expectation
failed, 2 unusable source/backend/mission/override/output path (checked first: nothing run,
nothing written), 3 a stage raised (log kept).
"""

from __future__ import annotations

import argparse
import pickle
import re
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from agribot.mission import MAX_DURATION, NAME_PATTERN, Mission, MissionError, Recognisers, Source, with_overrides
from agribot.output import unwritable, write_json, write_jsonl
from agribot.sources.base import FrameSource, Intrinsics, SourceError, check_intrinsics

console = Console()
errors = Console(stderr=True, soft_wrap=True, highlight=False)
_DEVICE = re.compile(r"^(camera:|realsense$|realsense:/|rosbag:/)")  # specs that are not relative paths


def recording_name(source: str) -> str:
    """A safe mission (and output folder) name from a source spec: its file stem with every
    character outside ``[A-Za-z0-9_.-]`` replaced, no leading dot or dash, at most 64
    characters; ``recording`` where nothing is left (``...mp4``, ``/``)."""
    stem = Path(source.rstrip("/")).stem
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", stem.replace(":", "_")).lstrip(".-")[:64]
    return name if re.fullmatch(NAME_PATTERN, name) else "recording"


def recording_mission(source: str) -> Mission:
    """The mission used without a mission file: default robot and camera geometry (1.7 m up,
    pitched 20 deg down), neural recognisers, the whole recording (up to the 24 h bound)."""
    return Mission(name=recording_name(source), duration=MAX_DURATION,
                   recognisers=Recognisers(gesture="neural", activity="neural"))  # fmt: skip


def resolve_source(args: argparse.Namespace, mission: Mission | None,
                   mission_path: Path | None) -> tuple[Mission, Source]:  # fmt: skip
    """The mission and source block of this run: ``--source``, ``--pose``, ``--pose-model``,
    ``--duration`` and ``--seed`` override the mission's, validated again through the schema
    (:class:`~agribot.mission.MissionError` names the field)."""
    if mission is None:
        mission = recording_mission(args.source)
    src = mission.source or Source(path=args.source)
    update: dict[str, object] = {}
    if args.source:
        update["path"] = args.source
    elif mission_path is not None and not Path(src.path).is_absolute() and not _DEVICE.match(src.path):
        update["path"] = str(mission_path.parent / src.path)  # relative to the mission file
    if args.pose:
        update["pose"] = args.pose
    if args.pose_model:
        update["pose_model"] = args.pose_model
    src = src.model_copy(update=update)
    changes: dict[str, object] = {"source": src.model_dump(by_alias=True, exclude_unset=True)}
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.seed is not None:
        changes["seed"] = args.seed
    mission = with_overrides(mission, changes)
    assert mission.source is not None
    return mission, mission.source


def output_problems(args: argparse.Namespace, out: Path, frames_dir: Path | None) -> list[str]:
    """Why the outputs of a replay cannot be written (empty: they can); creates nothing."""
    checks = [unwritable(out, files=("events.jsonl", "metrics.json", "report.png", "annotated.mp4"))]
    if frames_dir is not None:
        checks.append(unwritable(frames_dir))
    if args.json:
        checks.append(unwritable(args.json, kind="file"))
    return [c for c in checks if c is not None]


def intrinsics_problem(source: FrameSource, mission: Mission) -> str | None:
    """Why the camera the replay would build for the source's first frame breaks the schema's
    camera bounds (cf. :meth:`agribot.replay.runner.ReplayRunner.camera_for`), or None."""
    from agribot.replay.runner import mission_intrinsics

    size = getattr(source, "frame_size", None)
    if size is None:
        return None
    intr = getattr(source, "first_intrinsics", None) or mission_intrinsics(mission) or Intrinsics.from_fov(*size)
    if (intr.width, intr.height) != size:
        intr = intr.scaled_to(*size)
    try:
        check_intrinsics(source.name, intr)
    except SourceError as exc:
        return str(exc)
    return None


def run_source(args: argparse.Namespace, mission: Mission | None, mission_path: Path | None) -> int:
    """Run the stack on the source of ``args``/``mission``; see the module docstring."""
    from agribot.pose import build_backend
    from agribot.replay.annotate import FrameWriter
    from agribot.replay.report import write_outputs
    from agribot.replay.runner import (
        ReplayError,
        ReplayFailedError,
        ReplayRunner,
        mission_intrinsics,
        uncheckable_expectations,
    )
    from agribot.sources import open_source

    if (args.every is not None and args.every < 1) or (args.max_frames is not None and args.max_frames < 1):
        errors.print("[bold red]error:[/] --every and --max-frames must be at least 1")
        return 2
    try:
        mission, src = resolve_source(args, mission, mission_path)
    except MissionError as exc:
        errors.print(f"[bold red]error:[/] {escape(str(exc))}")
        return 2
    out = Path(args.out) if args.out else Path("runs") / mission.name
    frames_dir = Path(args.frames) if args.frames else out / "frames"
    problems = output_problems(args, out, frames_dir)
    if problems:
        for p in problems:
            errors.print(f"[bold red]error:[/] cannot write outputs: {escape(p)}")
        return 2
    try:
        source = open_source(src.path, intrinsics=mission_intrinsics(mission), color_topic=src.color_topic,
                             depth_topic=src.depth_topic, info_topic=src.camera_info_topic)  # fmt: skip
    except (SourceError, ValueError, OSError) as exc:
        errors.print(f"[bold red]error:[/] {escape(str(exc))}")
        return 2
    problem = intrinsics_problem(source, mission)
    if problem is not None:
        source.close()
        errors.print(f"[bold red]error:[/] {escape(problem)}")
        return 2
    options = {"model": src.pose_model} if src.pose_model else {}
    try:
        backend = build_backend(src.pose, **options)
    except (ImportError, ValueError, OSError, TypeError) as exc:
        source.close()
        errors.print(f"[bold red]error:[/] pose backend {src.pose!r}: {escape(str(exc))}")
        return 2
    try:
        runner = ReplayRunner(mission, source, backend, body_height=src.body_height)
    except (ReplayError, ValueError, OSError, KeyError, RuntimeError, EOFError, pickle.UnpicklingError) as exc:
        source.close()
        backend.close()
        errors.print(f"[bold red]error:[/] cannot set up {escape(src.path)}: {escape(str(exc))}")
        return 2
    skipped = uncheckable_expectations(mission)
    if skipped:
        console.print(f"[yellow]note:[/] not checked on a recording (they need ground truth): {', '.join(skipped)}")
    every = args.every if args.every is not None else 10
    writer = FrameWriter(frames_dir, every=every, video=None if args.no_video else out / "annotated.mp4",
                         fps=1.0 / mission.tick)  # fmt: skip
    shown = 0

    def on_tick(result: object) -> None:
        nonlocal shown
        writer(result)  # type: ignore[arg-type]
        ev = runner.log.events
        while shown < len(ev):
            e = ev[shown]
            shown += 1
            if args.quiet:
                continue
            if e["type"] == "mode_change":
                console.print(f"  {e['t']:7.2f} s  → {e['to']}: {e['why']}", markup=False, highlight=False)
            elif e["type"] in ("command_accepted", "command_ignored"):
                verdict = "accepted" if e["type"] == "command_accepted" else "ignored"
                console.print(f"  {e['t']:7.2f} s    {e['gesture']} → {e['command']} {verdict} "
                              f"(track {e['track']}): {e['why']}", markup=False, highlight=False)  # fmt: skip

    console.print(f"[bold]{src.path}[/] → {src.pose} → the robot stack (tick {mission.tick:g} s)")
    try:
        log = runner.run(max_frames=args.max_frames, duration=mission.duration, on_tick=on_tick)
    except ReplayFailedError as exc:
        write_jsonl(out / "events.jsonl", exc.log.events)
        write_json(out / "metrics.json", {"mission": mission.name, "source": src.path, "failed_at_s": exc.t,
                                          "error": f"{type(exc.cause).__name__}: {exc.cause}"})  # fmt: skip
        errors.print(f"[bold red]error:[/] {escape(str(exc))} (log in {out}/events.jsonl)")
        return 3
    finally:
        writer.close()
        source.close()
        backend.close()
    if not log.t:
        errors.print(f"[bold red]error:[/] {escape(src.path)}: no frame was processed")
        return 2
    figures = write_outputs(out, runner.mission, log, src.path, src.pose, report=not args.no_report,
                            extra={"annotated_pngs": len(writer.pngs)})  # fmt: skip
    if args.json:
        write_json(Path(args.json), figures)
    _summary(figures, out, frames_dir if writer.pngs else None, not args.no_video)
    failed = [c for c in figures["expectations"] if not c["passed"]]
    for c in failed:
        console.print(f"[bold red]FAILED[/] {c['name']}: {c['detail']}")
    return 1 if failed else 0


def _summary(f: dict, out: Path, frames_dir: Path | None, video: bool) -> None:  # type: ignore[type-arg]
    table = Table(title=f"{f['mission']} on {Path(f['source']).name} ({f['pose_backend']})")
    table.add_column("figure")
    table.add_column("value", justify="right")
    rows = [
        ("frames read / processed", f"{f['frames_read']} / {f['frames_processed']} ({f['recording_s']:.1f} s)"),
        ("wall time, frames per second", f"{f['wall_s']:.1f} s, {f['fps']:.1f} fps"),
        ("time in mode", ", ".join(f"{m} {s:.1f} s" for m, s in f["time_in_mode_s"].items())),
        ("commands accepted / ignored", f"{len(f['commands_accepted'])} / {f['commands_ignored']}"),
        ("depth per detection", ", ".join(f"{k} {n}" for k, n in f["people_detections_by_depth"].items()) or "-"),
        ("max |v| the robot would send", f"{f['max_speed_command_m_s']:.2f} m/s"),
    ]
    for c in f["commands_accepted"]:
        rows.append((f"  {c['t']:.2f} s track {c['track']}", f"{c['gesture']} → {c['command']}"))
    for stage, s in f["stages"].items():
        rows.append((f"stage {stage} p50 / p99", f"{s['p50_ms']:.1f} / {s['p99_ms']:.1f} ms"))
    for c in f["expectations"]:
        rows.append((("✔ " if c["passed"] else "✘ ") + c["name"], c["detail"]))
    for r in rows:
        table.add_row(*r)
    console.print(table)
    if f["depth_estimated"]:
        console.print("[yellow]distances are estimated from the skeleton (no depth image): see README[/]")
    extra = (", annotated.mp4" if video else "") + (f", {frames_dir}/frame_*.png" if frames_dir else "")
    console.print(f"outputs: {out}/events.jsonl, metrics.json, report.png{extra}")
