"""``agribot live``: the robot stack as a Zenoh peer of a ROS 2 robot (see the README's "Live robot").

```
agribot live [ROBOT.yaml] [--connect tcp/HOST:7447]... [--listen tcp/0.0.0.0:7447]... [--zenoh-config F]
             [--mode peer|client] [--pose NAME] [--pose-model F] [--pose-size N] [--pose-threads N]
             [--pose-plugin MODULE] [--duration S] [--out DIR] [--json F] [--quiet]
agribot live --bench [--pose-model F] [--seconds S] [--json F]     # agribot.livebench (a tool)
```

Exit codes: 0 the run ended after ``--duration``; 2 unusable input (a file, an option; nothing
started); 3 the stack failed or SIGINT/SIGTERM arrived (zero velocity was sent either way).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from agribot.live.config import LiveConfig, LiveConfigError, split_robot_yaml
from agribot.live.session import SessionOptions

console = Console()
errors = Console(stderr=True, soft_wrap=True, highlight=False)

#: yolo-onnx input side [px] for live runs: yolo11n-pose took 44 / 51 ms (p50 / p99) at 320 px on one
#: thread here, 60 / 103 ms at 416 and 129 / 177 ms at 640 (agribot live --bench; README "Live robot").
LIVE_POSE_SIZE = 320


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="agribot live", description=__doc__.splitlines()[0])
    p.add_argument("robot", nargs="?", help="mission/robot YAML with an optional live: section")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    p.add_argument("--zenoh-config", help="a Zenoh JSON5 configuration file (the options above override it)")
    p.add_argument("--mode", choices=("peer", "client"), default="peer", help="Zenoh mode (default peer)")
    p.add_argument("--pose", default="yolo-onnx", help="pose backend (default yolo-onnx: several people)")
    p.add_argument("--pose-model", help="model file of the pose backend (yolo-onnx: a YOLOv8/11-pose .onnx)")
    p.add_argument("--pose-size", type=int, help=f"yolo-onnx input side [px] of a dynamic-shape model (default "
                   f"{LIVE_POSE_SIZE}: the size whose p99 fits a 10 Hz tick on this 2-core CPU)")  # fmt: skip
    p.add_argument("--pose-threads", type=int, help="pose backend threads (default 1)")
    p.add_argument("--pose-plugin", action="append", default=[], help="import MODULE first (it may register "
                   "pose backends)")  # fmt: skip
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until SIGINT/SIGTERM)")
    p.add_argument("--out", help="folder for events.jsonl, the e-stop latch and summary.json (default runs/live)")
    p.add_argument("--json", help="also write the summary to this JSON file")
    p.add_argument("--quiet", action="store_true", help="no mode log while running")
    return p


def pose_options(args: argparse.Namespace) -> dict[str, Any]:
    """The pose backend's options from the command line."""
    opts: dict[str, Any] = {}
    if args.pose_model:
        opts["model"] = args.pose_model
    size = args.pose_size or (LIVE_POSE_SIZE if args.pose == "yolo-onnx" else None)
    if size:
        opts["input_size"] = (size, size)
    if args.pose_threads:
        opts["threads"] = args.pose_threads
    return opts


def load_robot(path: str | None) -> tuple[Any, LiveConfig]:
    """(the stack's Mission, the LiveConfig) from a robot YAML, or the defaults; the camera block's
    height and pitch follow ``live.camera`` (the mounting)."""
    from agribot.mission import MAX_DURATION, Mission

    data, live = split_robot_yaml(path) if path else ({}, LiveConfig())
    data.setdefault("name", "live")
    data.setdefault("duration", MAX_DURATION)  # a mission's simulated time means nothing live (--duration is wall time)
    robot = dict(data.get("robot") or {})
    camera = dict(robot.get("camera") or {})
    camera.update(height=live.camera.height, pitch_deg=live.camera.pitch_deg)
    robot["camera"] = camera
    data["robot"] = robot
    data.setdefault("recognisers", {"gesture": "neural", "activity": "neural"})
    try:
        mission = Mission.model_validate(data)
    except ValueError as exc:
        raise LiveConfigError(f"{path or '<defaults>'}: {exc}") from None
    if live.camera.offset != (0.0, 0.0):
        raise LiveConfigError(f"{path}: live.camera.offset: the robot stack takes the camera at the robot's centre "
                              f"(seed 000 Eq 15's L/2); an offset camera is not supported yet")  # fmt: skip
    return mission, live


def summary_table(summary: dict[str, Any]) -> Table:
    table = Table(title=f"agribot live: {summary['steps']} steps, exit: {summary['exit_reason']}")
    table.add_column("figure")
    table.add_column("p50 [ms]", justify="right")
    table.add_column("p99 [ms]", justify="right")
    table.add_column("n", justify="right")
    for key, label in (("latency_excluding_pose", "image in -> cmd_vel out, excluding pose"),
                       ("latency_including_pose", "image in -> cmd_vel out, including pose"),
                       ("pose", "pose backend"), ("stack_step", "stack step")):  # fmt: skip
        r = summary[key]
        table.add_row(label, str(r["p50_ms"] if r["p50_ms"] is not None else "-"),
                      str(r["p99_ms"] if r["p99_ms"] is not None else "-"), str(r["n"]))  # fmt: skip
    return table


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    for module in args.pose_plugin:
        importlib.import_module(module)
    try:
        mission, live = load_robot(args.robot)
    except LiveConfigError as exc:
        errors.print(str(exc))
        return 2
    from agribot.live.brain import StackBrain
    from agribot.live.node import LiveNode
    from agribot.live.session import open_session
    from agribot.output import unwritable, write_json
    from agribot.pose.base import build_backend

    out = Path(args.out or "runs/live")
    problem = unwritable(out) or (unwritable(Path(args.json), "file") if args.json else None)
    if problem:
        errors.print(problem)
        return 2
    try:
        backend = build_backend(args.pose, **pose_options(args))
    except (ValueError, OSError, ImportError) as exc:
        errors.print(f"pose backend {args.pose!r}: {exc}")
        return 2
    options = SessionOptions(mode=args.mode, connect=tuple(args.connect), listen=tuple(args.listen),
                             config_file=args.zenoh_config)  # fmt: skip
    brain = StackBrain(mission, localisation=live.localisation, odom_heading_deg=live.odom_heading_deg)
    try:
        session = open_session(options)
    except Exception as exc:  # zenoh raises ZError for a bad endpoint or config
        errors.print(f"cannot open the Zenoh session: {exc}")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    node = LiveNode(session, live, brain, backend, brain.tick, out)
    if not args.quiet:
        console.print(f"agribot live: cmd_vel on {node.key(live.topics.cmd_vel)!r}, colour on "
                      f"{node.key(live.topics.color)!r}; stale limits camera {live.stale.camera:g} s, "
                      f"odometry {live.stale.odom:g} s")  # fmt: skip
    try:
        code = node.run(args.duration)
    finally:
        session.close()
        backend.close()
    summary = node.summary()
    console.print(summary_table(summary))
    write_json(out / "summary.json", summary)
    if args.json:
        write_json(Path(args.json), summary)
    return code


if __name__ == "__main__":
    sys.exit(main())
