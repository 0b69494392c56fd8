"""``agribot eval gesture``: the shipped LSTM and six baselines on unseen synthetic people,
false commands in long idle/walk/harvest streams, and the sim-to-real check.

Figures printed (and written with ``--json PATH``):

1. per-class precision, recall and F1 of the LSTM on held-out synthetic subjects at the
   default perception noise and the default camera (windows whose arms are unreadable are
   not classified: the recogniser gives no gesture; their share is reported as coverage);
2. a seed-002 Table 2 style summary (macro precision, recall, F1) for LR, LDA, KNN, CART,
   NB, SVM (trained on the same training windows, regenerated from the model card's seed)
   and the LSTM, plus the feature ablation (seed-002 angles only vs. our full set, LR);
3. false commands per 10 simulated minutes while a worker stands, walks or harvests,
   streamed through :class:`NeuralGestureRecogniser` and the runtime's command gate
   (:class:`agribot.commands.CommandGateFilter` with the mission defaults), and the share of
   held-out gesture clips whose command that gate fires (the cost of suppressing false ones);
4. accuracy and confusion matrix on the real recordings (skipped when the folder is absent).
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table
from sklearn.metrics import confusion_matrix, precision_recall_fscore_support

from agribot.commands import CommandGateFilter
from agribot.gestures import default_command_map
from agribot.mission import Camera, CommandGate, Perception
from agribot.recognisers.base import Estimate
from agribot.recognisers.gesture import DEFAULT_WEIGHTS, NeuralGestureRecogniser, window_distance
from models.gesture.baselines import BASELINES, flatten, make_baseline
from models.gesture.features import ARM_CHAIN, FEATURE_SETS, RATE_HZ, WINDOW_SAMPLES
from models.gesture.lstm import load_model
from models.gesture.synth import (
    ATTEMPT_HOLD_S,
    LEAD_IN_S,
    OBEY_WITHIN_S,
    STREAM_KINDS,
    build_windows,
    idle_stream,
    sample_subject,
)

SEED_002_TABLE_2 = {  # precision, recall, F1 as published (seed 002 Table 2)
    "LR": (0.866, 0.863, 0.862), "LDA": (0.9135, 0.883, 0.879), "KNN": (0.871, 0.842, 0.838),
    "CART": (0.765, 0.698, 0.686), "NB": (0.108, 0.328, 0.162), "SVM": (0.871, 0.842, 0.838),
    "LSTM": (0.912, 0.95, 0.90),
}  # fmt: skip
TARGET_MACRO_F1 = 0.95
TARGET_FALSE_PER_10_MIN = 0.5  # issue 15 (was 1.0 before it)


#: The command gate used to count false commands: the mission ``command_gate`` defaults.
Gate = CommandGate


def count_commands(estimates: Sequence[Estimate | None], times: Sequence[float],
                   command_map: dict[str, str], gate: CommandGate) -> list[tuple[float, str]]:  # fmt: skip
    """(time, gesture) of every command the runtime's gate (:class:`CommandGateFilter`) fires
    on this estimate stream of one person."""
    flt = CommandGateFilter(gate, command_map)
    fired = []
    for est, t in zip(estimates, times, strict=True):
        ev = flt.update(0, est, float(t))
        if ev is not None:
            fired.append((float(t), ev.gesture))
    return fired


FALSE_COMMAND_BANDS_M = ((0.0, 3.0), (3.0, 6.0), (6.0, 99.0))  # distance bands of the breakdown [m]
STREAMS_PER_KIND = 4  # people per idle stream kind in the false-command count


def false_command_rate(recogniser: NeuralGestureRecogniser, minutes: float, seed: int,
                       gate: CommandGate | None = None,
                       streams: int = STREAMS_PER_KIND) -> dict[str, object]:  # fmt: skip
    """False commands per 10 simulated minutes for each stream kind (and all together).

    Each kind (:data:`STREAM_KINDS`) is ``streams`` people (drawn from their own random
    streams, never used in training or calibration) of ``minutes`` each: person ``j`` of kind ``i`` is
    :func:`sample_subject` of ``[seed, 4, i]`` (j = 0) or ``[seed, 4, i, j]`` and their stream
    ``[seed, 3, i]`` / ``[seed, 3, i, j]``. One person per kind is a noisy estimate: a worker
    whose reach looks like "come" sends it every few minutes. Also returned: ``"fired"``, every
    false command as (kind, person, time [s], gesture, distance [m]) and ``"by_distance"``, the
    false commands in each :data:`FALSE_COMMAND_BANDS_M` band.
    """
    gate = gate or CommandGate()
    cmap = default_command_map()
    out: dict[str, object] = {}
    fired_all: list[tuple[str, int, float, str, float]] = []
    for i, kind in enumerate(STREAM_KINDS):
        n = 0
        for j in range(streams):
            tail = [i] if j == 0 else [i, j]  # person 0 keeps the one-person eval's draws
            rng = np.random.default_rng([seed, 3, *tail])
            subject = sample_subject(np.random.default_rng([seed, 4, *tail]))
            times, frames, _ = idle_stream(kind, 60.0 * minutes, rng, subject)
            tid = 1000 + 100 * i + j
            recogniser.forget(tid)
            ests = [recogniser.update(tid, float(t), f) for t, f in zip(times, frames, strict=True)]
            recogniser.forget(tid)
            for t, g in count_commands(ests, list(times), cmap, gate):
                k = round(t * 10.0)
                d = float(window_distance(frames[None, max(0, k - WINDOW_SAMPLES + 1):k + 1])[0])
                fired_all.append((kind, j, round(t, 1), g, round(d, 2)))
                n += 1
        out[kind] = 10.0 * n / (minutes * streams)
    out["all"] = 10.0 * len(fired_all) / (minutes * streams * len(STREAM_KINDS))
    out["minutes"] = minutes * streams * len(STREAM_KINDS)
    out["by_distance"] = {_band_name(lo, hi): sum(_band(f[4]) == _band_name(lo, hi) for f in fired_all)
                          for lo, hi in FALSE_COMMAND_BANDS_M}  # fmt: skip
    out["fired"] = fired_all
    return out


def command_detection(recogniser: NeuralGestureRecogniser, seed: int, clips_per_class: int = 40,
                      gate: CommandGate | None = None, n_subjects: int = 20) -> dict[str, float]:  # fmt: skip
    """Share of held-out gesture clips (test-split subjects, default sensor) whose command the
    runtime's gate fires, per command class and overall, and the share firing another command.

    Each clip (idle -> gesture held 0.8-3 s -> idle) is streamed through ``recogniser`` and
    :class:`CommandGateFilter` after a ``LEAD_IN_S`` lead-in (its first frame repeated).
    """
    from models.gesture.synth import SPLIT_STREAMS, command_clip_frames

    gate = gate or CommandGate()
    cmap = default_command_map()
    stream = SPLIT_STREAMS["test"]
    subjects = [sample_subject(np.random.default_rng([seed, stream, 0, i])) for i in range(n_subjects)]
    hits: dict[str, list[bool]] = {}
    wrong = 0
    for ci, label in enumerate(recogniser.classes):
        if label not in cmap:
            continue
        for k in range(clips_per_class):
            frames = command_clip_frames(label, np.random.default_rng([seed, stream, 11, ci, k]), subjects)
            times = np.arange(len(frames)) / 10.0
            tid = 2000 + ci * clips_per_class + k
            ests = [recogniser.update(tid, float(t), f) for t, f in zip(times, frames, strict=True)]
            recogniser.forget(tid)
            fired = {g for _, g in count_commands(ests, list(times), cmap, gate)}
            hits.setdefault(label, []).append(label in fired)
            wrong += bool(fired - {label})
    out = {c: float(np.mean(v)) for c, v in hits.items()}
    n = sum(len(v) for v in hits.values())
    out["all"] = float(sum(sum(v) for v in hits.values()) / max(n, 1))
    out["wrong_command"] = wrong / max(n, 1)
    return out


TARGET_OBEYED = 0.95
TARGET_OBEYED_TURNED = 0.85  # facing ±45° away


def gesture_in_view(frames: np.ndarray, onset: float, hold_s: float) -> bool:
    """Whether the camera's image held the person's arms through the gesture: every shoulder,
    elbow and wrist inside the image on at least half the frames of the hold (``hold_s`` [s], from
    0.3 s after the ``onset`` [s]). (T, 17, 4) frames at ``RATE_HZ``. A joint outside the image is NaN
    (the simulated pose estimator's convention, :mod:`agribot.sim.camera`); one hidden behind the
    body or a crop is not: it is seen at low confidence and counts as in view, for that is the
    recogniser's to handle. A hand raised above a camera pitched down, or a person half outside
    the image's side, measures the lens, not the recogniser (as the behaviour benchmark's camera
    draw)."""
    start = round((onset + 0.3) * RATE_HZ)
    hold = frames[start:start + round(hold_s * RATE_HZ), list(ARM_CHAIN)]
    if len(hold) == 0:
        return True
    inside = np.isfinite(hold[..., :3]).all(-1).mean(axis=0)  # per joint: share of the hold in the image
    return bool((inside >= 0.5).all())


def attempts_obeyed(recogniser: NeuralGestureRecogniser, seed: int, attempts: int = 40,
                    facing_deg: float = 0.0, gate: CommandGate | None = None,
                    n_subjects: int = 20) -> dict[str, float]:  # fmt: skip
    """Share of command attempts obeyed within :data:`OBEY_WITHIN_S` of their start, per command
    class, over the attempts whose gesture the camera saw (:func:`gesture_in_view`): held-out
    (test-split) people hold each gesture :data:`ATTEMPT_HOLD_S`, facing the robot turned by
    ``facing_deg`` (alternately to either side), at the default sensor (1.7 m, pitched 20° down:
    a hand raised near it leaves the image). ``min``: the lowest command; ``wrong_command``:
    share of attempts on which another command fires; ``in_view``: the share of attempts whose
    gesture was in view; ``min_all``: the lowest command over all attempts, the ones out of view
    counted as missed. Random streams ``[seed, 2, 12, class, k]`` (apart from
    :func:`command_detection`'s)."""
    from models.gesture.synth import SPLIT_STREAMS, command_attempt

    gate = gate or CommandGate()
    cmap = default_command_map()
    stream = SPLIT_STREAMS["test"]
    subjects = [sample_subject(np.random.default_rng([seed, stream, 0, i])) for i in range(n_subjects)]
    out: dict[str, float] = {}
    every: list[float] = []
    wrong = n = seen_n = 0
    for ci, label in enumerate(recogniser.classes):
        if label not in cmap:
            continue
        hits = hits_seen = seen = 0
        for k in range(attempts):
            facing = facing_deg if k % 2 == 0 else -facing_deg
            frames, onset = command_attempt(label, np.random.default_rng([seed, stream, 12, ci, k]), subjects,
                                            ATTEMPT_HOLD_S, facing)  # fmt: skip
            times = np.arange(len(frames)) / 10.0
            tid = 3000 + ci * attempts + k
            ests = [recogniser.update(tid, float(t), f) for t, f in zip(times, frames, strict=True)]
            recogniser.forget(tid)
            fired = count_commands(ests, list(times), cmap, gate)
            hit = any(g == label and t - onset <= OBEY_WITHIN_S + 1e-9 for t, g in fired)
            in_view = gesture_in_view(frames, onset, ATTEMPT_HOLD_S)
            hits += hit
            seen += in_view
            hits_seen += hit and in_view
            wrong += any(g != label for _, g in fired)
            n += 1
        seen_n += seen
        out[label] = hits_seen / seen if seen else float("nan")
        every.append(hits / attempts)
    out["min"] = min((v for c, v in out.items() if c in cmap and np.isfinite(v)), default=float("nan"))
    out["wrong_command"] = wrong / max(n, 1)
    out["in_view"] = seen_n / max(n, 1)
    out["min_all"] = min(every, default=float("nan"))
    return out


def merged_idle_f1(classes: Sequence[str], y: np.ndarray, pred: np.ndarray) -> tuple[float, dict[str, float]]:
    """Macro F1 with every non-command class (standing, walking, other) merged into one
    "no command" class: a command recogniser's figure, blind to standing vs other motion.
    Returns (macro F1, per merged class F1)."""
    from agribot.gestures import IDLE_CLASSES

    names = [c for c in classes if c not in IDLE_CLASSES] + ["(no command)"]
    to = np.array([names.index(c) if c not in IDLE_CLASSES else len(names) - 1 for c in classes])
    f1 = _prf(to[y], to[pred], len(names))[2]
    return float(f1.mean()), {n: round(float(v), 4) for n, v in zip(names, f1, strict=True)}


def _prf(y: np.ndarray, p: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pr, rc, f1, _ = precision_recall_fscore_support(y, p, labels=list(range(n)), zero_division=0)
    return pr, rc, f1


def card_metrics(weights: Path, seed: int = 0, clips_per_class: int = 40,
                 minutes: float = 10.0) -> dict[str, object]:  # fmt: skip
    """The LSTM's held-out figures for the model card (no baselines, no real data)."""
    model = load_model(weights)
    test = build_windows(model.classes, clips_per_class, seed, "test", 20, 2,
                         Perception(), Camera(), balance=False)  # fmt: skip
    pred = model.probabilities(test.features).argmax(-1)
    pr, rc, f1 = _prf(test.labels, pred, len(model.classes))
    rec = NeuralGestureRecogniser(weights)
    fcr = false_command_rate(rec, minutes, seed)
    det = command_detection(rec, seed, clips_per_class)
    attempts = {f"{f:g}": attempts_obeyed(rec, seed, clips_per_class, f) for f in (0.0, 45.0)}
    real: dict[str, object] = {}
    from models.gesture.real import EVAL_SUBJECTS, available, command_figures, utd_clips, utkinect_clips

    if available():
        fig = command_figures(rec, utd_clips(None, EVAL_SUBJECTS) + utkinect_clips(None))
        real = {"commands_fired": {c: round(r["fired"], 3) for c, r in fig["commands"].items()},  # type: ignore[attr-defined]
                "false_per_min": {src: round(float(t["per_min"]), 3)  # type: ignore[index]
                                  for src, t in fig["by_source"].items()},  # type: ignore[attr-defined]
                "false_per_min_by_command_utd_mhad": {
                    c: round(v, 3) for c, v in fig["by_source"]["utd_mhad"]["by_command_per_min"].items()},  # type: ignore[index]
                "subjects": "UTD-MHAD s6-s8 (evaluation only), UTKinect (evaluation only)"}  # fmt: skip
    return {
        "test_windows": len(test.labels),
        "macro_precision": round(float(pr.mean()), 4),
        "macro_recall": round(float(rc.mean()), 4),
        "macro_f1": round(float(f1.mean()), 4),
        "macro_f1_commands_vs_no_command": round(merged_idle_f1(model.classes, test.labels, pred)[0], 4),
        "per_class_f1": {c: round(float(v), 4) for c, v in zip(model.classes, f1, strict=True)},
        "false_commands_per_10_min": {k: round(float(fcr[k]), 2) for k in (*STREAM_KINDS, "all")},
        "false_commands_by_distance": fcr["by_distance"],
        "false_command_minutes_per_kind": minutes * STREAMS_PER_KIND,
        "false_command_people_per_kind": STREAMS_PER_KIND,
        "false_command_target_per_10_min": TARGET_FALSE_PER_10_MIN,
        "command_detection": {k: round(v, 3) for k, v in det.items()},
        "attempts_obeyed_3s": {f: {k: round(v, 3) for k, v in r.items()} for f, r in attempts.items()},
        "real_people": real,
        "streaming": {"agree_windows": rec.agree, "far_m": rec.far.far_m, "far_agree": rec.far.far_agree,
                      "very_far_m": rec.far.very_far_m, "very_far_agree": rec.far.very_far_agree,
                      "margin": rec.far.margin, "smoothing_windows": rec.smoothing, "backend": rec.backend,
                      "gate": CommandGate().model_dump()},
    }


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="agribot eval gesture", description=__doc__.splitlines()[0])
    p.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    p.add_argument("--seed", type=int, default=None, help="data seed (default: the model card's)")
    p.add_argument("--clips-per-class", type=int, default=40, help="held-out test clips per class")
    p.add_argument("--train-clips-per-class", type=int, default=None,
                   help="baseline training clips per class (default: as the model was trained)")
    p.add_argument("--minutes", type=float, default=10.0, help="simulated minutes per idle stream (person)")
    p.add_argument("--streams", type=int, default=STREAMS_PER_KIND,
                   help="people (idle streams) per kind: standing, walking, harvest")
    p.add_argument("--data", type=Path, default=None, help="real data folder (default $AGRIBOT_DATA)")
    p.add_argument("--agree", type=int, default=None, help="recogniser hysteresis windows (default: the shipped)")
    p.add_argument("--hold", type=float, default=None, help="command gate hold [s] (default: mission default)")
    p.add_argument("--min-confidence", type=float, default=None, help="command gate confidence (default: mission)")
    p.add_argument("--no-detection", action="store_true", help="skip the command detection on gesture clips")
    p.add_argument("--no-baselines", action="store_true")
    p.add_argument("--no-real", action="store_true")
    p.add_argument("--real", action="store_true",
                   help="only the real-people figures: commands fired per command class and false commands per "
                        "minute per non-command action, on the evaluation-only subjects (UTD-MHAD s6-s8, UTKinect)")
    p.add_argument("--facing", type=float, nargs="+", default=[0.0, 45.0],
                   help="facing angles [deg] for the real-people figures and the synthetic attempts (default 0 45)")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the evaluation; returns 0 (figures are reported, not asserted)."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    con = Console()
    model = load_model(args.weights)
    classes = model.classes
    cfg = model.meta.get("config", {})
    seed = args.seed if args.seed is not None else int(model.meta.get("seed", 0))
    figures: dict[str, object] = {"weights": str(args.weights), "seed": seed}
    t0 = time.perf_counter()
    if args.real:
        rec = NeuralGestureRecogniser(args.weights)
        figures["real_commands"] = real_command_report(con, rec, args.data, args.facing)
        return _finish(con, args, figures, t0)

    test = build_windows(classes, args.clips_per_class, seed, "test", 20, 2, Perception(), Camera(),
                         balance=False)  # fmt: skip
    from models.gesture.features import arms_readable  # noqa: F401  (coverage below)

    pred = model.probabilities(test.features).argmax(-1)
    pr, rc, f1 = _prf(test.labels, pred, len(classes))
    support = np.bincount(test.labels, minlength=len(classes))
    table = Table(title=f"LSTM on held-out synthetic subjects (default noise, {len(test.labels)} windows)")
    for col in ("class", "precision", "recall", "F1", "support"):
        table.add_column(col, justify="left" if col == "class" else "right")
    for c, a, b, f, n in zip(classes, pr, rc, f1, support, strict=True):
        table.add_row(c, f"{a:.3f}", f"{b:.3f}", f"{f:.3f}", str(n))
    table.add_row("macro", f"{pr.mean():.3f}", f"{rc.mean():.3f}", f"{f1.mean():.3f}",
                  str(int(support.sum())), style="bold")  # fmt: skip
    con.print(table)
    verdict = "meets" if f1.mean() >= TARGET_MACRO_F1 else "MISSES"
    con.print(f"macro F1 {f1.mean():.3f} {verdict} the target {TARGET_MACRO_F1} (seed 002 LSTM: 0.90)")
    merged, merged_per = merged_idle_f1(classes, test.labels, pred)
    con.print(f"macro F1 with standing/walking/other merged into one no-command class: {merged:.3f} "
              f"({', '.join(f'{c} {v:.3f}' for c, v in merged_per.items())})")  # fmt: skip
    cm = confusion_matrix(test.labels, pred, labels=list(range(len(classes))))
    _print_confusion(con, "LSTM confusion (rows: truth)", list(classes), list(classes), cm)
    bands = {}
    for lo, hi in ((1.5, 4.0), (4.0, 7.0), (7.0, 10.5)):
        sel = (test.distance >= lo) & (test.distance < hi)
        if sel.any():
            bands[f"{lo}-{hi} m"] = round(float(_prf(test.labels[sel], pred[sel], len(classes))[2].mean()), 4)
    con.print("macro F1 by distance: " + ", ".join(f"{k} {v:.3f}" for k, v in bands.items()))
    figures["lstm"] = {
        "per_class": {c: {"precision": float(a), "recall": float(b), "f1": float(f), "support": int(n)}
                      for c, a, b, f, n in zip(classes, pr, rc, f1, support, strict=True)},
        "macro": {"precision": float(pr.mean()), "recall": float(rc.mean()), "f1": float(f1.mean())},
        "macro_f1_commands_vs_no_command": merged,
        "f1_by_distance": bands,
        "confusion": cm.tolist(),
    }  # fmt: skip

    if not args.no_baselines:
        n_train = args.train_clips_per_class or int(cfg.get("clips_per_class", 150))
        train = build_windows(classes, n_train, seed, "train", int(cfg.get("subjects", 80)),
                              int(cfg.get("stride", 2)),
                              stream_seconds=float(cfg.get("stream_seconds", 0.0)),
                              hard_negative_clips=int(cfg.get("hard_negative_clips", 0)),
                              hidden_low=model.hidden_arm_windows)  # fmt: skip
        summary = Table(title="Seed 002 Table 2 style: macro scores on held-out synthetic subjects")
        for col in ("model", "precision", "recall", "F1", "seed 002 F1", "fit s"):
            summary.add_column(col, justify="left" if col == "model" else "right")
        cols = FEATURE_SETS[model.feature_set]
        xtr, xte = flatten(train.features, cols), flatten(test.features, cols)
        rows: dict[str, dict[str, float]] = {}
        for name in BASELINES:
            t = time.perf_counter()
            clf = make_baseline(name, seed).fit(xtr, train.labels)
            p = clf.predict(xte)
            a, b, f = (float(v.mean()) for v in _prf(test.labels, p, len(classes)))
            rows[name] = {"precision": a, "recall": b, "f1": f, "fit_s": time.perf_counter() - t}
        rows["LSTM"] = {"precision": float(pr.mean()), "recall": float(rc.mean()), "f1": float(f1.mean()),
                        "fit_s": float(model.meta.get("train_seconds", float("nan")))}  # fmt: skip
        for name, r in rows.items():
            summary.add_row(name, f"{r['precision']:.3f}", f"{r['recall']:.3f}", f"{r['f1']:.3f}",
                            f"{SEED_002_TABLE_2[name][2]:.3f}", f"{r['fit_s']:.1f}")  # fmt: skip
        con.print(summary)
        ablation = {}
        for fs in ("seed", "full"):
            c = FEATURE_SETS[fs]
            clf = make_baseline("LR", seed).fit(flatten(train.features, c), train.labels)
            ablation[fs] = float(_prf(test.labels, clf.predict(flatten(test.features, c)), len(classes))[2].mean())
        con.print(f"feature ablation (LR macro F1): seed-002 angles only {ablation['seed']:.3f}, "
                  f"full set {ablation['full']:.3f}")  # fmt: skip
        figures["table2"] = rows
        figures["feature_ablation_lr_f1"] = ablation

    rec = NeuralGestureRecogniser(args.weights, **({"agree": args.agree} if args.agree else {}))
    gate_args = {k: v for k, v in (("hold", args.hold), ("min_confidence", args.min_confidence)) if v is not None}
    gate = CommandGate(**gate_args)
    fcr = false_command_rate(rec, args.minutes, seed, gate, args.streams)
    rates = {k: float(fcr[k]) for k in (*STREAM_KINDS, "all")}  # type: ignore[arg-type]
    verdict = "meets" if rates["all"] <= TARGET_FALSE_PER_10_MIN else "MISSES"
    gate_note = "mission defaults" if not gate_args else ", ".join(f"{k} {v:g}" for k, v in gate_args.items())
    con.print(f"streaming rule: agree {rec.agree}, {rec.far.far_agree} beyond {rec.far.far_m:g} m, "
              f"{rec.far.very_far_agree} beyond {rec.far.very_far_m:g} m, margin over standing {rec.far.margin:g}, "
              f"smoothing {rec.smoothing}; runtime gate, {gate_note}")  # fmt: skip
    ft = Table(title=f"False commands per 10 simulated min ({args.streams} people x {args.minutes:g} min per kind, "
                     f"unseen people)")  # fmt: skip
    for col in ("stream", "per 10 min", *fcr["by_distance"]):  # type: ignore[misc]
        ft.add_column(col, justify="left" if col == "stream" else "right")
    fired = fcr["fired"]
    bands = list(fcr["by_distance"])  # type: ignore[arg-type]
    for k in (*STREAM_KINDS, "all"):
        mine = fired if k == "all" else [f for f in fired if f[0] == k]  # type: ignore[union-attr]
        counts = [sum(1 for f in mine if _band(f[4]) == b) for b in bands]
        ft.add_row(k, f"{rates[k]:.2f}", *map(str, counts), style="bold" if k == "all" else None)
    con.print(ft)
    by_gesture = Counter(f[3] for f in fired)  # type: ignore[union-attr]
    con.print(f"false commands {rates['all']:.2f} per 10 min over {fcr['minutes']:g} min "
              f"({', '.join(f'{g} {n}' for g, n in sorted(by_gesture.items())) or 'none'}) -> {verdict} "
              f"the target <= {TARGET_FALSE_PER_10_MIN}")  # fmt: skip
    figures["false_commands_per_10_min"] = fcr
    figures["streaming"] = {"agree_windows": rec.agree, "far_m": rec.far.far_m, "far_agree": rec.far.far_agree,
                            "very_far_m": rec.far.very_far_m, "very_far_agree": rec.far.very_far_agree,
                            "margin": rec.far.margin, "gate": gate.model_dump()}  # fmt: skip
    if not args.no_detection:
        det = command_detection(rec, seed, args.clips_per_class, gate)
        con.print(f"commands detected on held-out gesture clips ({args.clips_per_class} per command, "
                  f"{LEAD_IN_S:g} s lead-in): " + ", ".join(f"{k} {v:.3f}" for k, v in det.items()))  # fmt: skip
        figures["command_detection"] = det
        figures["attempts_obeyed"] = attempts_table(con, rec, seed, args.clips_per_class, args.facing, gate)

    if not args.no_real:
        from models.gesture.real import NO_GESTURE, available, real_pairs

        if available(args.data):
            figures["real_commands"] = real_command_report(con, rec, args.data, args.facing)

        if not available(args.data):
            con.print("real recordings: folder not found (set --data or AGRIBOT_DATA); skipped")
        else:
            pairs = real_pairs(rec, args.data)
            real_fig = {}
            for source, items in pairs.items():
                if not items:
                    continue
                truth = sorted({t for t, _ in items})
                preds = [*classes, NO_GESTURE]
                m = np.zeros((len(truth), len(preds)), dtype=int)
                for t, p in items:
                    m[truth.index(t), preds.index(p)] += 1
                acc = float(np.mean([t == p for t, p in items]))
                _print_confusion(con, f"real {source}: accuracy {acc:.3f} over {len(items)} windows",
                                 truth, preds, m)  # fmt: skip
                real_fig[source] = {"accuracy": acc, "windows": len(items), "truth": truth,
                                    "predicted": preds, "confusion": m.tolist()}  # fmt: skip
            figures["real"] = real_fig
    return _finish(con, args, figures, t0)


def _finish(con: Console, args: argparse.Namespace, figures: dict[str, object], t0: float) -> int:
    figures["seconds"] = round(time.perf_counter() - t0, 1)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2, default=float))
        con.print(f"wrote {args.json}")
    return 0


