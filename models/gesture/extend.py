"""``agribot train gesture --extend NEW ...``: add gesture classes to trained weights in minutes.

Retraining the whole LSTM for one new gesture takes a quarter of an hour and moves every
shipped class's figures. Extending does not: the network's LSTM and dense layers and the
output rows of its classes stay exactly as they are, so every existing class keeps its logit
for every window; only one new output row per new class (32 weights and a bias on the last
hidden layer's ReLU features) is fitted, by full-batch Adam on

- windows of each new class: ``clips`` synthetic clips of its registered motion
  (:func:`models.gesture.synth.build_windows`, training subjects, random sensor), and
- a replay set of every existing class (``replay_clips`` clips each, plus idle streams), so
  the new row learns to stay low where the old classes live,

class-balanced cross-entropy over all classes with the old rows frozen; then each new row's
bias is lowered until it wins at most ``FALSE_WIN_SHARE`` of the other classes' training
windows (so the new class does not add false commands). An ensemble (``--members``) has each
member grown so, on the same windows. The streaming calibration of the base
weights (hysteresis, margin) is kept. The old classes can only lose
a window where the new class now wins it, which :func:`compare` measures: macro F1 over the
old classes on held-out people, command detection and false commands per 10 min, base and
extended side by side on the same clips and streams.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from agribot.gestures import GESTURES
from models.gesture.lstm import GestureLSTM, GestureModel, ensemble
from models.gesture.synth import build_windows

STEPS = 400  # full-batch Adam steps for the new rows
LR = 0.05
#: After fitting, each new row's bias is lowered until the new class wins at most this share of
#: the training windows of the *other* classes (replayed commands, standing, walking and the
#: non-command library): a new row that wins a sliver of everyday motion fires false commands all
#: day. Measured with a toy hands-on-head gesture (README "Adding a gesture"): share 0.01 -> it
#: never fires; 0.02 -> detection 0.45, false commands 1.25 -> 2.5 per 10 min; >= 0.05 (no
#: lowering) -> 0.55 and 3.75.
FALSE_WIN_SHARE = 0.02


@dataclass(frozen=True)
class ExtendResult:
    """The extended model, its training windows per class and the seconds it took."""

    model: GestureModel
    windows: dict[str, int]
    seconds: float


@torch.inference_mode()
def hidden_features(model: GestureModel, feats: np.ndarray, batch: int = 4096) -> np.ndarray:
    """The last hidden layer (after its ReLU) for each window. (N, T, F_all) -> (N, H). One
    network only: an ensemble's members each have their own (:meth:`GestureModel.members`)."""
    if len(model.members()) > 1:
        raise ValueError("hidden_features reads one network; take an ensemble's members() one by one")
    net = model.net
    net.eval()
    out = []
    for i in range(0, len(feats), batch):
        x = torch.from_numpy(model.standardise(feats[i:i + batch]))
        h, _ = net.lstm1(x)
        h, _ = net.lstm2(h)
        h, _ = net.lstm3(h)
        out.append(net.head[:-1](h[:, -1]).numpy())
    return np.concatenate(out) if out else np.empty((0, net.head[-1].in_features), np.float32)


def extend(base: GestureModel, new_classes: Sequence[str], seed: int = 0, clips: int = 150,
           replay_clips: int = 40, subjects: int = 40, steps: int = STEPS,
           false_win_share: float = FALSE_WIN_SHARE) -> ExtendResult:  # fmt: skip
    """``base`` with one output row more per class of ``new_classes`` (module docstring).

    Raises ``ValueError`` for a class that is unregistered, has no motion, or is already one
    of the base's classes. Deterministic for a seed.
    """
    t0 = time.perf_counter()
    new = tuple(new_classes)
    for c in new:
        if c not in GESTURES:
            raise ValueError(f"unknown gesture {c!r}: register it first (docs/adding_a_gesture.md)")
        if c in base.classes:
            raise ValueError(f"gesture {c!r} is already a class of these weights")
        if GESTURES[c].motion is None:
            raise ValueError(f"gesture {c!r} has no synthesised motion to train its row on")
    classes = (*base.classes, *new)
    hidden = base.hidden_arm_windows  # windows read as the base was trained on them
    fresh = build_windows(new, clips, seed, "train", subjects, 2, balance=False, hidden_low=hidden)
    replay = build_windows(base.classes, replay_clips, seed + 1, "train", subjects, 2, balance=False,
                           stream_seconds=60.0, hidden_low=hidden)  # fmt: skip
    y = np.concatenate([replay.labels, fresh.labels + len(base.classes)])
    counts = np.bincount(y, minlength=len(classes)).astype(np.float64)
    missing = [c for c, n in zip(classes, counts, strict=True) if n == 0 and c in new]
    if missing:
        raise ValueError(f"no readable training window of {missing}: can the camera see the movement?")
    weight = torch.tensor(np.where(counts > 0, counts.sum() / np.maximum(counts, 1) / len(classes), 0.0),
                          dtype=torch.float32)  # fmt: skip
    yt = torch.from_numpy(y.astype(np.int64))
    grown, losses, shifts = [], [], []
    for member in base.members():  # an ensemble: each member gets its own new rows on the same windows
        h = np.concatenate([hidden_features(member, replay.features), hidden_features(member, fresh.features)])
        net, loss, shift = _new_rows(member.net, torch.from_numpy(h.astype(np.float32)), yt, weight, len(new),
                                     seed, steps, false_win_share)  # fmt: skip
        grown.append(GestureModel(net, classes, base.feature_set, member.mean, member.std, {}))
        losses.append(round(loss, 4))
        shifts.append([round(float(x), 4) for x in shift])
    meta = copy.deepcopy(base.meta)
    meta["extended"] = {"base_classes": list(base.classes), "new_classes": list(new), "seed": seed,
                        "clips_per_new_class": clips, "replay_clips_per_class": replay_clips, "steps": steps,
                        "final_loss": losses[0] if len(losses) == 1 else losses, "false_win_share": false_win_share,
                        "bias_shifts": shifts[0] if len(shifts) == 1 else shifts}  # fmt: skip
    windows = {c: int(n) for c, n in zip(classes, counts, strict=True)}
    return ExtendResult(ensemble(grown, meta), windows, time.perf_counter() - t0)


