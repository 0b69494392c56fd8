"""ROS 2 bags through rosbags: a bag written here (CDR-serialised synthetic images) is read back."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from agribot.sources import Intrinsics, SourceError, open_source
from agribot.sources.rosbag import COLOR_TOPIC, DEPTH_TOPIC, INFO_TOPIC

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TS = get_typestore(Stores.LATEST)
W, H = 32, 24
T0 = 1_700_000_000


def _header(stamp_ns: int, frame: str = "camera_color_optical_frame"):
    Time = TS.types["builtin_interfaces/msg/Time"]
    Header = TS.types["std_msgs/msg/Header"]
    return Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame)


def _image(stamp_ns: int, arr: np.ndarray, encoding: str):
    Image = TS.types["sensor_msgs/msg/Image"]
    h, w = arr.shape[:2]
    data = np.ascontiguousarray(arr).view(np.uint8).reshape(-1)
    return Image(header=_header(stamp_ns), height=h, width=w, encoding=encoding, is_bigendian=0,
                 step=data.size // h, data=data)  # fmt: skip


def _info(stamp_ns: int):
    Info = TS.types["sensor_msgs/msg/CameraInfo"]
    RoI = TS.types["sensor_msgs/msg/RegionOfInterest"]
    k = np.array([40.0, 0, 16.5, 0, 41.0, 12.5, 0, 0, 1])
    return Info(header=_header(stamp_ns), height=H, width=W, distortion_model="plumb_bob", d=np.zeros(5), k=k,
                r=np.eye(3).ravel(), p=np.zeros(12), binning_x=0, binning_y=0,
                roi=RoI(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))  # fmt: skip


def colour_of(i: int) -> np.ndarray:
    """Frame i's RGB image: a left half and a right half of known colours."""
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[:, : W // 2] = (10 * i, 100, 200)
    rgb[:, W // 2:] = (250, 5 * i, 30)
    return rgb


def write_bag(path: Path, n: int = 5, depth: str = "16UC1", compressed: bool = False, depth_lag_ns: int = 0) -> None:
    """n colour frames at 10 Hz; depth i is 1.0 + 0.1 i m everywhere except a 0 (no return) hole."""
    with Writer(path, version=9) as w:
        ctype = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
        c = w.add_connection(COLOR_TOPIC, ctype, typestore=TS)
        d = w.add_connection(DEPTH_TOPIC, "sensor_msgs/msg/Image", typestore=TS)
        k = w.add_connection(INFO_TOPIC, "sensor_msgs/msg/CameraInfo", typestore=TS)
        for i in range(n):
            stamp = T0 * 10**9 + i * 100_000_000
            if compressed:
                ok, png = cv2.imencode(".png", cv2.cvtColor(colour_of(i), cv2.COLOR_RGB2BGR))
                assert ok
                Comp = TS.types["sensor_msgs/msg/CompressedImage"]
                msg = Comp(header=_header(stamp), format="png", data=png.reshape(-1))
                w.write(c, stamp, TS.serialize_cdr(msg, ctype))
            else:
                w.write(c, stamp, TS.serialize_cdr(_image(stamp, colour_of(i), "rgb8"), ctype))
            metres = np.full((H, W), 1.0 + 0.1 * i, np.float32)
            metres[:4, :4] = 0.0
            arr = (metres * 1000).round().astype(np.uint16) if depth == "16UC1" else metres
            dstamp = stamp + depth_lag_ns
            w.write(d, dstamp, TS.serialize_cdr(_image(dstamp, arr, depth), "sensor_msgs/msg/Image"))
            w.write(k, stamp, TS.serialize_cdr(_info(stamp), "sensor_msgs/msg/CameraInfo"))


@pytest.mark.parametrize("depth", ["16UC1", "32FC1"])
def test_colour_depth_and_intrinsics_come_back(tmp_path: Path, depth: str) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, depth=depth)
    src = open_source(str(bag))
    assert src.has_depth
    frames = list(src)
    src.close()
    assert len(frames) == 5
    np.testing.assert_allclose([f.t for f in frames], np.arange(5) * 0.1, atol=1e-9)
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(f.color, cv2.cvtColor(colour_of(i), cv2.COLOR_RGB2BGR))  # BGR out
        assert f.depth is not None and f.depth.dtype == np.float32
        assert f.depth[10, 10] == pytest.approx(1.0 + 0.1 * i, abs=1e-3)
        assert f.depth[0, 0] == 0.0
        assert f.intrinsics == Intrinsics(40.0, 41.0, 16.5, 12.5, W, H)


def test_compressed_colour_and_late_depth_are_paired(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, compressed=True, depth_lag_ns=5_000_000)  # depth stamped 5 ms after colour
    frames = list(open_source(str(bag)))
    assert len(frames) == 5
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(f.color, cv2.cvtColor(colour_of(i), cv2.COLOR_RGB2BGR))
        assert f.depth is not None and f.depth[10, 10] == pytest.approx(1.0 + 0.1 * i, abs=1e-3)


def test_depth_too_far_in_time_is_not_paired(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, depth_lag_ns=50_000_000)  # half a frame late: beyond the 20 ms tolerance
    frames = list(open_source(str(bag)))
    assert len(frames) == 5 and all(f.depth is None for f in frames)


def test_topic_choice_and_errors_name_the_bag(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, n=2)
    with pytest.raises(SourceError, match=r"bag: no colour topic '/front/image'.*image topics in the bag"):
        open_source(str(bag), color_topic="/front/image")
    # a db3 file inside a bag folder opens the folder; `rosbag:` forces the reader
    db3 = next(bag.glob("*.db3"))
    assert len(list(open_source(str(db3)))) == 2
    assert len(list(open_source(f"rosbag:{bag}"))) == 2
    with pytest.raises(SourceError, match="no such ROS 2 bag"):
        open_source(f"rosbag:{tmp_path / 'missing'}")
