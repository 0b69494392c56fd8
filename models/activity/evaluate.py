"""Evaluate the activity ST-GCN: ``agribot eval activity``.

Default: seed 000 Table I (the four partition strategies, from ``runs/activity/<name>.pt``)
and a cross-subject table in Table III's shape (the shipped model on seen and unseen
synthetic subjects), both as the binary far/near decision the robot uses (§IV-A).
``--real`` runs the shipped model on real Kinect recordings (UTKinect, UTD-MHAD) and reports
what it predicts; ``--utd-mhad`` trains and tests all four strategies on UTD-MHAD's 27
actions (cross-subject), in Table II's shape.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from rich.console import Console
from rich.table import Table

from models.activity import metrics as am
from models.activity.checkpoint import WeightsError, load_checkpoint
from models.activity.data import RUNS, SHIPPED, DataSpec
from models.activity.features import sequence_windows
from models.activity.graph import PARTITION_TITLES
from models.activity.stgcn import STGCN
from models.activity.synth import CLASSES, Sequence, make_dataset, make_subjects


@torch.no_grad()
def predict_sequence(model: STGCN, frames: np.ndarray, batch: int = 512) -> np.ndarray:
    """Class index per frame from the causal window ending there. (T, 17, 4) -> (T,)."""
    out = []
    for start in range(0, len(frames), batch):
        ends = np.arange(start, min(start + batch, len(frames)))
        x = torch.from_numpy(sequence_windows(frames, model.config.window, ends))
        out.append(model(x).argmax(1).numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def score(true: list[str], pred: list[str], times: list[np.ndarray]) -> dict[str, float]:
    """Table I / III metrics over recordings: ``true``/``pred`` per recording, concatenated."""
    t_all = [x for seq in true for x in seq]
    p_all = [x for seq in pred for x in seq]
    delays = np.concatenate([am.recognition_delays(t, p, tm) for t, p, tm in
                             zip(true, pred, times, strict=True)])  # fmt: skip
    trans = np.concatenate([am.transition_times(t, tm) for t, tm in zip(true, times, strict=True)])
    hit = delays[np.isfinite(delays)]
    return {
        "frame_accuracy": am.frame_accuracy(t_all, p_all),
        "loading_accuracy": am.loading_accuracy(t_all, p_all),
        "class_accuracy": float(np.mean(np.array(t_all) == np.array(p_all))),
        "delay_mean_s": float(hit.mean()) if hit.size else float("nan"),
        "delay_std_s": float(hit.std()) if hit.size else float("nan"),
        "transitions": int(delays.size),
        "transitions_missed": int((~np.isfinite(delays)).sum()),
        "transition_time_s": float(trans.mean()) if trans.size else float("nan"),
        "harvest_misrecognition": am.harvest_misrecognition_rate(t_all, p_all),
        "frames": len(t_all),
    }


def evaluate_model(model: STGCN, sequences: list[Sequence]) -> dict[str, float]:
    """Score ``model`` on synthetic recordings (see :func:`score`)."""
    true = [[CLASSES[i] for i in s.labels] for s in sequences]
    pred = [[CLASSES[i] for i in predict_sequence(model, s.frames)] for s in sequences]
    return score(true, pred, [s.times for s in sequences])


def format_row(m: dict[str, float]) -> str:
    """One-line summary of :func:`score`'s metrics."""
    return (f"acc {100 * m['frame_accuracy']:.1f} %, loading {100 * m['loading_accuracy']:.1f} %, "
            f"delay {m['delay_mean_s']:.3f} +- {m['delay_std_s']:.3f} s "
            f"({m['transitions_missed']}/{m['transitions']} missed), "
            f"transition {m['transition_time_s']:.3f} s")  # fmt: skip


