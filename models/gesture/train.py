"""``agribot train gesture``: train the seed-002 LSTM on synthetic clips, write weights + card.

Seed 002 §2.2.5 recipe: Adam (lr 1e-3), categorical cross-entropy, early stopping after 20
epochs without validation-loss improvement restoring the best weights, learning rate ×0.5
after 10 such epochs, at most 500 epochs, 25 % of the data for validation (here 25 % of the
synthetic *subjects*, so validation people are unseen). Deterministic for a seed on one CPU.
"""

from __future__ import annotations

import argparse
import copy
import datetime as dt
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from agribot.gestures import GESTURES
from models.gesture.features import FEATURE_NAMES, FEATURE_SETS
from models.gesture.lstm import GestureLSTM, GestureModel, ensemble, save_model
from models.gesture.realtrain import TEMPO_RANGE
from models.gesture.swing import SWING_WINDOW_S
from models.gesture.synth import WindowSet, build_windows

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[1] / "weights" / "gesture.pt"
CARD_MINUTES = 10.0  # simulated minutes per idle stream kind for the card (as `agribot eval gesture`)


@dataclass(frozen=True)
class TrainConfig:
    """Seed 002 §2.2.5 hyper-parameters (defaults) and our data sizes."""

    seed: int = 0
    clips_per_class: int = 400
    subjects: int = 80
    stride: int = 2
    stream_seconds: float = 240.0  # idle/walk/harvest streams per subject group [s]
    hard_negative_clips: int = 500  # extra standing clips per look-alike behaviour (head, reach, face)
    feature_set: str = "full"
    max_epochs: int = 500
    patience: int = 20  # early stopping [epochs]
    lr_patience: int = 10  # reduce-on-plateau [epochs]
    lr: float = 1e-3
    batch: int = 256
    val_fraction: float = 0.25
    threads: int = 1
    input_noise: float = 0.25  # σ of Gaussian noise on standardised inputs while training (ours)
    real_copies: int = 4  # random views per real UTD-MHAD training clip (s1-s5; 0: synthetic only)
    real_command_factor: int = 4  # views of a real command clip (right-hand wave) per view of other real motion
    real_arm_yaw: float = 0.0  # [deg] each real view's arms turned about the vertical by up to this (0: as recorded)
    real_arm_lift: float = 0.0  # [deg] and raised or lowered at the side by up to this (realtrain.restyled_arms)
    real_arm_style_for: str = "all"  # the real clips restyled: "all", or "other" (the non-command motion only)
    real_tempo: tuple[float, float] = TEMPO_RANGE  # speed-up range of the real views (> 1: faster than recorded)
    hidden_arm_windows: bool = False  # train (and calibrate) on windows with an elbow hidden low as well
    #   (features.arms_readable); the shipped weights were not: both elbows seen
    members: int = 1  # networks trained with seeds seed, seed + 1, ...; their mean probability (lstm.GestureEnsemble)

    def member_configs(self) -> list[TrainConfig]:
        """One recipe per member network: this one with seed ``seed + i`` (its own synthetic
        people, real views, initial weights and batches)."""
        if self.members < 1:
            raise ValueError(f"members must be >= 1, got {self.members}")
        return [replace(self, seed=self.seed + i, members=1) for i in range(self.members)]


@dataclass
class TrainResult:
    model: GestureModel
    history: list[dict[str, float]] = field(default_factory=list)
    best_epoch: int = 0
    seconds: float = 0.0


def real_view_options(config: TrainConfig) -> dict[str, Any]:
    """The recipe's keyword arguments of :func:`models.gesture.realtrain.real_windows` (everything
    but the clips' subjects), one place for the full training and the cross-subject folds alike."""
    return {"command_factor": config.real_command_factor, "hidden_low": config.hidden_arm_windows,
            "arm_yaw": config.real_arm_yaw, "arm_lift": config.real_arm_lift,
            "arm_style_for": config.real_arm_style_for, "tempo": config.real_tempo}  # fmt: skip


def concat_windows(a: WindowSet, b: WindowSet) -> WindowSet:
    """Two window sets of the same classes as one (raw windows dropped)."""
    if a.classes != b.classes:
        raise ValueError(f"window sets of different classes: {a.classes} vs {b.classes}")
    cat = np.concatenate
    return WindowSet(cat([a.features, b.features]), cat([a.labels, b.labels]), cat([a.subjects, b.subjects]),
                     cat([a.distance, b.distance]), a.classes)  # fmt: skip


