"""Intel RealSense RGB-D through pyrealsense2: a live camera or a recording.

Recordings: ``.bag`` (librealsense before 2.59) and ``.db3`` (2.59 and later write ROS 2
sqlite recordings). Depth is aligned to the colour image with ``rs.align`` and converted
to metres with the depth frame's units; timestamps are the frames' own (ms -> s, relative to
the first). Playback is not real-time, so no frame of a recording is dropped for speed; a
colour frame the syncer paired with a depth frame more than half a frame period away is
dropped (``mismatched``), not played with the wrong depth.

Needs the optional extra ``agribot[realsense]`` (and libusb on Linux).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from agribot.sources.base import Frame, Intrinsics, SourceError, check_frame_size

RECORDING_SUFFIXES = frozenset({".bag", ".db3"})
WAIT_MS = 2000  # a recording that yields nothing this long has ended; a live camera has failed


def _import_rs() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise SourceError(f"RealSense sources need pyrealsense2: pip install 'agribot[realsense]' ({exc})") from None
    return rs


class RealSenseSource:
    """``path``: a recording to play back; None: the first connected camera (live).

    ``size``/``fps`` choose the live streams (colour and depth at the same size).
    """

    has_depth = True

    def __init__(self, path: str | Path | None = None, size: tuple[int, int] = (640, 480), fps: int = 30) -> None:
        rs = self._rs = _import_rs()
        self.name = str(path) if path is not None else "realsense"
        cfg = rs.config()
        if path is not None:
            p = Path(path)
            if not p.is_file():
                raise SourceError(f"{p}: no such RealSense recording")
            cfg.enable_device_from_file(str(p), repeat_playback=False)
        else:
            if len(rs.context().query_devices()) == 0:
                raise SourceError("realsense: no RealSense camera is connected")
            cfg.enable_stream(rs.stream.depth, size[0], size[1], rs.format.z16, fps)
            cfg.enable_stream(rs.stream.color, size[0], size[1], rs.format.bgr8, fps)
        self._pipe = rs.pipeline()
        try:
            profile = self._pipe.start(cfg)
        except RuntimeError as exc:
            raise SourceError(f"{self.name}: cannot start RealSense streaming: {exc}") from None
        self._live = path is None
        if not self._live:  # as fast as we read, never dropping: pause, switch, resume
            playback = profile.get_device().as_playback()
            playback.pause()
            playback.set_real_time(False)
            playback.resume()
        color = profile.get_stream(rs.stream.color).as_video_stream_profile()
        self.fps: float | None = float(color.fps()) or None
        i = color.get_intrinsics()
        self.first_intrinsics = Intrinsics(i.fx, i.fy, i.ppx, i.ppy, i.width, i.height)
        self.frame_size: tuple[int, int] | None = (int(i.width), int(i.height))  # [px]
        try:  # frames over MAX_FRAME_SIDE: refused at open
            check_frame_size(self.name, i.width, i.height)
        except SourceError:
            self._pipe.stop()
            raise
        self._align = rs.align(rs.stream.color)
        self.mismatched = 0  # colour/depth pairs more than half a frame apart, dropped
        self._running = True

    def __iter__(self) -> Iterator[Frame]:
        rs = self._rs
        t0: float | None = None
        index = 0
        last = None
        while self._running:
            ok, frames = self._pipe.try_wait_for_frames(WAIT_MS)
            if not ok:
                if self._live:
                    raise SourceError(f"{self.name}: no frames for {WAIT_MS} ms")
                return  # end of the recording
            frames = self._align.process(frames)
            c, d = frames.get_color_frame(), frames.get_depth_frame()
            if not c or c.get_timestamp() == last:  # playback may hand the same frameset twice
                continue
            if d and self.fps and abs(c.get_timestamp() - d.get_timestamp()) > 500.0 / self.fps:
                # librealsense's syncer, busy, may pair a colour frame with the next depth frame: a
                # person's depth a frame off. Such a pair is dropped (``mismatched`` counts them).
                self.mismatched += 1
                continue
            last = c.get_timestamp()
            color = np.asanyarray(c.get_data())
            fmt = c.get_profile().format()
            if fmt == rs.format.rgb8:
                color = cv2.cvtColor(color, cv2.COLOR_RGB2BGR)
            elif fmt != rs.format.bgr8:
                raise SourceError(f"{self.name}: colour format {fmt} is not supported (use bgr8 or rgb8)")
            depth = None
            if d:
                depth = np.asanyarray(d.get_data()).astype(np.float32) * np.float32(d.get_units())
            i = c.get_profile().as_video_stream_profile().get_intrinsics()
            intr = Intrinsics(i.fx, i.fy, i.ppx, i.ppy, i.width, i.height)
            ts = c.get_timestamp() / 1000.0
            t0 = ts if t0 is None else t0
            yield Frame(t=ts - t0, index=index, color=np.ascontiguousarray(color), depth=depth, intrinsics=intr)
            index += 1

    def close(self) -> None:
        if self._running:
            self._running = False
            self._pipe.stop()
