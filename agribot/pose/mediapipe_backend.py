"""MediaPipe Pose (BlazePose, 33 landmarks) as a COCO-17 backend, registered as ``"mediapipe"``.

Offline by construction: ``mediapipe==0.10.21`` ships ``pose_detection.tflite`` and
``pose_landmark_full.tflite`` inside its wheel, which is ``model_complexity=1``; complexities 0
and 2 would download their models at run time, so they are refused here. mediapipe pins
``numpy<2`` and ``protobuf<5``, so it lives in its own virtual environment
(``pip install "agribot[mediapipe]"``, see README), never in the main one.

The solutions API is single-person: it returns the most prominent person in the image, so
:meth:`MediaPipePose.estimate` returns at most one detection.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from agribot.pose.base import PoseDetection, register_backend

#: BlazePose-33 landmark index for each COCO-17 joint, in :class:`agribot.skeleton.Joint` order:
#: nose, eyes, ears, shoulders, elbows, wrists, hips, knees, ankles (left before right).
BLAZEPOSE_TO_COCO: tuple[int, ...] = (0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)

INSTALL_HINT = (
    "the 'mediapipe' pose backend needs mediapipe==0.10.21, which pins numpy<2 and protobuf<5; "
    'install it in a virtual environment of its own: pip install "agribot[mediapipe]" '
    "(README: Pose backends)"
)


def import_mediapipe() -> Any:
    """Import mediapipe, or raise an ImportError that says how to install it."""
    try:
        import mediapipe
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return mediapipe


@dataclass(frozen=True)
class MediaPipeConfig:
    """Options of the MediaPipe backend.

    ``static_image_mode``: run the person detector on every image (unrelated photos) instead of
    tracking the landmarks from the previous frame (video, the default).
    ``min_detection_confidence`` / ``min_tracking_confidence`` in [0, 1]: MediaPipe's own gates.
    ``smooth_landmarks``: MediaPipe's temporal filter (video mode only).
    """

    static_image_mode: bool = False
    model_complexity: int = 1
    min_detection_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    smooth_landmarks: bool = True

    def __post_init__(self) -> None:
        if self.model_complexity != 1:
            raise ValueError(
                f"model_complexity={self.model_complexity} is not available offline: mediapipe 0.10.21 "
                "ships only the complexity-1 (full) landmark model and would download the others at run time"
            )
        for name in ("min_detection_confidence", "min_tracking_confidence"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1]")


def landmarks_to_coco(landmarks: np.ndarray, width: int, height: int) -> np.ndarray:
    """BlazePose landmarks (33, 3) of normalised x, y in [0, 1] and visibility -> COCO-17 (17, 3).

    u = x * width, v = y * height [px]; the confidence is the landmark's visibility, clipped to [0, 1].
    """
    sel = landmarks[list(BLAZEPOSE_TO_COCO)]
    out = np.empty((len(BLAZEPOSE_TO_COCO), 3))
    out[:, 0] = sel[:, 0] * width
    out[:, 1] = sel[:, 1] * height
    out[:, 2] = np.clip(sel[:, 2], 0.0, 1.0)
    return out


def world_landmarks_to_coco(world: np.ndarray) -> np.ndarray:
    """BlazePose world landmarks (33, 3) [m], hip-centred, x right, y down, z away -> COCO-17 (17, 3)."""
    return np.asarray(world, dtype=float)[list(BLAZEPOSE_TO_COCO)].copy()


class MediaPipePose:
    """MediaPipe Pose on BGR images; one :class:`PoseDetection` for the most prominent person.

    The solutions API does not expose the TFLite thread count; the threads it starts inherit
    the CPU affinity of the thread that builds this object, which is how ``agribot bench``
    holds it to one core (:func:`agribot.pose.bench.one_core`).
    """

    name = "mediapipe"

    def __init__(self, config: MediaPipeConfig) -> None:
        mp = import_mediapipe()
        self.config = config
        self._pose = mp.solutions.pose.Pose(
            static_image_mode=config.static_image_mode,
            model_complexity=config.model_complexity,
            smooth_landmarks=config.smooth_landmarks,
            enable_segmentation=False,
            min_detection_confidence=config.min_detection_confidence,
            min_tracking_confidence=config.min_tracking_confidence,
        )

    def estimate(self, image: np.ndarray) -> list[PoseDetection]:
        """``image`` (H, W, 3) uint8 BGR -> zero or one detection (u, v [px], visibility; metric [m])."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 BGR image, got {image.shape} {image.dtype}")
        height, width = image.shape[:2]
        result = self._pose.process(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
        if result.pose_landmarks is None:
            return []
        lm = np.array([(p.x, p.y, p.visibility) for p in result.pose_landmarks.landmark])
        keypoints = landmarks_to_coco(lm, width, height)
        metric = None
        if result.pose_world_landmarks is not None:
            world = np.array([(p.x, p.y, p.z) for p in result.pose_world_landmarks.landmark])
            metric = world_landmarks_to_coco(world)
        # The solutions API reports no detection score; the mean joint visibility stands in for it.
        return [PoseDetection(keypoints=keypoints, score=float(keypoints[:, 2].mean()), metric=metric)]

    def close(self) -> None:
        self._pose.close()


@register_backend("mediapipe")
def build_mediapipe(**options: Any) -> MediaPipePose:
    """Factory: ``build_backend("mediapipe", static_image_mode=True, ...)`` (see :class:`MediaPipeConfig`)."""
    return MediaPipePose(MediaPipeConfig(**options))
