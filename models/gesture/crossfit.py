"""Subject-wise cross-validation of the real-people figures on UTD-MHAD's training subjects.

The shipped network has seen every training subject's real clips, so on those subjects its
real figures are those of people it knows (the calibration's real waves fire on nearly all of
them). This measures the same figures on people the network never saw, without touching the
evaluation-only subjects: for each training subject s (s1-s5, :data:`models.gesture.real.TRAIN_SUBJECTS`),
a network trained with the same recipe (the same synthetic data) on the real clips of the
other training subjects only; s's clips are streamed through it with the calibrated streaming
of the weights (their ``meta["streaming"]``: hysteresis, margin, swing check) and the runtime's
command gate, as :func:`models.gesture.real.command_figures` streams the evaluation subjects
(placed 3 m ahead, facing the robot, 10 Hz). Reported per held-out subject and pooled: the
share of right-hand waves (a3) whose command fires / a wrong command fires / nothing fires,
and false commands per minute of every other action (navigate and return apart).

Settings may be chosen on these figures (they are training subjects); the card's
evaluation-only figures stay blind. Two recipes streamed through one calibration sit at
different points of their own trade-off between waves fired and false commands, so the check
also gives each recipe's operating curve (:func:`margin_curve`: the pooled figures as the
streaming margin over the non-command classes varies, ``--margins``): compare recipes along
their curves, not at one margin chosen for another network. Run by ``agribot train gesture --cross-subject`` (the
training flags give the recipe; the folds are trained by :func:`models.gesture.train.train_folds`,
about 3 minutes per subject here).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from models.gesture.real import TRAIN_SUBJECTS, command_figures, utd_clips

#: The real command the training subjects perform (UTD-MHAD a3).
REAL_COMMAND = "right_hand_wave"


def fold_subjects(held_out: int, subjects: Sequence[int] = TRAIN_SUBJECTS) -> tuple[int, ...]:
    """The training subjects whose real clips train the fold that holds out ``held_out``.
    Raises :class:`ValueError` for a subject that is not a training subject."""
    if held_out not in subjects:
        raise ValueError(f"UTD-MHAD subject {held_out} is not a training subject {tuple(subjects)}; "
                         f"s6-s8 are evaluation only")  # fmt: skip
    return tuple(s for s in subjects if s != held_out)


def subject_figures(folds: Mapping[int, Path], root: str | os.PathLike[str] | None = None,
                    margin: float | None = None) -> dict[int, dict[str, Any]]:  # fmt: skip
    """Each held-out subject's clips through its own fold (:func:`models.gesture.real.command_figures`):
    subject -> {"waves": clips, "fired", "wrong", "nothing" (counts), "minutes", "false",
    "by_command" (false commands by command) of the non-command motion}. ``margin``: the
    streaming margin [probability] instead of the fold's calibrated one (None: as calibrated)."""
    from agribot.recognisers.gesture import FarHysteresis, NeuralGestureRecogniser
    from models.gesture.lstm import load_model

    out: dict[int, dict[str, Any]] = {}
    for s, path in sorted(folds.items()):
        far = None
        if margin is not None:
            far = dataclasses.replace(FarHysteresis.from_meta(load_model(path).meta), margin=float(margin))
        fig = command_figures(NeuralGestureRecogniser(path, far=far), utd_clips(root, (s,)))
        wave = fig["commands"].get(REAL_COMMAND, {"clips": 0, "fired": 0.0, "wrong": 0.0, "nothing": 0.0})
        n = int(wave["clips"])
        total = fig["total"]
        out[s] = {"waves": n, **{k: round(float(wave[k]) * n) for k in ("fired", "wrong", "nothing")},
                  "minutes": float(total["minutes"]), "false": int(total["false"]),
                  "by_command": dict(total["by_command"])}  # fmt: skip
    return out