def _new_rows(base: GestureLSTM, ht: torch.Tensor, yt: torch.Tensor, weight: torch.Tensor, n_new: int, seed: int,
              steps: int, false_win_share: float) -> tuple[GestureLSTM, float, np.ndarray]:  # fmt: skip
    """One network with ``n_new`` output rows more, fitted on its last hidden layer's features
    ``ht`` (N, H) of windows labelled ``yt`` (N,) with class weights ``weight``; the old rows
    frozen, each new row's bias then lowered (:func:`_calibrate_bias`). Returns the network, the
    final loss and the bias shifts (n_new,)."""
    torch.manual_seed(seed)
    last: nn.Linear = base.head[-1]  # type: ignore[assignment]
    w_old, b_old = last.weight.detach().clone(), last.bias.detach().clone()
    w_new = nn.Parameter(torch.zeros(n_new, w_old.shape[1]))
    b_new = nn.Parameter(torch.full((n_new,), float(b_old.min())))
    opt = torch.optim.Adam([w_new, b_new], lr=LR)
    loss_fn = nn.CrossEntropyLoss(weight=weight)
    loss = torch.zeros(())
    for _ in range(steps):
        opt.zero_grad()
        logits = torch.cat([ht @ w_old.T + b_old, ht @ w_new.T + b_new], dim=1)
        loss = loss_fn(logits, yt)
        loss.backward()
        opt.step()
    shifts = _calibrate_bias(ht @ w_old.T + b_old, ht @ w_new.detach().T + b_new.detach(), yt, len(b_old),
                             false_win_share)  # fmt: skip
    with torch.no_grad():
        b_new -= torch.from_numpy(shifts)
    net = copy.deepcopy(base)
    head = nn.Linear(w_old.shape[1], len(b_old) + n_new)
    with torch.no_grad():
        head.weight.copy_(torch.cat([w_old, w_new.detach()]))
        head.bias.copy_(torch.cat([b_old, b_new.detach()]))
    net.head[-1] = head
    net.eval()
    return net, float(loss.detach()), shifts


@torch.inference_mode()
def _calibrate_bias(old: torch.Tensor, new: torch.Tensor, y: torch.Tensor, n_old: int,
                    share: float = FALSE_WIN_SHARE) -> np.ndarray:  # fmt: skip
    """How much to lower each new row's bias (N_new,) so that it wins at most ``share``
    of the windows of every other class: ``old`` (N, C_old) and ``new`` (N, N_new) logits of the
    training windows, ``y`` (N,) their labels. Never raises a bias."""
    best = torch.cat([old, new], dim=1)
    shifts = np.zeros(new.shape[1], np.float32)
    for k in range(new.shape[1]):
        others = y != n_old + k
        if not bool(others.any()):
            continue
        rival = torch.cat([best[:, :n_old + k], best[:, n_old + k + 1:]], dim=1).max(dim=1).values
        lead = (new[:, k] - rival)[others].numpy()
        shifts[k] = max(float(np.quantile(lead, 1.0 - share)), 0.0) if share < 1.0 else 0.0
    return shifts


def compare(base_weights: str, extended_weights: str, seed: int = 0, clips: int = 20, minutes: float = 2.0,
            streams: int = 2) -> dict[str, dict[str, object]]:  # fmt: skip
    """The base classes' figures of both weights on the same held-out people, clips and streams:
    macro F1 over the base classes (a window the extended model gives a new class counts
    against it), command detection per base command, false commands per 10 min over every idle
    stream kind, and the new classes' own detection (extended only)."""
    from sklearn.metrics import f1_score

    from agribot.gestures import default_command_map
    from agribot.mission import Camera, Perception
    from agribot.recognisers.gesture import NeuralGestureRecogniser
    from models.gesture.evaluate import command_detection, false_command_rate

    recs = {"base": NeuralGestureRecogniser(base_weights), "extended": NeuralGestureRecogniser(extended_weights)}
    base_classes = recs["base"].classes
    test = build_windows(base_classes, clips, seed, "test", 20, 2, Perception(), Camera(), balance=False)
    cmap = default_command_map()
    out: dict[str, dict[str, object]] = {}
    for name, rec in recs.items():
        pred = rec.model.probabilities(test.features).argmax(-1)
        f1 = f1_score(test.labels, pred, labels=list(range(len(base_classes))), average="macro", zero_division=0)
        det = command_detection(rec, seed, clips)
        fcr = false_command_rate(rec, minutes, seed, streams=streams)
        out[name] = {
            "macro_f1_base_classes": round(float(f1), 4),
            "command_detection": {c: round(v, 3) for c, v in det.items() if c in base_classes and c in cmap},
            "new_class_detection": {c: round(v, 3) for c, v in det.items() if c not in base_classes and c in cmap},
            "false_commands_per_10_min": round(float(fcr["all"]), 3),  # type: ignore[arg-type]
        }
    return out
