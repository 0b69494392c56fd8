"""``agribot eval following``: run the harvest trial set in the simulator and print seed 000
Table IV (the figures are :mod:`agribot.report.following`'s)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from agribot.output import write_json
from agribot.report.following import RATES, TRIALS_DIR, pool, table_iv_counts


def main(argv: list[str]) -> int:
    """``agribot eval following``: run the harvest trial set and print seed 000 Table IV."""
    from agribot.mission import load_mission
    from agribot.runtime import MissionRunner

    ap = argparse.ArgumentParser(prog="agribot eval following", description=main.__doc__)
    ap.add_argument("--missions", default=str(TRIALS_DIR), help="folder of trial missions")
    ap.add_argument("--activity", choices=("neural", "oracle"), default=None,
                    help="override the missions' activity recogniser")  # fmt: skip
    ap.add_argument("--duration", type=float, help="shorten every trial mission [s]")
    ap.add_argument("--json", help="write the table to this JSON file")
    args = ap.parse_args(argv)
    console = Console()
    counts = []
    paths = sorted(Path(args.missions).glob("*.yaml"))
    if not paths:
        console.print(f"[red]no missions in {args.missions}[/]")
        return 2
    for path in paths:
        m = load_mission(path)
        update: dict[str, Any] = {}
        if args.duration:
            update["duration"] = args.duration
        if args.activity:
            rec_cfg = m.recognisers.model_copy(update={"activity": m.recognisers.activity.model_copy(
                update={"family": args.activity})})  # fmt: skip
            update["recognisers"] = rec_cfg
        m = m.model_copy(update=update)
        rec = MissionRunner(m).run()
        counts.append(table_iv_counts(rec))
        console.print(f"  ran {path.name}")
    table = pool(counts)
    out = Table(title="Table IV (seed 000 §IV-C): robot following trials")
    out.add_column("posture")
    for col in ("harvest misrec. %", "harvest follow fail %", "transition misrec. %",
                "transition follow fail %", "trials"):  # fmt: skip
        out.add_column(col, justify="right")
    for posture, row in table.items():
        out.add_row(posture, *(f"{row[k]:.1f}" for k in RATES), str(row["trials"]))
    console.print(out)
    console.print("targets: harvest following failure <= 1 %, transition following failure 0 % "
                  "(seed 000 Table IV: 0-5 % and 0-5 %)")  # fmt: skip
    if args.json:
        write_json(Path(args.json), table)
    return 0