def pooled(per_subject: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    """Counts summed over the held-out subjects, with the shares and rates: ``fired_share``
    (waves whose command fired), ``wrong_share``, ``nothing_share``, ``false_per_min``, and the
    false commands by command as counts (``by_command``) and per minute (``by_command_per_min``)."""
    rows = list(per_subject.values())
    waves = sum(int(r["waves"]) for r in rows)
    minutes = sum(float(r["minutes"]) for r in rows)
    by: dict[str, int] = {}
    for r in rows:
        for c, n in r["by_command"].items():
            by[c] = by.get(c, 0) + int(n)
    out: dict[str, Any] = {"waves": waves, "minutes": minutes, "false": sum(int(r["false"]) for r in rows)}
    for k in ("fired", "wrong", "nothing"):
        out[k] = sum(int(r[k]) for r in rows)
        out[f"{k}_share"] = out[k] / waves if waves else float("nan")
    out["false_per_min"] = out["false"] / minutes if minutes else float("nan")
    out["by_command"] = dict(sorted(by.items()))
    out["by_command_per_min"] = {c: n / minutes for c, n in sorted(by.items())} if minutes else {}
    return out


def report(per_subject: Mapping[int, Mapping[str, Any]],
           print_fn: Callable[[Any], None] | None = None) -> dict[str, Any]:  # fmt: skip
    """Print the per-subject and pooled table (rich); returns the figures as JSON-ready data."""
    from rich.console import Console
    from rich.table import Table

    total = pooled(per_subject)
    table = Table(title="Real people the network never saw (UTD-MHAD training subjects, each held out of its own "
                        "fold's training; 3 m ahead, facing the robot): right-hand waves (a3) whose command fired, "
                        "a wrong one, none, share fired; minutes of every other action, the false commands in them, "
                        "per minute, and navigate / return per minute")  # fmt: skip
    for col in ("out", "waves", "fired", "wrong", "none", "share", "min", "false", "/min", "nav", "ret"):
        table.add_column(col, justify="left" if col == "out" else "right")

    def row(name: str, r: Mapping[str, Any], style: str | None = None) -> None:
        n, m = int(r["waves"]), float(r["minutes"])
        by = r["by_command"]
        table.add_row(name, str(n), str(r["fired"]), str(r["wrong"]), str(r["nothing"]),
                      f"{int(r['fired']) / n:.2f}" if n else "-", f"{m:.2f}", str(r["false"]),
                      f"{int(r['false']) / m:.2f}" if m else "-",
                      *(f"{by.get(c, 0) / m:.2f}" if m else "-" for c in ("navigate", "return")),
                      style=style)  # fmt: skip

    for s, r in sorted(per_subject.items()):
        row(f"s{s}", r)
    row("all", total, style="bold")
    (print_fn or Console().print)(table)
    return {"per_subject": {f"s{s}": dict(r) for s, r in sorted(per_subject.items())}, "pooled": total,
            "protocol": "each subject's UTD-MHAD clips through a network trained without them, the weights' "
                        "calibrated streaming and the mission's command gate"}  # fmt: skip


def margin_curve(folds: Mapping[int, Path], margins: Sequence[float],
                 root: str | os.PathLike[str] | None = None) -> dict[float, dict[str, Any]]:  # fmt: skip
    """The recipe's operating curve: margin -> :func:`pooled` figures of :func:`subject_figures`
    streamed with that margin (everything else of the folds' streaming as calibrated)."""
    return {float(m): pooled(subject_figures(folds, root, margin=float(m))) for m in margins}


def report_curve(curve: Mapping[float, Mapping[str, Any]],
                 print_fn: Callable[[Any], None] | None = None) -> dict[str, Any]:  # fmt: skip
    """Print the operating curve (rich table, one row per margin); returns it as JSON-ready data."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title="Operating curve of this recipe on the held-out training subjects: waves fired and false "
                        "commands as the streaming margin over the non-command classes varies")  # fmt: skip
    for col in ("margin", "waves", "fired", "share", "min", "false", "/min", "nav", "ret"):
        table.add_column(col, justify="right")
    for m, r in sorted(curve.items()):
        n, mins, by = int(r["waves"]), float(r["minutes"]), r["by_command"]
        table.add_row(f"{m:g}", str(n), str(r["fired"]), f"{r['fired_share']:.2f}" if n else "-", f"{mins:.2f}",
                      str(r["false"]), f"{r['false_per_min']:.2f}" if mins else "-",
                      *(f"{by.get(c, 0) / mins:.2f}" if mins else "-" for c in ("navigate", "return")))  # fmt: skip
    (print_fn or Console().print)(table)
    return {f"{m:g}": dict(r) for m, r in sorted(curve.items())}
