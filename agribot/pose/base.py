"""The pose-backend contract: an image in, COCO-17 keypoints with confidences out.

Every backend (MediaPipe, a user's YOLO-pose ONNX model, ...) maps its own landmark set to
the COCO-17 order of :mod:`agribot.skeleton` and registers a factory under a short name, so
``agribot run --source`` and the benchmarks pick one with ``--pose NAME``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class PoseDetection:
    """One person found in one image.

    ``keypoints`` (17, 3): u, v [px] in the input image, confidence in [0, 1]; a joint the
    backend did not find has NaN u, v and confidence 0.
    ``score``: the person detection's own confidence in [0, 1].
    ``metric`` (17, 3) or None: joint positions [m] in a camera-aligned frame (x right,
    y down, z forward) relative to the hip centre, where the backend estimates them
    (MediaPipe's world landmarks); used to estimate distance when there is no depth image.
    """

    keypoints: np.ndarray
    score: float
    metric: np.ndarray | None = None


@runtime_checkable
class PoseBackend(Protocol):
    """Estimates the people in one colour image."""

    name: str

    def estimate(self, image: np.ndarray) -> list[PoseDetection]:
        """``image`` (H, W, 3) uint8 in BGR order (OpenCV's). Returns one detection per person."""
        ...

    def close(self) -> None:
        """Release the backend's resources (interpreters, sessions)."""
        ...


BackendFactory = Callable[..., PoseBackend]
_BACKENDS: dict[str, BackendFactory] = {}


def register_backend(name: str) -> Callable[[BackendFactory], BackendFactory]:
    """Decorator: make ``factory(**options) -> PoseBackend`` available as ``name``."""

    def deco(factory: BackendFactory) -> BackendFactory:
        if name in _BACKENDS:
            raise ValueError(f"pose backend {name!r} is already registered")
        _BACKENDS[name] = factory
        return factory

    return deco


def backend_names() -> list[str]:
    """The registered backend names, sorted."""
    return sorted(_BACKENDS)


def build_backend(name: str, **options: Any) -> PoseBackend:
    """Build the backend registered as ``name``; unknown names list the known ones."""
    if name not in _BACKENDS:
        raise ValueError(f"unknown pose backend {name!r}; known: {', '.join(backend_names()) or 'none'}")
    return _BACKENDS[name](**options)