def attempts_table(con: Console, rec: NeuralGestureRecogniser, seed: int, attempts: int,
                   facings: Sequence[float], gate: CommandGate | None = None) -> dict[str, object]:  # fmt: skip
    """Print and return :func:`attempts_obeyed` at each facing angle [deg]."""
    out: dict[str, object] = {}
    table = Table(title=f"Command attempts obeyed within {OBEY_WITHIN_S:g} s (held-out people, gesture held "
                        f"{ATTEMPT_HOLD_S:g} s, {attempts} attempts per command; shares of those in view)")  # fmt: skip
    rows = {f: attempts_obeyed(rec, seed, attempts, f, gate) for f in facings}
    table.add_column("command gesture")
    for f in facings:
        table.add_column(f"facing ±{f:g}°" if f else "facing the robot", justify="right")
    for c in next(iter(rows.values())):
        table.add_row(c, *(f"{rows[f][c]:.3f}" for f in facings), style="bold" if c == "min" else None)
    con.print(table)
    for f, r in rows.items():
        target = TARGET_OBEYED if abs(f) < 1e-9 else TARGET_OBEYED_TURNED
        con.print(f"facing {f:g}°: every command >= {target} -> {'meets' if r['min'] >= target else 'MISSES'} "
                  f"(lowest {r['min']:.3f} of the attempts in view); wrong commands {r['wrong_command']:.3f} of "
                  f"attempts (target <= 0.01); {r['in_view']:.2f} of attempts had the gesture in the image "
                  f"(lowest over all attempts, those out of view missed: {r['min_all']:.3f})")  # fmt: skip
        out[f"{f:g}"] = r
    return out


