"""Annotated frames: skeleton, track id, recognised gesture and activity, mode, (v, w).

:func:`draw` paints one processed frame; :class:`FrameWriter` keeps every ``every``-th
one as a PNG (written atomically) and/or all of them as an mp4 (``cv2.VideoWriter``,
written under a unique temporary name and renamed when complete).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from agribot.core.skeleton import EDGES
from agribot.core.vocabulary import mode_colours
from agribot.output import reserve_temp, write_atomic
from agribot.replay.runner import TickResult

MIN_CONFIDENCE = 0.3  # joints drawn
_PALETTE = ((66, 135, 245), (80, 200, 120), (240, 160, 60), (200, 80, 200), (60, 200, 220), (120, 120, 255))


def mode_bgr(mode: str) -> tuple[int, int, int]:
    """The banner colour (B, G, R) of ``mode``: its registered report colour (white if unknown)."""
    colour = mode_colours().get(mode)
    if colour is None:
        return (255, 255, 255)
    r, g, b = (int(colour[i:i + 2], 16) for i in (1, 3, 5))
    return (b, g, r)


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour: tuple[int, int, int], scale: float) -> None:
    """``text`` with its baseline at ``org`` on a black box (readable on any background)."""
    thick = 2 if scale >= 0.6 else 1
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
    x, y = org
    cv2.rectangle(img, (x - 2, y - th - 2), (x + tw + 2, y + base), (0, 0, 0), -1)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv2.LINE_AA)


def draw(result: TickResult) -> np.ndarray:
    """A copy of the frame's colour image (H, W, 3) BGR with the replay's findings drawn on it."""
    img = result.frame.color.copy()
    h, w = img.shape[:2]
    scale = max(0.4, min(w, h) / 900.0)
    banner_h = int(30 * scale * 1.6)
    for p in result.people:
        colour = _PALETTE[(p.track or 0) % len(_PALETTE)] if p.track is not None else (200, 200, 200)
        kp = p.keypoints
        ok = np.isfinite(kp[:, :2]).all(axis=1) & (kp[:, 2] >= MIN_CONFIDENCE)
        thick = 3 if p.track is not None and p.track == result.locked else 2
        for a, b in EDGES:
            if ok[a] and ok[b]:
                cv2.line(img, (int(kp[a, 0]), int(kp[a, 1])), (int(kp[b, 0]), int(kp[b, 1])), colour, thick,
                         cv2.LINE_AA)  # fmt: skip
        for j in np.flatnonzero(ok):
            cv2.circle(img, (int(kp[j, 0]), int(kp[j, 1])), thick + 1, colour, -1, cv2.LINE_AA)
        if not ok.any():
            continue
        pts = kp[ok]
        who = f"#{p.track}" if p.track is not None else "new"
        if p.track is not None and p.track == result.locked:
            who += " LOCKED"
        if p.distance is not None:
            who += f" {p.distance:.1f} m" + ("~" if p.depth != "measured" else "")
        lines = [x for x in (who, p.gesture, p.activity) if x]
        # beside the skeleton (right, or left where the right has no room), below the banner
        width = max(cv2.getTextSize(x, cv2.FONT_HERSHEY_SIMPLEX, scale, 2)[0][0] for x in lines)
        step = int(22 * scale * 1.6)
        x0 = int(pts[:, 0].max()) + 8
        if x0 + width > w:
            x0 = max(int(pts[:, 0].min()) - 8 - width, 0)
        y0 = min(max(int(pts[:, 1].min()) + step, banner_h + step), h - step * len(lines))
        for i, line in enumerate(lines):
            _text(img, line, (x0, y0 + i * step), colour, scale)
    mode = result.mode.value
    banner = f"{mode.upper()}  v {result.v:+.2f} m/s  w {result.w:+.2f} rad/s  t {result.t:.1f} s"
    cv2.rectangle(img, (0, 0), (w, banner_h), (0, 0, 0), -1)
    _text(img, banner, (6, int(22 * scale * 1.6)), mode_bgr(mode), scale)
    if any(p.depth not in ("measured", "none") for p in result.people):
        _text(img, "distance estimated (no depth)", (6, h - 10), (0, 200, 255), scale * 0.8)
    return img


class FrameWriter:
    """Keeps annotated frames: ``frames_dir``/frame_NNNNNN.png every ``every``-th processed
    frame (None: no PNGs), ``video`` an mp4 of all of them at ``fps`` (None: no video)."""

    def __init__(self, frames_dir: Path | None, every: int = 10, video: Path | None = None, fps: float = 10.0) -> None:
        if every < 1:
            raise ValueError(f"--every must be at least 1, got {every}")
        self.frames_dir, self.every, self.video, self.fps = frames_dir, every, video, fps
        self._writer: cv2.VideoWriter | None = None
        self._tmp: Path | None = None
        self._n = 0
        self.pngs: list[Path] = []

    def __call__(self, result: TickResult) -> None:
        img = draw(result)
        if self.frames_dir is not None and self._n % self.every == 0:
            ok, buf = cv2.imencode(".png", img)
            if not ok:
                raise RuntimeError("PNG encoding failed")
            path = self.frames_dir / f"frame_{result.frame.index:06d}.png"
            write_atomic(path, buf.tobytes())
            self.pngs.append(path)
        if self.video is not None:
            if self._writer is None:
                self._open_video(img.shape[1], img.shape[0])
            self._writer.write(img)  # type: ignore[union-attr]
        self._n += 1

    def _open_video(self, w: int, h: int) -> None:
        """Start the mp4 under a new, uniquely named file beside ``video`` (never a fixed name:
        two runs into one folder cannot splice, a planted symlink is not followed)."""
        assert self.video is not None
        fd, self._tmp = reserve_temp(self.video)  # OpenCV reopens (truncates) this very file
        os.close(fd)
        self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
        if not self._writer.isOpened():
            self._tmp.unlink(missing_ok=True)
            self._writer, self._tmp = None, None
            raise RuntimeError(f"{self.video}: OpenCV cannot write an mp4 here")

    def close(self) -> None:
        """Finish the video (renamed into place only now, so it is never half-written)."""
        if self._writer is not None and self._tmp is not None and self.video is not None:
            self._writer.release()
            os.replace(self._tmp, self.video)
            self._writer, self._tmp = None, None
