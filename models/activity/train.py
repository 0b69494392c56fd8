"""Train the activity ST-GCN on synthetic workers: ``agribot train activity``.

Per-window labels are the label of the window's last frame (causal, as the robot sees it);
transition windows are oversampled because transitions are short. One strategy or all four
(``--partition all``) are trained into ``runs/activity/<name>.pt``; ``--ship`` also writes
``models/weights/activity.pt`` and its model card.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from models.activity.checkpoint import save_checkpoint
from models.activity.data import RUNS, SHIPPED, DataSpec
from models.activity.features import sequence_windows
from models.activity.graph import PARTITIONS
from models.activity.stgcn import STGCN, STGCNConfig
from models.activity.synth import CLASS_INDEX, CLASSES, Sequence


@dataclass(frozen=True)
class TrainSpec:
    epochs: int = 8
    samples_per_epoch: int = 6000
    batch: int = 64
    lr: float = 2e-3
    transition_boost: float = 4.0  # sampling weight of transition windows
    seed: int = 0


def sample_windows(
    sequences: list[Sequence], n: int, window: int, rng: np.random.Generator, boost: float
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random causal windows with their last-frame labels. (n, 4, W, 17), (n,)."""
    lengths = np.array([len(s.labels) for s in sequences])
    labels = np.concatenate([s.labels for s in sequences])
    weights = np.where(labels == CLASS_INDEX["transition"], boost, 1.0)
    pick = rng.choice(len(labels), size=n, p=weights / weights.sum())
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    seq_of = np.searchsorted(offsets, pick, side="right") - 1
    xs = np.empty((n, 4, window, 17), dtype=np.float32)
    for si in np.unique(seq_of):
        rows = np.flatnonzero(seq_of == si)
        xs[rows] = sequence_windows(sequences[si].frames, window, pick[rows] - offsets[si])
    return xs, labels[pick]


def train_model(
    config: STGCNConfig,
    sequences: list[Sequence],
    spec: TrainSpec,
    log=print,  # type: ignore[no-untyped-def]
) -> STGCN:
    """Adam + cosine schedule on freshly sampled windows each epoch; returns an eval model."""
    torch.manual_seed(spec.seed)
    rng = np.random.default_rng(spec.seed)
    model = STGCN(config)
    opt = torch.optim.Adam(model.parameters(), lr=spec.lr, weight_decay=1e-4)
    steps = spec.epochs * (spec.samples_per_epoch // spec.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=spec.lr, total_steps=max(steps, 1))
    loss_fn = nn.CrossEntropyLoss(label_smoothing=0.05)
    for epoch in range(spec.epochs):
        t0 = time.perf_counter()
        x, y = sample_windows(sequences, spec.samples_per_epoch, config.window, rng,
                              spec.transition_boost)  # fmt: skip
        x, y = torch.from_numpy(x), torch.from_numpy(y)
        model.train()
        total, correct, seen = 0.0, 0, 0
        for i in range(0, len(y) - spec.batch + 1, spec.batch):
            xb, yb = x[i : i + spec.batch], y[i : i + spec.batch]
            logits = model(xb)
            loss = loss_fn(logits, yb)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(yb)
            correct += int((logits.argmax(1) == yb).sum())
            seen += len(yb)
        log(f"  epoch {epoch + 1}/{spec.epochs}: loss {total / seen:.3f}, "
            f"train acc {correct / seen:.3f} ({time.perf_counter() - t0:.0f} s)")  # fmt: skip
    model.eval()
    return model


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="agribot train activity", description=__doc__)
    p.add_argument(
        "--partition",
        default="arm_body_distance",
        choices=[*sorted(PARTITIONS), "all"],
        help="partition strategy (seed 000 Eq 8-11)",
    )
    p.add_argument("--epochs", type=int, default=TrainSpec.epochs)
    p.add_argument("--samples-per-epoch", type=int, default=TrainSpec.samples_per_epoch)
    p.add_argument("--window", type=int, default=STGCNConfig.window, help="frames at 10 Hz")
    p.add_argument("--channels", default=",".join(map(str, STGCNConfig.channels)))
    p.add_argument("--strides", default=",".join(map(str, STGCNConfig.strides)))
    p.add_argument("--train-subjects", type=int, default=len(DataSpec.train_subjects))
    p.add_argument("--train-sequences", type=int, default=DataSpec.train_sequences)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--out-dir", type=Path, default=RUNS, help="where <partition>.pt go")
    p.add_argument(
        "--ship",
        action="store_true",
        help="also write models/weights/activity.pt and its model card",
    )
    p.add_argument(
        "--ship-from",
        type=Path,
        default=None,
        help="ship an already trained runs/activity/<partition>.pt (no training)",
    )
    p.add_argument("--ship-path", type=Path, default=SHIPPED, help=argparse.SUPPRESS)
    return p.parse_args(argv)


