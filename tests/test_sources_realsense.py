"""RealSense recordings without hardware: a software device records a .db3, the source plays it back.

Skips where pyrealsense2 (extra ``agribot[realsense]``) or its libusb is missing.
"""

from __future__ import annotations

import gc
import itertools
import time
from pathlib import Path

import numpy as np
import pytest

from agribot.sources import Intrinsics, SourceError, open_source

try:
    import pyrealsense2 as rs
except ImportError as exc:  # not installed, or libusb-1.0 missing
    pytest.skip(f"pyrealsense2 unavailable: {exc}", allow_module_level=True)

W, H, N = 64, 48, 6


def _record(path: Path) -> None:
    """N frames at 30 fps: depth i = 1.5 m + i mm everywhere, colour i = grey level 10 i."""
    dev = rs.software_device()
    dsen, csen = dev.add_sensor("Depth"), dev.add_sensor("Color")
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = W, H, 50.0, 51.0, 32.0, 24.0
    intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5

    def stream(kind, fmt, bpp, uid):
        s = rs.video_stream()
        s.type, s.width, s.height, s.fps, s.bpp, s.fmt, s.intrinsics, s.index, s.uid = (
            kind, W, H, 30, bpp, fmt, intr, 0, uid)
        return s

    dprof = dsen.add_video_stream(stream(rs.stream.depth, rs.format.z16, 2, 1))
    cprof = csen.add_video_stream(stream(rs.stream.color, rs.format.bgr8, 3, 2))
    dsen.add_read_only_option(rs.option.depth_units, 0.001)
    ext = rs.extrinsics()
    ext.rotation, ext.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]
    dprof.register_extrinsics_to(cprof, ext)
    recorder = rs.recorder(str(path), dev)
    dsen.open(dprof)
    csen.open(cprof)
    sync = rs.syncer()
    dsen.start(sync)
    csen.start(sync)
    for i in range(N):
        for sen, prof, arr, bpp in ((dsen, dprof, np.full((H, W), 1500 + i, np.uint16), 2),
                                    (csen, cprof, np.full((H, W, 3), 10 * i, np.uint8), 3)):  # fmt: skip
            f = rs.software_video_frame()
            f.pixels, f.stride, f.bpp, f.timestamp = arr, W * bpp, bpp, i * 1000.0 / 30.0
            f.domain, f.frame_number, f.profile = rs.timestamp_domain.hardware_clock, i, prof.as_video_stream_profile()
            sen.on_video_frame(f)
        time.sleep(1 / 30.0)  # the recorder stamps arrival times: arrive like a 30 fps camera
    for sen in (dsen, csen):
        sen.stop()
        sen.close()
    del recorder, sync  # the recording is finalised when the recorder goes
    gc.collect()


def test_recording_plays_back_with_aligned_metric_depth(tmp_path: Path) -> None:
    path = tmp_path / "rec.db3"
    _record(path)
    src = open_source(str(path))
    assert src.has_depth
    frames = list(src)
    src.close()
    # librealsense's syncer may drop a pair when the recording machine is busy (seen under CI
    # load); what plays back must be in order, each colour frame with its own depth frame.
    assert N - 2 <= len(frames) <= N
    index = [int(f.color[0, 0, 0]) // 10 for f in frames]
    assert index == sorted(set(index)) and all(0 <= i < N for i in index)
    for i, f in zip(index, frames, strict=True):
        assert int(f.color[0, 0, 0]) == 10 * i
        assert f.color.shape == (H, W, 3)
        assert f.depth is not None and f.depth[H // 2, W // 2] == pytest.approx(1.5 + 0.001 * i, abs=1e-6)
        assert f.intrinsics == Intrinsics(50.0, 51.0, 32.0, 24.0, W, H)
    assert all(b.t > a.t for a, b in itertools.pairwise(frames))
    assert frames[1].t - frames[0].t == pytest.approx(1 / 30.0, abs=1e-3)


def test_missing_recording_is_named(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match=r"gone\.bag"):
        open_source(f"realsense:{tmp_path / 'gone.bag'}")


class _FakeFrame:
    def __init__(self, ts: float, data: np.ndarray, fmt=None) -> None:  # type: ignore[no-untyped-def]
        self.ts, self.data, self.fmt = ts, data, fmt

    def __bool__(self) -> bool:
        return True

    def get_timestamp(self) -> float:
        return self.ts

    def get_data(self) -> np.ndarray:
        return self.data

    def get_units(self) -> float:
        return 0.001

    def get_profile(self):  # type: ignore[no-untyped-def]
        frame = self

        class _Profile:
            def format(self):  # type: ignore[no-untyped-def]
                return frame.fmt

            def as_video_stream_profile(self):  # type: ignore[no-untyped-def]
                return self

            def get_intrinsics(self):  # type: ignore[no-untyped-def]
                i = rs.intrinsics()
                i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = W, H, 50.0, 51.0, 32.0, 24.0
                return i

        return _Profile()


def test_a_colour_frame_paired_with_another_frames_depth_is_dropped() -> None:
    """Under load librealsense's syncer paired colour frame 0 with depth frame 1 (CI): the source
    drops such a pair instead of playing a frame with depth 33 ms off, and counts it."""
    from agribot.sources.realsense import RealSenseSource

    pairs = [(0.0, 33.3), (33.3, 33.3), (66.7, 66.7), (100.0, 133.3), (133.3, 133.3)]
    sets = iter([(c, d) for c, d in pairs])

    class _Set:
        def __init__(self, c: float, d: float) -> None:
            self.c = _FakeFrame(c, np.full((H, W, 3), int(c), np.uint8), rs.format.bgr8)
            self.d = _FakeFrame(d, np.full((H, W), 1500, np.uint16))

        def get_color_frame(self) -> _FakeFrame:
            return self.c

        def get_depth_frame(self) -> _FakeFrame:
            return self.d

    class _Pipe:
        def try_wait_for_frames(self, ms: int):  # type: ignore[no-untyped-def]
            nxt = next(sets, None)
            return (False, None) if nxt is None else (True, _Set(*nxt))

    src = object.__new__(RealSenseSource)
    src._rs, src._pipe, src._live, src._running, src.fps, src.mismatched = rs, _Pipe(), False, True, 30.0, 0
    src._align = type("Align", (), {"process": staticmethod(lambda f: f)})()
    frames = list(src)
    assert [round(f.t * 1000.0, 1) for f in frames] == [0.0, 33.4, 100.0]  # colour 33.3, 66.7, 133.3 from 33.3
    assert src.mismatched == 2