def subject_split(subjects: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """Boolean mask of validation windows: ``fraction`` of the distinct subjects."""
    ids = np.unique(subjects)
    rng = np.random.default_rng([seed, 99])
    n_val = max(1, round(fraction * len(ids)))
    val_ids = rng.permutation(ids)[:n_val]
    return np.isin(subjects, val_ids)


def fit(data: WindowSet, config: TrainConfig, log: Callable[[str], None] | None = None) -> TrainResult:
    """Train the LSTM on ``data`` with seed 002's callbacks; returns the best-val model."""
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    torch.use_deterministic_algorithms(True)
    cols = list(FEATURE_SETS[config.feature_set])
    val = subject_split(data.subjects, config.val_fraction, config.seed)
    x = data.features[..., cols].astype(np.float64)
    mean = x[~val].reshape(-1, len(cols)).mean(axis=0)
    std = x[~val].reshape(-1, len(cols)).std(axis=0)
    std = np.where(std > 1e-6, std, 1.0)
    xs = torch.from_numpy(((x - mean) / std).astype(np.float32))
    ys = torch.from_numpy(data.labels.astype(np.int64))
    tr_idx, va_idx = np.flatnonzero(~val), np.flatnonzero(val)
    net = GestureLSTM(len(cols), len(data.classes))
    opt = torch.optim.Adam(net.parameters(), lr=config.lr)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=0.5, patience=config.lr_patience)
    loss_fn = nn.CrossEntropyLoss()
    gen = torch.Generator().manual_seed(config.seed)
    best, best_state, best_epoch, since = float("inf"), copy.deepcopy(net.state_dict()), 0, 0
    history: list[dict[str, float]] = []
    t0 = time.perf_counter()
    for epoch in range(1, config.max_epochs + 1):
        net.train()
        perm = torch.from_numpy(tr_idx)[torch.randperm(len(tr_idx), generator=gen)]
        total = 0.0
        for i in range(0, len(perm), config.batch):
            b = perm[i:i + config.batch]
            opt.zero_grad()
            xb = xs[b]
            if config.input_noise > 0:
                xb = xb + config.input_noise * torch.randn(xb.shape, generator=gen)
            loss = loss_fn(net(xb), ys[b])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(b)
        net.eval()
        with torch.inference_mode():
            logits = net(xs[va_idx])
            v_loss = float(loss_fn(logits, ys[va_idx]))
            v_acc = float((logits.argmax(-1) == ys[va_idx]).float().mean())
        sched.step(v_loss)
        history.append({"epoch": epoch, "loss": total / len(tr_idx), "val_loss": v_loss,
                        "val_acc": v_acc, "lr": opt.param_groups[0]["lr"]})  # fmt: skip
        if log is not None:
            log(f"epoch {epoch:3d} loss {total / len(tr_idx):.4f} val_loss {v_loss:.4f} "
                f"val_acc {v_acc:.4f} lr {opt.param_groups[0]['lr']:.2e}")  # fmt: skip
        if v_loss < best - 1e-5:
            best, best_state, best_epoch, since = v_loss, copy.deepcopy(net.state_dict()), epoch, 0
        else:
            since += 1
            if since >= config.patience:
                break
    net.load_state_dict(best_state)
    net.eval()
    model = GestureModel(net, data.classes, config.feature_set, mean, std, {})
    return TrainResult(model, history, best_epoch, time.perf_counter() - t0)


def synthetic_windows(classes: Sequence[str], config: TrainConfig) -> WindowSet:
    """The recipe's synthetic training windows (training-split people, ``config.seed``)."""
    return build_windows(tuple(classes), config.clips_per_class, config.seed, "train", config.subjects,
                         config.stride, stream_seconds=config.stream_seconds,
                         hard_negative_clips=config.hard_negative_clips,
                         hidden_low=config.hidden_arm_windows)  # fmt: skip