def ship(run: Path, target: Path) -> int:
    """Copy a trained checkpoint to the shipped path and write its model card from the
    training metadata stored inside it (the command, data, seed, date and metrics)."""
    from models.activity.card import write_model_card
    from models.activity.checkpoint import load_checkpoint

    model, ckpt = load_checkpoint(run, CLASSES)
    meta = {**ckpt["meta"], "shipped_with": f"agribot train activity --ship-from {run}"}
    siblings = {}  # the other strategies trained alongside, for the card's comparison
    for other in sorted(run.parent.glob("*.pt")):
        try:
            _, oc = load_checkpoint(other, CLASSES)
        except Exception:  # a stray or stale file does not block shipping
            continue
        siblings[oc["config"]["partition"]] = oc["meta"].get("metrics_unseen_subjects")
    meta["compared"] = siblings
    save_checkpoint(model, CLASSES, target, meta)
    write_model_card(target.with_suffix(".md"), model.config, meta)
    print(f"shipped {run} as {target} (+ model card {target.with_suffix('.md').name})")
    return 0


def main(argv: list[str] | None = None) -> int:
    """CLI entry: train, save, evaluate on unseen subjects; return an exit status."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    torch.set_num_threads(args.threads)
    if args.ship_from is not None:
        return ship(args.ship_from, args.ship_path)
    names = sorted(PARTITIONS) if args.partition == "all" else [args.partition]
    data = DataSpec(train_subjects=tuple(range(args.train_subjects)),
                    train_sequences=args.train_sequences, seed=args.seed)  # fmt: skip
    spec = TrainSpec(epochs=args.epochs, samples_per_epoch=args.samples_per_epoch, seed=args.seed)
    t0 = time.perf_counter()
    train_seqs = data.train_set()
    frames = sum(len(s.labels) for s in train_seqs)
    print(f"synthetic training set: {len(train_seqs)} recordings, {frames} frames at 10 Hz, "
          f"subjects {data.train_subjects[0]}-{data.train_subjects[-1]} "
          f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip
    from models.activity.evaluate import evaluate_model, format_row

    test_seqs = data.test_set()
    command = "agribot train activity " + " ".join(sys.argv[1:] if argv is None else argv)
    for name in names:
        config = STGCNConfig(
            partition=name,
            num_classes=len(CLASSES),
            window=args.window,
            channels=tuple(int(c) for c in args.channels.split(",")),
            strides=tuple(int(s) for s in args.strides.split(",")),
        )
        print(f"training partition {name!r}: {config}")
        t1 = time.perf_counter()
        model = train_model(config, train_seqs, spec)
        train_s = time.perf_counter() - t1
        metrics = evaluate_model(model, test_seqs)
        print("  unseen subjects:", format_row(metrics))
        meta = {
            "command": command.strip(),
            "date": dt.date.today().isoformat(),
            "data": {**data.__dict__, "train_frames": frames},
            "train": spec.__dict__,
            "train_seconds": round(train_s, 1),
            "metrics_unseen_subjects": metrics,
        }
        out = args.out_dir / f"{name}.pt"
        save_checkpoint(model, CLASSES, out, meta)
        print(f"  saved {out}")
        if args.ship and (len(names) == 1):
            save_checkpoint(model, CLASSES, args.ship_path, meta)
            from models.activity.card import write_model_card

            write_model_card(args.ship_path.with_suffix(".md"), config, meta)
            print(f"  shipped {args.ship_path} (+ model card)")
    if args.ship and len(names) > 1:
        print("--ship needs a single --partition; nothing shipped", file=sys.stderr)
        return 2
    json.dumps(metrics)  # metrics must stay JSON-serialisable for the card and --json
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