def _nanmean(values: list[float]) -> float:
    """Mean of the finite values; NaN when there are none (no warning)."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def _pct(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{100 * x:.1f}"


def table_i(runs: Path, data: DataSpec, console: Console) -> list[dict]:
    """Seed 000 Table I on unseen synthetic subjects, one row per partition strategy."""
    test = data.test_set()
    rows = []
    for name in PARTITION_TITLES:
        path = runs / f"{name}.pt"
        try:
            model, _ = load_checkpoint(path, CLASSES)
        except WeightsError as exc:
            console.print(f"[yellow]{exc}; train it with `agribot train activity --partition {name}`")
            continue
        rows.append({"partition": name, **evaluate_model(model, test)})
    table = Table(title=f"Table I (synthetic, unseen subjects {data.test_subjects[0]}-"
                        f"{data.test_subjects[-1]}, binary far/near)")  # fmt: skip
    for col in ("Partitioning strategy", "Accuracy (%)", "Loading accuracy (%)",
                "Mean recognition delay (s)", "SD of recognition delay (s)", "Missed",
                "Transition time (s)"):  # fmt: skip
        table.add_column(col)
    for r in rows:
        table.add_row(PARTITION_TITLES[r["partition"]], _pct(r["frame_accuracy"]),
                      _pct(r["loading_accuracy"]), f"{r['delay_mean_s']:.3f}",
                      f"{r['delay_std_s']:.3f}", f"{r['transitions_missed']}/{r['transitions']}",
                      f"{r['transition_time_s']:.3f}")  # fmt: skip
    console.print(table)
    return rows


SINGLE_SUBJECT_RUN = RUNS / "single_subject" / "arm_body_distance.pt"


def _cross_subject_rows(weights: Path, data: DataSpec, seen: int) -> tuple[list[dict], str]:
    """Per-subject scores of one model: ``seen`` of its training subjects (fresh
    recordings) and every unseen test subject. Returns (rows, training-data label)."""
    model, ckpt = load_checkpoint(weights, CLASSES)
    trained = list(ckpt.get("meta", {}).get("data", {}).get("train_subjects", data.train_subjects))
    groups = [(i, "seen") for i in trained[:seen]] + [(i, "unseen") for i in data.test_subjects]
    rows = []
    for sid, kind in groups:
        seqs = make_dataset(make_subjects([sid], data.seed), data.test_sequences, data.seed + 7)
        rows.append({"weights": str(weights), "partition": model.config.partition,
                     "subject": sid, "kind": kind, **evaluate_model(model, seqs)})  # fmt: skip
    label = f"subject {trained[0]}" if len(trained) == 1 else f"subjects {trained[0]}-{trained[-1]}"
    return rows, f"{label} ({weights.name})"


def table_iii(weights: list[Path], data: DataSpec, console: Console, seen: int = 2) -> list[dict]:
    """Cross-subject table in Table III's shape, one block per model in ``weights``."""
    table = Table(title="Table III shape: cross-subject, synthetic workers (binary far/near)")
    for col in ("Training data", "Evaluation data", "Accuracy (%)", "Loading accuracy (%)",
                "Mean recognition delay (s)", "Transition time (s)"):  # fmt: skip
        table.add_column(col)
    out = []
    for path in weights:
        rows, label = _cross_subject_rows(path, data, seen)
        for k, r in enumerate(rows):
            table.add_row(label if k == 0 else "", f"S{r['subject']} ({r['kind']})",
                          _pct(r["frame_accuracy"]), _pct(r["loading_accuracy"]),
                          f"{r['delay_mean_s']:.3f}", f"{r['transition_time_s']:.3f}")  # fmt: skip
        unseen = [r for r in rows if r["kind"] == "unseen"]
        table.add_row("", "all unseen (mean)",
                      _pct(float(np.mean([r["frame_accuracy"] for r in unseen]))),
                      _pct(float(_nanmean([r["loading_accuracy"] for r in unseen]))),
                      f"{_nanmean([r['delay_mean_s'] for r in unseen]):.3f}",
                      f"{_nanmean([r['transition_time_s'] for r in unseen]):.3f}",
                      end_section=True)  # fmt: skip
        out.extend(rows)
    console.print(table)
    return out


def targets(rows: list[dict], console: Console) -> dict[str, bool]:
    """The issue's targets on unseen subjects, printed as pass/miss."""
    acc = float(np.mean([r["frame_accuracy"] for r in rows]))
    load = float(_nanmean([r["loading_accuracy"] for r in rows]))
    delay = float(_nanmean([r["delay_mean_s"] for r in rows]))
    trans = float(_nanmean([r["transition_time_s"] for r in rows]))
    res = {"frame_accuracy>=95%": acc >= 0.95, "loading_accuracy>=95%": load >= 0.95,
           "delay<=0.3s": delay <= 0.3, "delay<transition_time": delay < trans}  # fmt: skip
    for k, ok in res.items():
        console.print(f"target {k}: {'[green]met' if ok else '[red]missed'}"
                      f" (acc {100 * acc:.1f} %, loading {100 * load:.1f} %, "
                      f"delay {delay:.3f} s, transition {trans:.3f} s)")  # fmt: skip
    return res


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="agribot eval activity", description=__doc__)
    p.add_argument("--runs", type=Path, default=RUNS, help="folder of <partition>.pt (Table I)")
    p.add_argument("--weights", type=Path, default=SHIPPED, help="model for Table III / --real")
    p.add_argument("--real", action="store_true", help="predict on real Kinect recordings")
    p.add_argument("--utd-mhad", action="store_true", help="Table II: UTD-MHAD 27 actions")
    p.add_argument("--data", type=Path, default=None, help="real data folder (AGRIBOT_DATA)")
    p.add_argument("--epochs", type=int, default=30, help="--utd-mhad training epochs")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", type=Path, default=None, help="write the results here")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """CLI entry; returns an exit status."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    torch.set_num_threads(args.threads)
    console = Console(width=None if sys.stdout.isatty() else 150)
    result: dict[str, object] = {}
    try:
        if args.utd_mhad:
            from models.activity.utd_mhad import table_ii

            result["table_ii"] = table_ii(args.data, args.epochs, console)
        elif args.real:
            from models.activity.real import predict_real

            result["real"] = predict_real(args.weights, args.data, console)
        else:
            data = DataSpec()
            result["table_i"] = table_i(args.runs, data, console)
            models = [args.weights] + ([SINGLE_SUBJECT_RUN] if SINGLE_SUBJECT_RUN.is_file() else [])
            rows = table_iii(models, data, console)
            result["table_iii"] = rows
            shipped = [r for r in rows if r["kind"] == "unseen" and r["weights"] == str(args.weights)]
            result["targets"] = targets(shipped, console)
    except (WeightsError, FileNotFoundError) as exc:
        console.print(f"[red]{exc}")
        return 1
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