def train_network(classes: Sequence[str], config: TrainConfig, root: str | os.PathLike[str] | None = None,
                  log: Callable[[str], None] | None = None) -> tuple[TrainResult, dict[str, Any]]:
    """One network of the recipe ``config`` (one seed): its synthetic windows and real views of
    UTD-MHAD s1-s5 (``root``: the data folder, default ``$AGRIBOT_DATA``), fitted by :func:`fit`;
    with the facts of that training for the weights' meta. Raises
    :class:`models.gesture.realtrain.RealDataMissingError` without the real clips."""
    from models.gesture.realtrain import real_windows

    t0 = time.perf_counter()
    data = synthetic_windows(classes, config)
    n_synth = len(data.labels)
    if config.real_copies > 0:
        data = concat_windows(data, real_windows(tuple(classes), config.seed, config.real_copies, config.stride,
                                                 root, **real_view_options(config)))  # fmt: skip
    gen_s = time.perf_counter() - t0
    print(f"generated {n_synth} synthetic windows from {config.clips_per_class} clips/class "
          f"x {len(classes)} classes, {config.subjects} subjects, and {len(data.labels) - n_synth} windows "
          f"of real UTD-MHAD s1-s5 motion in {gen_s:.1f} s")  # fmt: skip
    result = fit(data, config, log)
    hist = result.history[result.best_epoch - 1]
    facts = {
        "seed": config.seed,
        "windows": len(data.labels),
        "real_windows": len(data.labels) - n_synth,
        "class_counts": dict(zip(classes, np.bincount(data.labels, minlength=len(classes)).tolist(), strict=True)),
        "epochs_run": len(result.history),
        "best_epoch": result.best_epoch,
        "val_loss": hist["val_loss"],
        "val_acc": hist["val_acc"],
        "train_seconds": round(result.seconds + gen_s, 1),
    }  # fmt: skip
    return result, facts


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="agribot train gesture", description=__doc__.splitlines()[0])
    d = TrainConfig()
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--clips-per-class", type=int, default=d.clips_per_class)
    p.add_argument("--subjects", type=int, default=d.subjects)
    p.add_argument("--stream-seconds", type=float, default=d.stream_seconds,
                   help="seconds of each idle stream kind per group of 4 subjects")
    p.add_argument("--hard-negatives", type=int, default=d.hard_negative_clips,
                   help="extra standing clips per look-alike behaviour (hand to head/face, reach)")
    p.add_argument("--features", choices=sorted(FEATURE_SETS), default=d.feature_set)
    p.add_argument("--max-epochs", type=int, default=d.max_epochs)
    p.add_argument("--input-noise", type=float, default=d.input_noise,
                   help="σ of Gaussian noise on standardised features while training")
    p.add_argument("--threads", type=int, default=d.threads)
    p.add_argument("--real-copies", type=int, default=d.real_copies,
                   help="random views of each real UTD-MHAD training clip (subjects s1-s5); 0: synthetic only")
    p.add_argument("--real-command-factor", type=int, default=d.real_command_factor,
                   help="views of a real command clip (right-hand wave) per view of other real motion")
    p.add_argument("--real-arm-yaw", type=float, default=d.real_arm_yaw,
                   help="[deg] turn each real view's arms about the vertical through the shoulder by a random "
                        "angle up to this (a wave further in front of the body or further back; 0: as recorded)")
    p.add_argument("--real-arm-lift", type=float, default=d.real_arm_lift,
                   help="[deg] raise or lower each real view's arms at the side by a random angle up to this "
                        "(a wave at shoulder height as well as above the head; 0: as recorded)")
    p.add_argument("--real-arm-style-for", choices=("all", "other"), default=d.real_arm_style_for,
                   help="restyle every real clip's arms, or only those of the non-command motion (class other)")
    p.add_argument("--real-tempo", type=float, nargs=2, metavar=("LO", "HI"), default=d.real_tempo,
                   help="range of the real views' speed-up factor (> 1: faster than recorded)")
    p.add_argument("--hidden-arm-windows", action="store_true",
                   help="also train and calibrate on windows with one elbow hidden low (behind foliage); the "
                        "recogniser reads them either way (models/gesture/features.py: arms_readable)")
    p.add_argument("--members", type=int, default=d.members,
                   help="train this many networks with seeds --seed, --seed + 1, ... and ship their mean class "
                        "probability (one weights file; each member costs a training, the streaming update about "
                        "0.1 ms more per member)")
    p.add_argument("--data", type=Path, default=None, help="real data folder (default $AGRIBOT_DATA or ../shared/data)")
    p.add_argument("--classes", nargs="+", default=None,
                   help="gesture classes (default: the whole registered vocabulary)")
    p.add_argument("--out", type=Path, default=DEFAULT_WEIGHTS)
    p.add_argument("--no-eval", action="store_true", help="skip the held-out evaluation for the card")
    p.add_argument("--no-calibrate", action="store_true",
                   help="skip the streaming calibration on training subjects (models/gesture/calibrate.py)")
    p.add_argument("--calibrate-only", action="store_true",
                   help="do not train: calibrate the weights at --out, store the result in them, rewrite the card")
    p.add_argument("--card-only", action="store_true",
                   help="do not train: re-measure the weights at --out and rewrite their model card")
    p.add_argument("--extend", nargs="+", default=None, metavar="GESTURE",
                   help="do not retrain: add these registered gestures to --base as new output rows "
                        "(models/gesture/extend.py, a few minutes), write --out and compare both side by side")
    p.add_argument("--base", type=Path, default=DEFAULT_WEIGHTS, help="weights to extend (default: the shipped)")
    p.add_argument("--false-win-share", type=float, default=None, metavar="S",
                   help="with --extend: lower each new row's bias until it wins at most this share of the other "
                        "classes' training windows (default models.gesture.extend.FALSE_WIN_SHARE; 1: no lowering)")
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                   help="import this first (a file or module that registers gestures); repeatable")
    p.add_argument("--cross-subject", action="store_true",
                   help="do not write --out: train one network per UTD-MHAD training subject without that "
                        "subject's real clips (the recipe of these flags) and stream its clips through it with "
                        "--out's calibrated streaming: real figures on people the network never saw "
                        "(models/gesture/crossfit.py; about 3 minutes per subject)")
    p.add_argument("--held-out", type=int, nargs="+", default=None, metavar="S",
                   help="with --cross-subject: only these training subjects (default all, s1-s5)")
    p.add_argument("--folds-dir", type=Path, default=None,
                   help="with --cross-subject: keep the fold weights here (default: a temporary folder)")
    p.add_argument("--json", type=Path, default=None, help="with --cross-subject: write the figures here")
    p.add_argument("--margins", type=float, nargs="+", default=None, metavar="M",
                   help="with --cross-subject: also stream the folds with each of these margins over the "
                        "non-command classes and print the recipe's operating curve (waves fired, false commands)")
    p.add_argument("--reuse-folds", action="store_true",
                   help="with --cross-subject --folds-dir DIR: stream the folds already in DIR (fold_s<N>.pt) "
                        "instead of training them again")
    p.add_argument("--real-folds", type=Path, default=None, metavar="DIR",
                   help="calibrate the real clips through subject-wise folds (DIR/fold_s<N>.pt for s1-s5, from "
                        "--cross-subject --folds-dir DIR with the same recipe): real figures of people the network "
                        "never saw instead of the ones it was trained on")
    p.add_argument("--quiet", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Train, save ``--out`` and its model card ``--out`` with ``.md``; returns 0."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    for plugin in args.plugin:
        load_plugin(plugin)
    if args.extend:
        return _extend_main(args, argv)
    classes = tuple(args.classes) if args.classes else tuple(GESTURES)
    unknown = [c for c in classes if c not in GESTURES]
    if unknown:
        print(f"unknown gesture classes {unknown}; known: {', '.join(GESTURES)}", file=sys.stderr)
        return 2
    config = TrainConfig(seed=args.seed, clips_per_class=args.clips_per_class, subjects=args.subjects,
                         stream_seconds=args.stream_seconds, hard_negative_clips=args.hard_negatives,
                         feature_set=args.features,
                         max_epochs=args.max_epochs, threads=args.threads,
                         input_noise=args.input_noise, real_copies=args.real_copies,
                         real_command_factor=args.real_command_factor,
                         real_arm_yaw=args.real_arm_yaw, real_arm_lift=args.real_arm_lift,
                         real_arm_style_for=args.real_arm_style_for, real_tempo=tuple(args.real_tempo),
                         hidden_arm_windows=args.hidden_arm_windows, members=args.members)  # fmt: skip
    if args.cross_subject:
        return _cross_subject_main(args, config, classes, argv)
    if args.calibrate_only or args.card_only:
        from models.gesture.evaluate import card_metrics
        from models.gesture.lstm import load_model

        model = load_model(args.out)
        meta = model.meta
        if args.calibrate_only:
            meta = _calibrate(args.out, argv, args.real_folds)
        metrics = {} if args.no_eval else card_metrics(args.out, seed=int(meta["seed"]), minutes=CARD_MINUTES)
        write_card(args.out.with_suffix(".md"), meta, load_model(args.out).classes, metrics, keep_notes=True)
        print(f"wrote {args.out.with_suffix('.md')}")
        return 0
    from models.gesture.realtrain import RealDataMissingError

    log = None if args.quiet else print
    trained: list[tuple[TrainResult, dict[str, Any]]] = []
    for i, member in enumerate(config.member_configs()):
        if config.members > 1:
            print(f"member {i + 1}/{config.members} (seed {member.seed})")
        try:
            trained.append(train_network(classes, member, args.data, log))
        except RealDataMissingError as exc:
            print(f"agribot train gesture: {exc}", file=sys.stderr)
            return 2
    facts = [f for _, f in trained]
    meta = {
        "command": reproducing_command(argv),
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        **facts[0],
        "seed": config.seed,
        "config": config.__dict__,
        "real_split": {"train": "UTD-MHAD s1-s5 (all 27 actions)", "evaluation_only": "UTD-MHAD s6-s8, UTKinect"},
        "train_seconds": round(sum(f["train_seconds"] for f in facts), 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip() + f", torch {torch.__version__}",
        "features": [FEATURE_NAMES[i] for i in FEATURE_SETS[config.feature_set]],
    }  # fmt: skip
    if config.members > 1:
        meta["members"] = facts
    save_model(ensemble([r.model for r, _ in trained], meta), args.out)
    for f in facts:
        print(f"seed {f['seed']}: best epoch {f['best_epoch']}/{f['epochs_run']}: val_loss {f['val_loss']:.4f} "
              f"val_acc {f['val_acc']:.4f}")  # fmt: skip
    print(f"wrote {args.out}")
    if not args.no_calibrate:
        meta = _calibrate(args.out, argv, args.real_folds)
    metrics: dict[str, object] = {}
    if not args.no_eval:
        from models.gesture.evaluate import card_metrics

        metrics = card_metrics(args.out, seed=config.seed, minutes=CARD_MINUTES)
    write_card(args.out.with_suffix(".md"), meta, classes, metrics)
    print(f"wrote {args.out.with_suffix('.md')}")
    return 0


def load_plugin(spec: str) -> None:
    """Import a gesture plugin: a ``.py`` file path or an importable module name."""
    import importlib
    import importlib.util

    if spec.endswith(".py"):
        path = Path(spec)
        if not path.is_file():
            raise SystemExit(f"agribot: plugin {spec}: no such file")
        mod_spec = importlib.util.spec_from_file_location(f"agribot_plugin_{path.stem}", path)
        assert mod_spec is not None and mod_spec.loader is not None
        module = importlib.util.module_from_spec(mod_spec)
        sys.modules[mod_spec.name] = module
        mod_spec.loader.exec_module(module)
    else:
        importlib.import_module(spec)


def _extend_main(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    """``--extend``: new output rows on ``--base``, saved to ``--out``, compared side by side."""
    from rich.console import Console
    from rich.table import Table

    from models.gesture.extend import compare, extend
    from models.gesture.lstm import load_model

    con = Console()
    if args.out.resolve() == args.base.resolve():
        con.print(f"agribot train gesture --extend: --out must differ from --base ({args.base})")
        return 2
    try:
        share = {} if args.false_win_share is None else {"false_win_share": args.false_win_share}
        result = extend(load_model(args.base), args.extend, seed=args.seed, **share)
    except ValueError as exc:
        con.print(f"agribot train gesture --extend: {exc}")
        return 2
    result.model.meta["extended"]["command"] = reproducing_command(argv)
    result.model.meta["extended"]["seconds"] = round(result.seconds, 1)
    save_model(result.model, args.out)
    con.print(f"extended {args.base} with {', '.join(args.extend)} in {result.seconds:.1f} s "
              f"(training windows: {result.windows}); wrote {args.out}")  # fmt: skip
    metrics: dict[str, object] = {}
    if not args.no_eval:
        t0 = time.perf_counter()
        fig = compare(str(args.base), str(args.out), seed=args.seed)
        table = Table(title="Base classes, base vs extended weights (same held-out people, clips and streams)")
        for col in ("figure", "base", "extended", "change"):
            table.add_column(col, justify="left" if col == "figure" else "right")
        b, e = fig["base"], fig["extended"]
        rows = [("macro F1 (base classes)", b["macro_f1_base_classes"], e["macro_f1_base_classes"]),
                ("false commands / 10 min", b["false_commands_per_10_min"], e["false_commands_per_10_min"])]
        rows += [(f"detection {c}", v, e["command_detection"][c]) for c, v in b["command_detection"].items()]  # type: ignore[union-attr,index]
        for name, x, y in rows:
            table.add_row(name, f"{x:.3f}", f"{y:.3f}", f"{float(y) - float(x):+.3f}")  # type: ignore[arg-type]
        for c, v in e["new_class_detection"].items():  # type: ignore[union-attr]
            table.add_row(f"detection {c} (new)", "-", f"{v:.3f}", "")
        con.print(table)
        worst = max(abs(float(y) - float(x)) for _, x, y in rows)  # type: ignore[arg-type]
        con.print(f"largest change of a base figure {worst:.3f} -> {'meets' if worst <= 0.01 + 1e-9 else 'MISSES'} "
                  f"<= 0.01 (compared in {time.perf_counter() - t0:.0f} s)")  # fmt: skip
        metrics = {"extension_comparison": fig}
        result.model.meta["extended"]["comparison"] = fig
        save_model(result.model, args.out)
    write_card(args.out.with_suffix(".md"), result.model.meta, result.model.classes, metrics)
    con.print(f"wrote {args.out.with_suffix('.md')}")
    return 0


#: flags that do not change the weights: values
OUTPUT_ONLY_FLAGS = {"--out": 1, "--no-eval": 0, "--quiet": 0, "--json": 1, "--folds-dir": 1}


def train_folds(config: TrainConfig, classes: Sequence[str], streaming_meta: Mapping[str, Any], out_dir: Path,
                held_out: Sequence[int] | None = None, root: str | os.PathLike[str] | None = None,
                log: Callable[[str], None] | None = print) -> dict[int, Path]:  # fmt: skip
    """Train one network per UTD-MHAD training subject in ``held_out`` (default all) without
    that subject's real clips (:mod:`models.gesture.crossfit`), with ``config``; each gets
    ``streaming_meta`` (the calibrated streaming it is streamed with) and ``held_out_subject``
    in its meta and is saved as ``out_dir/fold_s<subject>.pt``. Returns subject -> weights
    path. The synthetic windows are made once per member seed, for every fold; with
    ``config.members`` > 1 each fold is an ensemble of that many networks."""
    from models.gesture.crossfit import fold_subjects
    from models.gesture.real import TRAIN_SUBJECTS
    from models.gesture.realtrain import real_windows

    held_out = TRAIN_SUBJECTS if held_out is None else tuple(held_out)

    for s in held_out:
        fold_subjects(s)
    out_dir.mkdir(parents=True, exist_ok=True)
    nets: dict[int, list[GestureModel]] = {s: [] for s in held_out}
    epochs: dict[int, list[int]] = {s: [] for s in held_out}
    for member in config.member_configs():
        t0 = time.perf_counter()
        synth = synthetic_windows(classes, member)
        if log is not None:
            log(f"{len(synth.labels)} synthetic windows (seed {member.seed}) in {time.perf_counter() - t0:.0f} s")
        for s in held_out:
            t1 = time.perf_counter()
            real = real_windows(tuple(classes), member.seed, member.real_copies, member.stride, root,
                                subjects=fold_subjects(s), **real_view_options(member))
            result = fit(concat_windows(synth, real), member)
            nets[s].append(result.model)
            epochs[s].append(result.best_epoch)
            if log is not None:
                log(f"fold without s{s}: {len(real.labels)} real windows of {fold_subjects(s)}, best epoch "
                    f"{result.best_epoch}/{len(result.history)}, {time.perf_counter() - t1:.0f} s")  # fmt: skip
    paths: dict[int, Path] = {}
    for s in held_out:
        meta = {"held_out_subject": s, "real_train_subjects": list(fold_subjects(s)),
                "config": dict(config.__dict__), "seed": config.seed,
                "best_epoch": epochs[s][0] if len(epochs[s]) == 1 else epochs[s],
                "streaming": copy.deepcopy(dict(streaming_meta))}  # fmt: skip
        paths[s] = out_dir / f"fold_s{s}.pt"
        save_model(ensemble(nets[s], meta), paths[s])
    return paths


def _cross_subject_main(args: argparse.Namespace, config: TrainConfig, classes: tuple[str, ...],
                        argv: Sequence[str] | None) -> int:
    """``--cross-subject``: :mod:`models.gesture.crossfit` with this recipe and ``--out``'s streaming."""
    import tempfile

    from agribot.output import write_json
    from models.gesture import crossfit
    from models.gesture.lstm import load_model
    from models.gesture.real import TRAIN_SUBJECTS
    from models.gesture.realtrain import RealDataMissingError

    if config.real_copies <= 0:
        print("agribot train gesture --cross-subject: needs real training clips (--real-copies >= 1)", file=sys.stderr)
        return 2
    held = tuple(args.held_out) if args.held_out else TRAIN_SUBJECTS
    try:
        for s in held:
            crossfit.fold_subjects(s)  # s6-s8 refused before any training
    except ValueError as exc:
        print(f"agribot train gesture --cross-subject: {exc}", file=sys.stderr)
        return 2
    streaming = load_model(args.out).meta.get("streaming", {})
    if not streaming:
        print(f"agribot train gesture --cross-subject: {args.out} has no calibrated streaming; "
              f"the folds use the plain hysteresis", file=sys.stderr)  # fmt: skip
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="agribot-folds-") as tmp:
        folds_dir = args.folds_dir or Path(tmp)
        log = None if args.quiet else print
        try:
            if args.reuse_folds:
                folds = _existing_folds(args.folds_dir, held)
            else:
                folds = train_folds(config, classes, streaming, folds_dir, held, args.data, log)
        except (RealDataMissingError, FileNotFoundError) as exc:
            print(f"agribot train gesture --cross-subject: {exc}", file=sys.stderr)
            return 2
        figures = crossfit.report(crossfit.subject_figures(folds, args.data))
        if args.margins:
            figures["margin_curve"] = crossfit.report_curve(crossfit.margin_curve(folds, args.margins, args.data))
    figures.update({"command": reproducing_command(argv), "streaming_of": str(args.out),
                    "seconds": round(time.perf_counter() - t0, 1)})  # fmt: skip
    if args.json is not None:
        write_json(args.json, figures)
        print(f"wrote {args.json}")
    return 0


def reproducing_command(argv: Sequence[str] | None) -> str:
    """The ``agribot train gesture`` command line that made these weights, for the model card:
    ``argv`` (default ``sys.argv[1:]``) without the flags that only say where to write or what
    to print (:data:`OUTPUT_ONLY_FLAGS`), so the card of a file trained elsewhere and copied into
    place still names the command that reproduces it."""
    args, out, i = list(argv if argv is not None else sys.argv[1:]), [], 0
    while i < len(args):
        flag = args[i].split("=", 1)[0]
        if flag in OUTPUT_ONLY_FLAGS:
            i += 1 + (OUTPUT_ONLY_FLAGS[flag] if "=" not in args[i] else 0)
            continue
        out.append(args[i])
        i += 1
    return " ".join(["agribot train gesture", *out])


def _existing_folds(folder: Path | None, held: Sequence[int]) -> dict[int, Path]:
    """``--reuse-folds``: the fold weights ``folder/fold_s<N>.pt`` of the held-out subjects;
    :class:`FileNotFoundError` naming the missing ones (or the missing ``--folds-dir``)."""
    if folder is None:
        raise FileNotFoundError("--reuse-folds needs --folds-dir DIR, the folder of an earlier --cross-subject run")
    paths = {s: folder / f"fold_s{s}.pt" for s in held}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"no fold weights {', '.join(missing)} (train them: --cross-subject --folds-dir "
                                f"{folder} without --reuse-folds)")  # fmt: skip
    return paths


def load_folds(folder: Path) -> dict[int, GestureModel]:
    """The subject-wise folds ``folder/fold_s<N>.pt`` of every training subject (subject -> model);
    :class:`FileNotFoundError` naming the missing ones."""
    from models.gesture.lstm import load_model
    from models.gesture.real import TRAIN_SUBJECTS

    paths = {s: folder / f"fold_s{s}.pt" for s in TRAIN_SUBJECTS}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"--real-folds: no fold weights {', '.join(missing)} (make them with agribot "
                                f"train gesture --cross-subject --folds-dir {folder} and this recipe)")  # fmt: skip
    return {s: load_model(p) for s, p in paths.items()}


