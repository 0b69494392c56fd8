"""Video files and cameras through OpenCV's ``cv2.VideoCapture`` (colour only, no depth).

The first frame is decoded when the source is opened: a file that decodes no frame or has
frames over :data:`~agribot.sources.base.MAX_FRAME_SIDE` is refused there
(:class:`~agribot.sources.base.SourceError`), before a run.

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

from agribot.sources.base import Frame, Intrinsics, SourceError, check_frame_size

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
        self.frame_size: tuple[int, int] | None = None  # (width, height) [px], set by _check_first
        self.first_intrinsics: Intrinsics | None = None
        try:
            self._first: tuple[np.ndarray, float] | None = self._check_first()
        except SourceError:
            self._cap.release()
            raise

    def _read(self) -> np.ndarray | None:
        """The next decoded image as BGR uint8 (H, W, 3), or None at the end."""
        ok, image = self._cap.read()
        if not ok or image is None:
            return None
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        return np.ascontiguousarray(image[:, :, :3], dtype=np.uint8)

    def _check_first(self) -> tuple[np.ndarray, float]:
        """Decode the first frame now, so a source that decodes nothing or has frames over
        :data:`~agribot.sources.base.MAX_FRAME_SIDE` is refused at open; sets ``frame_size``
        and ``first_intrinsics``; returns the image with the monotonic time it was read."""
        image = self._read()
        if image is None:
            raise SourceError(f"{self.name}: no frame could be decoded")
        h, w = image.shape[:2]
        check_frame_size(self.name, w, h)
        self.frame_size = (w, h)
        self.first_intrinsics = self._intrinsics.scaled_to(w, h) if self._intrinsics is not None else None
        return image, time.monotonic()

    def __iter__(self) -> Iterator[Frame]:
        period = 1.0 / self.fps if self.fps else 1.0 / 30.0
        t0: float | None = None
        index = 0
        while True:
            if self._first is not None:
                (image, now), self._first = self._first, None
            else:
                read = self._read()
                if read is None:
                    return
                image, now = read, time.monotonic()
            if self._live:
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
