"""Video files through OpenCV: frames, timing, intrinsics and errors naming the file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from replay_fakes import decode_index, write_video

from agribot.sources import Intrinsics, SourceError, open_source
from agribot.sources.base import DEFAULT_HFOV_DEG


def test_video_file_yields_every_frame_in_order_with_times(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.avi", 12, fps=20.0)
    src = open_source(str(path))
    assert src.fps == pytest.approx(20.0)
    assert not src.has_depth
    frames = list(src)
    src.close()
    assert [decode_index(f.color) for f in frames] == list(range(12))
    assert [f.index for f in frames] == list(range(12))
    np.testing.assert_allclose([f.t for f in frames], np.arange(12) / 20.0)
    f = frames[0]
    assert f.color.shape == (480, 640, 3) and f.color.dtype == np.uint8
    assert f.depth is None and f.intrinsics is None


def test_given_intrinsics_are_scaled_to_the_stream(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.avi", 2)
    intr = Intrinsics(1230.0, 1230.0, 640.0, 480.0, 1280, 960)  # calibrated at twice the size
    frame = next(iter(open_source(str(path), intrinsics=intr)))
    assert frame.intrinsics == Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480)


def test_default_field_of_view() -> None:
    intr = Intrinsics.from_fov(640, 480)
    assert intr.fx == pytest.approx(320.0 / np.tan(np.radians(DEFAULT_HFOV_DEG / 2)))
    assert (intr.cx, intr.cy) == (320.0, 240.0)
    assert Intrinsics.from_fov(640, 480, 90.0).fx == pytest.approx(320.0)


def test_missing_and_unreadable_files_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match=r"nowhere\.mp4"):
        open_source(str(tmp_path / "nowhere.mp4"))
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"this is not a video" * 10)
    with pytest.raises(SourceError, match=r"junk\.mp4"):
        list(open_source(str(junk)))
    other = tmp_path / "notes.txt"
    other.write_text("hello")
    with pytest.raises(SourceError, match=r"notes\.txt.*unknown source type"):
        open_source(str(other))
    with pytest.raises(SourceError, match="camera:N"):
        open_source("camera:front")
    (tmp_path / "folder").mkdir()
    with pytest.raises(SourceError, match="not a ROS 2 bag"):
        open_source(str(tmp_path / "folder"))


def test_grey_video_comes_out_bgr(tmp_path: Path) -> None:
    path = tmp_path / "grey.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48), isColor=False)
    for _ in range(3):
        writer.write(np.full((48, 64), 200, np.uint8))
    writer.release()
    frames = list(open_source(str(path)))
    assert len(frames) == 3
    assert frames[0].color.shape == (48, 64, 3)
    assert abs(int(frames[0].color[24, 32, 0]) - 200) < 8