def _calibrate(out: Path, argv: Sequence[str] | None, real_folds: Path | None = None) -> dict:
    """Calibrate the streaming hysteresis of the weights at ``out`` on training subjects (the real
    clips through ``real_folds``' subject-wise folds, if given); store it in their
    ``meta["streaming"]``; returns the new meta."""
    from models.gesture.calibrate import calibrate
    from models.gesture.lstm import load_model

    t0 = time.perf_counter()
    folds = load_folds(real_folds) if real_folds is not None else None
    model = load_model(out)  # as the recogniser will read it (float32 statistics): --calibrate-only gives the same
    streaming = calibrate(model, int(model.meta["seed"]), int(model.meta["config"]["subjects"]), real_folds=folds)
    streaming["command"] = reproducing_command(argv)
    model.meta["streaming"] = streaming
    save_model(model, out)
    chosen = streaming["calibration"]["chosen"]  # type: ignore[index]
    print(f"calibrated in {time.perf_counter() - t0:.0f} s: beyond {streaming['far_m']} m "
          f"{streaming['far_agree']} agreeing windows, margin {streaming['margin']}: calibration false commands "
          f"{chosen['false_per_10_min']:.2f}/10 min, detection {chosen['detection']:.3f}; wrote {out}")  # fmt: skip
    return model.meta


