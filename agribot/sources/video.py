"""Video files and cameras through OpenCV's ``cv2.VideoCapture`` (colour only, no depth).

Timestamps: a file's frames are timed by index / the container's frame rate (decoders'
``CAP_PROP_POS_MSEC`` is unreliable for some codecs); a live camera's by the wall clock
since its first frame.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from agribot.sources.base import Frame, Intrinsics, SourceError

VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv", ".flv"})


class OpenCVSource:
    """A video file (``path``) or a camera (``camera`` index) read with OpenCV.

    ``intrinsics``: the camera's, if known (a mission's camera block); the frames carry them
    scaled to the stream's size. Otherwise frames carry None and the runner assumes
    :data:`agribot.sources.base.DEFAULT_HFOV_DEG`.
    """

    has_depth = False

    def __init__(self, path: str | Path | None = None, camera: int | None = None,
                 intrinsics: Intrinsics | None = None) -> None:  # fmt: skip
        if (path is None) == (camera is None):
            raise ValueError("give exactly one of path and camera")
        self._live = camera is not None
        if path is not None:
            p = Path(path)
            if not p.is_file():
                raise SourceError(f"{p}: no such video file")
            self.name = str(p)
            self._cap = cv2.VideoCapture(str(p))
        else:
            self.name = f"camera:{camera}"
            self._cap = cv2.VideoCapture(int(camera))  # type: ignore[arg-type]
        if not self._cap.isOpened():
            self._cap.release()
            raise SourceError(f"{self.name}: OpenCV cannot open it (not a video, or no such camera)")
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps: float | None = fps if 0.5 < fps < 1000.0 else None
        self.frame_count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0) if not self._live else 0
        self._intrinsics = intrinsics

    def __iter__(self) -> Iterator[Frame]:
        period = 1.0 / self.fps if self.fps else 1.0 / 30.0
        t0: float | None = None
        index = 0
        while True:
            ok, image = self._cap.read()
            if not ok or image is None:
                if index == 0:
                    raise SourceError(f"{self.name}: no frame could be decoded")
                return
            if image.ndim == 2:
                image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            image = np.ascontiguousarray(image[:, :, :3], dtype=np.uint8)
            if self._live:
                now = time.monotonic()
                t0 = now if t0 is None else t0
                t = now - t0
            else:
                t = index * period
            h, w = image.shape[:2]
            intr = self._intrinsics
            if intr is not None and (intr.width, intr.height) != (w, h):
                intr = intr.scaled_to(w, h)
            yield Frame(t=t, index=index, color=image, depth=None, intrinsics=intr)
            index += 1

    def close(self) -> None:
        self._cap.release()
