"""The seed-002 gesture LSTM and its weights file.

Architecture (seed 002 §2.2.5): LSTM 64 -> dropout 0.2 -> LSTM 128 -> dropout 0.2 -> LSTM 64
(tanh cells) -> dense 64 (ReLU) -> dense 32 (ReLU) -> softmax over the classes. Inputs are
standardised per feature with the training set's mean and standard deviation, which travel
in the weights file with the class list, the feature set and the window parameters.

A weights file may hold several such networks trained with different seeds
(:class:`GestureEnsemble`, ``agribot train gesture --members N``): its class probability is
the mean of theirs, which lowers the spread a single training seed gives the figures.
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from models.gesture.features import FEATURE_SETS, RATE_HZ, WINDOW_SAMPLES

FORMAT = "agribot-gesture-lstm"
VERSION = 2  # 2: a list of member networks; version-1 files (one network) are still read
READ_VERSIONS = (1, 2)


class GestureLSTM(nn.Module):
    """Seed 002's classifier. Shape: (N, T, F) standardised features -> (N, C) logits."""

    def __init__(self, n_features: int, n_classes: int, units: tuple[int, int, int] = (64, 128, 64),
                 dense: tuple[int, int] = (64, 32), dropout: float = 0.2) -> None:  # fmt: skip
        super().__init__()
        self.lstm1 = nn.LSTM(n_features, units[0], batch_first=True)
        self.lstm2 = nn.LSTM(units[0], units[1], batch_first=True)
        self.lstm3 = nn.LSTM(units[1], units[2], batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.head = nn.Sequential(
            nn.Linear(units[2], dense[0]), nn.ReLU(),
            nn.Linear(dense[0], dense[1]), nn.ReLU(),
            nn.Linear(dense[1], n_classes),
        )  # fmt: skip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits; softmax of them is the class probability (seed 002's output layer)."""
        h, _ = self.lstm1(x)
        h, _ = self.lstm2(self.drop(h))
        h, _ = self.lstm3(self.drop(h))
        return self.head(h[:, -1])


class Standardised(nn.Module):
    """One network behind its training statistics. Shape: (N, T, F) raw features -> (N, C) logits."""

    def __init__(self, net: GestureLSTM, mean: np.ndarray, std: np.ndarray) -> None:
        super().__init__()
        self.net = net
        self.register_buffer("mean", torch.from_numpy(np.asarray(mean, np.float32)))
        self.register_buffer("inv_std", torch.from_numpy((1.0 / np.asarray(std, np.float64)).astype(np.float32)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.mean) * self.inv_std)


class GestureEnsemble(nn.Module):
    """Several :class:`GestureLSTM` members, each behind its own input standardisation
    (:class:`Standardised`), as one network. Shape: (N, T, F) *raw* (unstandardised) features
    -> (N, C) log of the members' mean class probability, so that its softmax is that mean
    (seed 002's softmax output, averaged over members trained with different seeds)."""

    def __init__(self, members: Sequence[Standardised]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs >= 2 networks, got {len(members)}")
        self.members = nn.ModuleList(members)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Log mean probability (the ensemble's logits: softmax of them is the mean probability)."""
        p = torch.stack([torch.softmax(m(x), dim=-1) for m in self.members]).mean(dim=0)
        return torch.log(p.clamp_min(1e-30))


@dataclass
class GestureModel:
    """A trained network (or :class:`GestureEnsemble`) with everything needed to use it. An
    ensemble standardises inside the network: its ``mean`` is 0 and ``std`` 1."""

    net: GestureLSTM | GestureEnsemble
    classes: tuple[str, ...]
    feature_set: str
    mean: np.ndarray  # (F,)
    std: np.ndarray  # (F,)
    meta: dict[str, Any]

    @property
    def columns(self) -> tuple[int, ...]:
        return FEATURE_SETS[self.feature_set]

    @property
    def hidden_arm_windows(self) -> bool:
        """Whether it was trained on windows with an elbow hidden low as well
        (``TrainConfig.hidden_arm_windows``; :func:`models.gesture.features.arms_readable`): work
        that reproduces its training or calibration reads windows by the same rule."""
        return bool(self.meta.get("config", {}).get("hidden_arm_windows", False))

    def standardise(self, feats: np.ndarray) -> np.ndarray:
        """Select this model's feature columns and standardise. (N, T, F_all) -> (N, T, F)."""
        return ((feats[..., list(self.columns)] - self.mean) / self.std).astype(np.float32)

    @torch.inference_mode()
    def probabilities(self, feats: np.ndarray) -> np.ndarray:
        """Class probabilities. Shape: (N, T, F_all) features -> (N, C)."""
        self.net.eval()
        x = torch.from_numpy(self.standardise(feats))
        return torch.softmax(self.net(x), dim=-1).numpy()

    def streaming(self, backend: str | None = None) -> StreamingClassifier:
        """A classifier specialised for streaming (onnxruntime, else TorchScript)."""
        return StreamingClassifier(self, backend)

    def raw_net(self) -> nn.Module:
        """The network with its input standardisation inside: (N, T, F) feature columns as
        :func:`models.gesture.features.window_features` gives them -> (N, C) logits (an
        ensemble's: log mean probability). What ``agribot export`` writes."""
        if isinstance(self.net, GestureEnsemble):
            return self.net
        return Standardised(self.net, self.mean, self.std)

    def members(self) -> list[GestureModel]:
        """The single networks: this model itself, or each of an ensemble's members (with its
        own statistics and this model's classes and meta)."""
        if not isinstance(self.net, GestureEnsemble):
            return [self]
        return [GestureModel(m.net, self.classes, self.feature_set, m.mean.numpy().astype(np.float64),
                             (1.0 / m.inv_std.numpy()).astype(np.float64), self.meta)
                for m in self.net.members]  # fmt: skip


def ensemble(models: Sequence[GestureModel], meta: dict[str, Any] | None = None) -> GestureModel:
    """One model whose class probability is the mean of ``models``' (single networks of the
    same classes and feature set); ``meta`` (default the first's). One model is returned as is."""
    if not models:
        raise ValueError("an ensemble needs at least one model")
    singles = [m for model in models for m in model.members()]
    first = singles[0]
    for m in singles[1:]:
        if m.classes != first.classes or m.feature_set != first.feature_set:
            raise ValueError(f"ensemble members differ: classes {m.classes} / {first.classes}, "
                             f"features {m.feature_set} / {first.feature_set}")  # fmt: skip
    meta = dict(first.meta if meta is None else meta)
    if len(singles) == 1:
        return GestureModel(first.net, first.classes, first.feature_set, first.mean, first.std, meta)
    net = GestureEnsemble([Standardised(m.net, m.mean, m.std) for m in singles])  # type: ignore[arg-type]
    net.eval()
    n = len(first.columns)
    return GestureModel(net, first.classes, first.feature_set, np.zeros(n), np.ones(n), meta)


BACKENDS = ("onnxruntime", "torchscript", "eager")
PARITY = 1e-4  # largest |torch - onnxruntime| logit accepted when the session is built
_ONNX_CACHE: dict[str, bytes] = {}  # weights digest -> ONNX model, one export per process


def _digest(net: nn.Module) -> str:
    h = hashlib.sha256()
    for name, tensor in net.state_dict().items():
        h.update(name.encode())
        h.update(tensor.detach().cpu().numpy().tobytes())
    return h.hexdigest()


def _onnx_session(net: nn.Module, n_features: int) -> Any:
    """An onnxruntime session (one thread) of ``net`` for (N, T, F) inputs, N dynamic.

    The network is exported in memory with torch's TorchScript-based exporter (about 0.5 s,
    once per process and weights). Raises ImportError without onnxruntime.
    """
    import onnxruntime as ort

    key = _digest(net)
    if key not in _ONNX_CACHE:
        buf = io.BytesIO()
        with warnings.catch_warnings():  # deprecation and batch-size notes of the exporter
            warnings.simplefilter("ignore")
            torch.onnx.export(net, (torch.zeros(1, WINDOW_SAMPLES, n_features),), buf,
                              input_names=["input"], output_names=["logits"],
                              dynamic_axes={"input": {0: "n"}, "logits": {0: "n"}}, dynamo=False)  # fmt: skip
        _ONNX_CACHE[key] = buf.getvalue()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    return ort.InferenceSession(_ONNX_CACHE[key], opts, providers=["CPUExecutionProvider"])


def _softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


class StreamingClassifier:
    """Window inference for the streaming recogniser. Shape: (N, T, F_all) -> (N, C) with
    :meth:`many` (several people in one call), (1, T, F_all) -> (C,) with ``__call__``.

    Run-time path: onnxruntime on one thread (about 4x faster than torch for this small
    LSTM, measured by ``python -m models.gesture.bench``), checked against torch when built;
    without onnxruntime (extra ``agribot[onnx]``), with ``AGRIBOT_ONNX=0``, or when the
    export fails or disagrees, TorchScript (traced and frozen), else the eager network.
    ``backend`` forces one of :data:`BACKENDS`. Same numbers either way (tests check parity).
    """

    def __init__(self, model: GestureModel, backend: str | None = None) -> None:
        if backend is not None and backend not in BACKENDS:
            raise ValueError(f"unknown gesture backend {backend!r}; known: {', '.join(BACKENDS)}")
        self.model = model
        self._cols = np.array(model.columns)
        self._mean = model.mean.astype(np.float32)
        self._inv_std = (1.0 / model.std).astype(np.float32)
        model.net.eval()
        self._session: Any = None
        self._forward: torch.nn.Module = model.net
        self.backend = "eager"
        if backend == "onnxruntime" or (backend is None and os.environ.get("AGRIBOT_ONNX", "1") != "0"):
            try:
                self._session = _onnx_session(model.net, len(self._cols))
                self._check_parity()
                self.backend = "onnxruntime"
            except Exception:  # onnxruntime missing, the export failed or disagrees: torch below
                self._session = None
                if backend == "onnxruntime":
                    raise
        if self._session is None and backend in (None, "torchscript"):
            example = torch.zeros(1, WINDOW_SAMPLES, len(self._cols))
            try:
                with torch.inference_mode():
                    self._forward = torch.jit.freeze(torch.jit.trace(model.net, example))
                self.backend = "torchscript"
            except Exception:  # tracing is an optimisation only
                if backend == "torchscript":
                    raise

    def _check_parity(self) -> None:
        """Raise unless onnxruntime matches torch (to ``PARITY``) on two random windows."""
        x = np.random.default_rng(0).standard_normal((2, WINDOW_SAMPLES, len(self._cols))).astype(np.float32)
        got = self._session.run(None, {"input": x})[0]
        with torch.inference_mode():
            want = self.model.net(torch.from_numpy(x)).numpy()
        if not np.allclose(got, want, atol=PARITY, rtol=0.0):
            raise RuntimeError(f"onnxruntime differs from torch by {np.abs(got - want).max():.2e}")

    def many(self, feats: np.ndarray) -> np.ndarray:
        """Class probabilities of N windows at once. (N, T, F_all) -> (N, C)."""
        x = (feats[..., self._cols].astype(np.float32) - self._mean) * self._inv_std
        if self._session is not None:
            return _softmax(self._session.run(None, {"input": x})[0])
        with torch.inference_mode():
            return torch.softmax(self._forward(torch.from_numpy(x)), dim=-1).numpy()

    def __call__(self, feats: np.ndarray) -> np.ndarray:
        return self.many(feats)[0]


class GestureWeightsError(RuntimeError):
    """A gesture weights file that is missing, corrupt or does not fit; names the file."""


def save_model(model: GestureModel, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` (a torch file of tensors, strings and numbers only): one
    entry of state dict, mean and std per member network."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    members = [{"state_dict": m.net.state_dict(), "mean": torch.from_numpy(m.mean.astype(np.float32)),
                "std": torch.from_numpy(m.std.astype(np.float32))} for m in model.members()]  # fmt: skip
    torch.save(
        {
            "format": FORMAT,
            "version": VERSION,
            "classes": list(model.classes),
            "feature_set": model.feature_set,
            "window_samples": WINDOW_SAMPLES,
            "rate_hz": RATE_HZ,
            "members": members,
            "meta": model.meta,
        },
        path,
    )


def load_model(path: str | os.PathLike[str], known_classes: set[str] | None = None,
               expected_classes: tuple[str, ...] | None = None) -> GestureModel:  # fmt: skip
    """Read a weights file, failing with :class:`GestureWeightsError` naming it and the fault.

    ``known_classes``: the gesture vocabulary every class of the file must belong to;
    ``expected_classes``: the exact class list the caller needs, if any.
    """
    path = Path(path)
    if not path.is_file():
        raise GestureWeightsError(f"gesture weights file {path} does not exist "
                                  f"(train one with `agribot train gesture`)")  # fmt: skip
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a bad file
        raise GestureWeightsError(f"gesture weights file {path} is corrupt or not a torch file: "
                                  f"{type(exc).__name__}: {exc}") from None  # fmt: skip
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise GestureWeightsError(f"gesture weights file {path} is not an {FORMAT} file")
    if blob.get("version") not in READ_VERSIONS:
        raise GestureWeightsError(f"gesture weights file {path} has version {blob.get('version')}, "
                                  f"this code reads versions {', '.join(map(str, READ_VERSIONS))}")  # fmt: skip
    classes = tuple(blob["classes"])
    if blob.get("window_samples") != WINDOW_SAMPLES or float(blob.get("rate_hz", 0)) != RATE_HZ:
        raise GestureWeightsError(
            f"gesture weights file {path} was trained on {blob.get('window_samples')} samples at "
            f"{blob.get('rate_hz')} Hz; this code uses {WINDOW_SAMPLES} at {RATE_HZ} Hz"
        )
    if known_classes is not None and (unknown := [c for c in classes if c not in known_classes]):
        raise GestureWeightsError(f"gesture weights file {path} has classes {unknown} that are not "
                                  f"registered gestures (known: {sorted(known_classes)})")  # fmt: skip
    if expected_classes is not None and classes != tuple(expected_classes):
        raise GestureWeightsError(f"gesture weights file {path} has classes {list(classes)}, "
                                  f"expected {list(expected_classes)}")  # fmt: skip
    feature_set = blob.get("feature_set")
    if feature_set not in FEATURE_SETS:
        raise GestureWeightsError(f"gesture weights file {path} uses unknown feature set {feature_set!r}")
    n_features = len(FEATURE_SETS[feature_set])
    entries = blob["members"] if blob["version"] >= 2 else [blob]  # version 1: one network at the top level
    if not isinstance(entries, list) or not entries:
        raise GestureWeightsError(f"gesture weights file {path} holds no network")
    meta = dict(blob.get("meta", {}))
    models = [_member(path, entry, classes, feature_set, n_features, meta) for entry in entries]
    return ensemble(models, meta)


def _member(path: Path, entry: dict[str, Any], classes: tuple[str, ...], feature_set: str, n_features: int,
            meta: dict[str, Any]) -> GestureModel:  # fmt: skip
    """One member network of a weights file, checked against its classes and features."""
    net = GestureLSTM(n_features, len(classes))
    try:
        net.load_state_dict(entry["state_dict"])
        mean, std = entry["mean"].numpy().astype(np.float64), entry["std"].numpy().astype(np.float64)
    except (RuntimeError, KeyError, AttributeError) as exc:
        raise GestureWeightsError(
            f"gesture weights file {path} does not fit the network for {len(classes)} classes and "
            f"{n_features} features: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    net.eval()
    if mean.shape != (n_features,) or std.shape != (n_features,):
        raise GestureWeightsError(f"gesture weights file {path} has feature statistics of shape "
                                  f"{mean.shape}, expected ({n_features},)")  # fmt: skip
    return GestureModel(net, classes, feature_set, mean, std, meta)