def _ensemble_lines(meta: dict) -> list[str]:
    """The model card's line on an ensemble's members (none for one network)."""
    members = meta.get("members")
    if not members:
        return []
    seeds = ", ".join(str(m["seed"]) for m in members)
    epochs = ", ".join(str(m["best_epoch"]) for m in members)
    acc = ", ".join(f"{m['val_acc']:.3f}" for m in members)
    return [f"- Ensemble of {len(members)} networks of this recipe, trained with seeds {seeds} (each its own "
            f"synthetic people, real views, initial weights and batches; `--members`): the class probability is "
            f"their mean (`models/gesture/lstm.py`: `GestureEnsemble`). Best epochs {epochs}; validation accuracy "
            f"{acc}; the data line below is the first member's."]  # fmt: skip


NOTES_HEADING = "## How these weights were chosen"  # a card's hand-written provenance starts here


def write_card(path: Path, meta: dict, classes: Sequence[str], metrics: dict, keep_notes: bool = False) -> None:
    """The model card beside the weights: classes, data, command, metrics, date. ``keep_notes``
    (the same network re-measured or recalibrated): the existing card's hand-written sections,
    from :data:`NOTES_HEADING` on, are kept after the generated ones; a new training starts a
    new card."""
    notes = ""
    if keep_notes and path.exists():
        old = path.read_text()
        at = old.find("\n" + NOTES_HEADING)
        notes = old[at:].lstrip("\n") if at >= 0 else ""
    cfg = meta["config"]
    lines = [
        "# Gesture recogniser: seed-002 LSTM",
        "",
        f"- Trained: {meta['date']} on {meta['machine']} in {meta['train_seconds']} s "
        f"({meta['epochs_run']} epochs, best {meta['best_epoch']}).",
        f"- Command: `{meta['command'].strip()}` (deterministic for a seed on one CPU).",
        *_ensemble_lines(meta),
        f"- Classes ({len(classes)}): {', '.join(f'`{c}`' for c in classes)}.",
        "- Input: 1 s window at 10 Hz of COCO-17 robot-frame skeletons -> "
        f"{len(meta['features'])} features per sample (feature set `{cfg['feature_set']}`, "
        "`models/gesture/features.py`: seed-002 arm angles + extras).",
        "- Network: LSTM 64-128-64 (tanh), dropout 0.2 after the first two, dense 64-32 ReLU, "
        "softmax; Adam 1e-3, early stopping 20, LR x0.5 after 10, max 500 epochs (seed 002 §2.2.5); "
        f"ours: Gaussian noise σ {cfg.get('input_noise', 0.0):g} on the standardised inputs while training.",
        f"- Data: synthetic (`models/gesture/synth.py`), {cfg['clips_per_class']} clips per "
        f"class from {cfg['subjects']} synthetic subjects (seed {meta['seed']}; class `other` from the "
        "non-command movement library `agribot/sim/nocommand.py`) plus "
        f"{cfg['stream_seconds']:g} s of standing, walking, harvesting and gesticulating streams per 4 subjects, "
        f"windows every {cfg['stride']} samples, balanced"
        + (f"; plus {meta.get('real_windows', 0)} windows of real people: UTD-MHAD subjects s1-s5, all 27 actions "
           f"(a3 right-hand wave, a23 walking, the rest `other`), {cfg.get('real_copies', 0)} random robot's-eye "
           f"views per clip ({cfg.get('real_command_factor', 1)}x for the waves"
           + (f"; each view's arms ({'non-command motion' if cfg.get('real_arm_style_for') == 'other' else 'all'}) "
              f"turned up to ±{cfg.get('real_arm_yaw', 0.0):g}° about the vertical and raised or "
              f"lowered up to ±{cfg.get('real_arm_lift', 0.0):g}° at the side"
              if cfg.get("real_arm_yaw", 0.0) or cfg.get("real_arm_lift", 0.0) else "")
           + (f"; tempo ×{cfg['real_tempo'][0]:g}-{cfg['real_tempo'][1]:g}"
              if tuple(cfg.get("real_tempo", TEMPO_RANGE)) != TEMPO_RANGE else "")
           + "; `models/gesture/realtrain.py`). "
           "Split: UTD-MHAD s6-s8 and all of UTKinect are evaluation only, never trained, calibrated or chosen on"
           if meta.get("real_windows") else "; no real recording was used")
        + f": {meta['windows']} windows ({', '.join(f'{c} {n}' for c, n in meta['class_counts'].items())}). "
        "Validation: 25 % of the subjects.",
        "- Coverage: half the clips 1.2-4.5 m from the robot (hands leave the image: "
        + ("these weights were trained on windows with both shoulders and one elbow seen, the other seen or "
           "hidden low behind foliage" if cfg.get("hidden_arm_windows") else
           "these weights were trained on windows with both shoulders and elbows seen (the recogniser also "
           "reads a window whose one arm hangs hidden low behind foliage)")
        + ", wrists may be missing and are flagged per sample), camera "
        "pitch 0-28°, height 1.0-1.8 m, a third through a wide-angle lens (fx 380-615 px), facing "
        "±70°. Hard negatives in `standing`: hand to the face or head (scratching), reaching "
        "forward to a crate, turning on the spot, carrying, harvesting and loading; the released "
        "tail of a gesture is `standing`."
        + (f" Plus {cfg['hard_negative_clips']} extra `standing` clips each of a hand to the head, a hand to "
           "the face and reaching forward (`--hard-negatives`, training only)."
           if cfg.get("hard_negative_clips") else ""),
        *([f"- Extended (`{meta['extended'].get('command', 'agribot train gesture --extend')}`, "
           f"`models/gesture/extend.py`): the base weights' {len(meta['extended']['base_classes'])} classes frozen, "
           f"new output rows for {', '.join(f'`{c}`' for c in meta['extended']['new_classes'])} fitted on "
           f"{meta['extended']['clips_per_new_class']} synthetic clips each against a replay of "
           f"{meta['extended']['replay_clips_per_class']} clips per base class in "
           f"{meta['extended'].get('seconds', float('nan'))} s; the base's calibration kept. The lines below "
           "describe the base weights."] if meta.get("extended") else []),
        f"- Validation (unseen training-split subjects): loss {meta['val_loss']:.4f}, "
        f"accuracy {meta['val_acc']:.4f}.",
        *_streaming_lines(meta),
        "- Fist: 17 body joints cannot show a hand shape; a fist is the forearm raised in front "
        "and held still (seed 002 Fig. 7b). Holding something in front at chest height looks the same.",
        "",
    ]
    if metrics and "macro_f1" not in metrics:
        lines += ["## Measured by `agribot train gesture --extend` (base vs extended, held-out synthetic people)", "",
                  "```", json.dumps(metrics, indent=2), "```", ""]  # fmt: skip
    elif metrics:
        fc = metrics["false_commands_per_10_min"]["all"]  # type: ignore[index]
        target = metrics["false_command_target_per_10_min"]
        people = metrics.get("false_command_people_per_kind", 1)
        att = metrics.get("attempts_obeyed_3s", {})
        real = metrics.get("real_people", {})
        if att:
            lines += ["- Command attempts (held 2 s, held-out people, default camera) obeyed within 3 s, of the "
                      "attempts whose gesture was in the image: lowest command "
                      + ", ".join(f"{r['min']} facing {f}°" for f, r in att.items())  # type: ignore[union-attr]
                      + " (targets 0.95 facing the robot, 0.85 at ±45°); in view "
                      + ", ".join(f"{r.get('in_view', 1.0)}" for r in att.values())  # type: ignore[union-attr]
                      + " of attempts; lowest over all attempts "
                      + ", ".join(f"{r.get('min_all', r['min'])}" for r in att.values())  # type: ignore[union-attr]
                      + "."]  # fmt: skip
        if real:
            lines += [f"- Real people (evaluation only: UTD-MHAD s6-s8, UTKinect; 3 m ahead, facing the robot): "
                      f"commands fired {real['commands_fired']} (target 0.90); false commands per minute of "
                      f"non-command motion {real['false_per_min']} (target UTD-MHAD <= 0.5; navigate/return "
                      f"{real['false_per_min_by_command_utd_mhad']}, each <= 0.1)."]  # fmt: skip
        merged = metrics.get("macro_f1_commands_vs_no_command")
        lines += [f"- Macro F1 {metrics['macro_f1']} (target 0.95"
                  + (f"; {merged} with standing, walking and other merged into one no-command class" if merged else "")
                  + "); false commands per 10 simulated minutes "
                  f"of standing/walking/harvesting/gesticulating ({people} unseen people x "
                  f"{metrics['false_command_minutes_per_kind'] / people:g} min per kind) {fc} (target <= {target}: "
                  f"{'meets' if fc <= target else 'MISSES'}); commands detected on held-out gesture clips "
                  f"{metrics.get('command_detection', {}).get('all', float('nan'))}.", ""]  # fmt: skip
        lines += ["## Measured by `agribot eval gesture` (held-out synthetic subjects)", "",
                  "```", json.dumps(metrics, indent=2), "```", ""]  # fmt: skip
    if notes:
        lines += [notes.rstrip("\n"), ""]
    path.write_text("\n".join(lines))