TARGET_REAL_FIRED = 0.90
TARGET_REAL_FALSE_PER_MIN = 0.5
TARGET_REAL_MOVE_PER_MIN = 0.1  # navigate or return, each


def real_command_report(con: Console, rec: NeuralGestureRecogniser, root: Path | None,
                        facings: Sequence[float]) -> dict[str, object]:  # fmt: skip
    """Print and return the real-people command figures (:func:`models.gesture.real.command_figures`)
    at each facing angle, on the evaluation-only subjects; skipped (empty) without the data."""
    from models.gesture.real import EVAL_SUBJECTS, PLACE_M, available, command_figures, utd_clips, utkinect_clips

    if not available(root):
        con.print("real recordings: folder not found (set --data or AGRIBOT_DATA); real-people figures skipped")
        return {}
    out: dict[str, object] = {}
    for facing in facings:
        clips = utd_clips(root, EVAL_SUBJECTS, facing) + utkinect_clips(root, facing)
        fig = command_figures(rec, clips)
        out[f"{facing:g}"] = fig
        where = f"{PLACE_M:g} m ahead, facing the robot" + (f" turned {facing:g}°" if facing else "")
        ct = Table(title=f"Real commands ({where}; UTD-MHAD s6-s8 a3, UTKinect waveHands): share of clips")
        for col in ("command gesture", "clips", "own fires", "wrong fires", "nothing"):
            ct.add_column(col, justify="left" if col == "command gesture" else "right")
        for c, r in fig["commands"].items():  # type: ignore[attr-defined]
            ct.add_row(c, str(int(r["clips"])), f"{r['fired']:.2f}", f"{r['wrong']:.2f}", f"{r['nothing']:.2f}")
        con.print(ct)
        nt = Table(title=f"Real non-command motion ({where}): false commands")
        for col in ("action", "clips", "minutes", "false", "per min", "commands"):
            nt.add_column(col, justify="left" if col in ("action", "commands") else "right")
        for k, r in sorted(fig["non_command"].items(), key=lambda kv: (-kv[1]["per_min"], kv[0])):  # type: ignore[attr-defined]
            by = ", ".join(f"{c} {n}" for c, n in sorted(r["by_command"].items())) or "-"
            nt.add_row(k, str(r["clips"]), f"{r['minutes']:.2f}", str(r["false"]), f"{r['per_min']:.2f}", by)
        con.print(nt)
        for src, tot in fig["by_source"].items():  # type: ignore[attr-defined]
            per = tot["by_command_per_min"]
            move = max(per.get("navigate", 0.0), per.get("return", 0.0))
            con.print(f"{src} non-command motion: {tot['false']} false commands in {tot['minutes']:.1f} min = "
                      f"{tot['per_min']:.2f}/min (" + (", ".join(f"{c} {v:.2f}" for c, v in per.items()) or "none")
                      + ")" + (f" -> {'meets' if tot['per_min'] <= TARGET_REAL_FALSE_PER_MIN else 'MISSES'} <= "
                               f"{TARGET_REAL_FALSE_PER_MIN}/min; navigate/return "
                               f"{'meets' if move <= TARGET_REAL_MOVE_PER_MIN else 'MISSES'} <= "
                               f"{TARGET_REAL_MOVE_PER_MIN}/min" if src == "utd_mhad" else " (no target)"))  # fmt: skip
        low = min((r["fired"] for r in fig["commands"].values()), default=float("nan"))  # type: ignore[attr-defined]
        con.print(f"real commands: lowest share fired {low:.2f} -> "
                  f"{'meets' if low >= TARGET_REAL_FIRED else 'MISSES'} >= {TARGET_REAL_FIRED}"
                  + ("" if not facing else " (the target is for people facing the robot)"))
    return out


def _band_name(lo: float, hi: float) -> str:
    return f"{lo:g}-{hi:g} m" if hi < 99 else f">{lo:g} m"


def _band(d: float) -> str:
    """The :data:`FALSE_COMMAND_BANDS_M` band of distance ``d`` [m] (the last one beyond)."""
    lo, hi = next((b for b in FALSE_COMMAND_BANDS_M if b[0] <= d < b[1]), FALSE_COMMAND_BANDS_M[-1])
    return _band_name(lo, hi)


def _print_confusion(con: Console, title: str, rows: list[str], cols: list[str], m: np.ndarray) -> None:
    short = {c: "".join(w[0] for w in c.strip("()").split("_")) for c in cols}
    table = Table(title=title)
    table.add_column("truth \\ pred")
    for c in cols:
        table.add_column(short[c], justify="right")
    for r, row in zip(rows, m, strict=True):
        table.add_row(r, *(str(v) if v else "." for v in row))
    con.print(table)
    con.print("columns: " + ", ".join(f"{v}={k}" for k, v in short.items()))


if __name__ == "__main__":
    raise SystemExit(main())
