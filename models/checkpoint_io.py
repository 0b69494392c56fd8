"""Reading a network's checkpoint file with the checks every model makes, failing loudly.

The networks' loaders (:mod:`models.activity.checkpoint`, :mod:`models.tracking.predictor`)
read through :func:`read_checkpoint` and then check and build their own model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch


def read_checkpoint(path: Path, fmt: str, what: str, error: type[Exception], train_hint: str) -> dict[str, Any]:
    """The checkpoint dict at ``path``; raises ``error`` naming ``what`` (e.g. "activity weights")
    and the file when it is missing (``train_hint`` says how to make one), unreadable, or not
    a checkpoint of format ``fmt``. Loads with ``weights_only`` (no code from the file runs)."""
    if not path.is_file():
        raise error(f"{what} {path}: file not found ({train_hint})")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for corrupt files
        raise error(f"{what} {path}: cannot be read ({exc})") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != fmt:
        raise error(f"{what} {path}: not an {fmt} checkpoint")
    return ckpt