def _very_far_words(s: dict) -> str:
    """The calibrated very-far tier in words ("" when none)."""
    vm = float(s.get("very_far_m", math.inf))
    return f" and beyond {vm:g} m {s['very_far_agree']}" if math.isfinite(vm) else ""


def _streaming_lines(meta: dict) -> list[str]:
    s = meta.get("streaming")
    if not s:
        return ["- Streaming: not calibrated (4 agreeing windows at every distance)."]
    c = s["calibration"]
    s3 = c.get("stage3", c["chosen"])  # the swing check's stage (a calibration before stage 4 ends there)
    return [f"- Streaming (calibrated by `{s['command'].strip()}`, `models/gesture/calibrate.py`, on training "
            f"subjects only: {c['streams_per_kind']} x {c['seconds']:g} s streams per kind and "
            f"{c['clips_per_class']} clips per command): beyond {s['far_m']:g} m a label needs {s['far_agree']} "
            f"agreeing windows (4 nearer){_very_far_words(s)}, a window votes for the likeliest non-command class "
            f"(standing, walking, other) unless its top command beats it by {s['margin']:g} in probability; "
            f"calibration false commands {c['plain']['false_per_10_min']:.2f} -> "
            f"{c['chosen']['false_per_10_min']:.2f} per 10 min, detection {c['plain']['detection']:.3f} -> "
            f"{c['chosen']['detection']:.3f} (budget {c['detection_budget']:g}"
            + (f", plus {c['very_far_budget']:g} for the very-far tier" if "very_far_budget" in c else "") + ")"
            + (f"; a window votes for a wave only when that wrist reversed its sideways motion at least twice "
               f"by {s['swing_amplitude']:g} shoulder widths in the last {SWING_WINDOW_S:g} s (swing check, "
               f"`models/gesture/swing.py`; stage 3 "
               f"chose it and the margin on synthetic false commands per 10 min plus real ones per minute: "
               f"{c['stage2']['synthetic_false_per_10_min']:.2f} + {c['stage2']['real_false_per_min']:.2f} -> "
               f"{s3['synthetic_false_per_10_min']:.2f} + {s3['real_false_per_min']:.2f})"
               if s.get("swing_amplitude") and "stage2" in c else "")
            + (f"; where that wrist is out of the image its elbow must reverse twice by {s['swing_elbow']:g} "
               f"shoulder widths (stage 4, the same rule: {s3['synthetic_false_per_10_min']:.2f} + "
               f"{s3['real_false_per_min']:.2f} -> {c['chosen']['synthetic_false_per_10_min']:.2f} + "
               f"{c['chosen']['real_false_per_min']:.2f})" if s.get("swing_elbow") and "stage3" in c else "")
            + (f"; a new label needs {s['agree_share']:g} of the last k windows (a k-of-n vote), not k in a row"
               if s.get("agree_share", 1.0) < 1.0 else "") + "."]


if __name__ == "__main__":
    raise SystemExit(main())
