"""Save and load activity ST-GCN checkpoints, failing loudly on bad files."""

from __future__ import annotations

from pathlib import Path

import torch

from models.activity.stgcn import STGCN, STGCNConfig
from models.checkpoint_io import read_checkpoint

FORMAT = "agribot-activity-stgcn/1"


class WeightsError(RuntimeError):
    """A weights file that is missing, unreadable or does not fit the expected classes."""


def save_checkpoint(model: STGCN, classes: tuple[str, ...], path: Path, meta: dict) -> None:
    """Write ``model`` with its config, class names and training metadata to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        {
            "format": FORMAT,
            "config": model.config.to_dict(),
            "classes": list(classes),
            "state_dict": model.state_dict(),
            "meta": meta,
        },
        path,
    )


def load_checkpoint(path: Path | str, classes: tuple[str, ...] | None = None) -> tuple[STGCN, dict]:
    """Load a checkpoint into an eval-mode :class:`STGCN`; returns (model, raw checkpoint).

    Raises :class:`WeightsError` naming the file when it is missing, not a checkpoint of
    this format, or its class list differs from ``classes``.
    """
    path = Path(path)
    ckpt = read_checkpoint(path, FORMAT, "activity weights", WeightsError, "train with `agribot train activity --ship`")
    if classes is not None and tuple(ckpt.get("classes", ())) != tuple(classes):
        raise WeightsError(
            f"activity weights {path}: classes {ckpt.get('classes')} do not match the expected {list(classes)}"
        )
    try:
        config = STGCNConfig.from_dict(ckpt["config"])
        if config.num_classes != len(ckpt["classes"]):
            raise ValueError(f"config has {config.num_classes} classes, file lists "
                             f"{len(ckpt['classes'])}")  # fmt: skip
        model = STGCN(config)
        model.load_state_dict(ckpt["state_dict"])
    except Exception as exc:
        raise WeightsError(f"activity weights {path}: does not fit the model ({exc})") from exc
    model.eval()
    return model, ckpt
