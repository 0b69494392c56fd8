"""ROS 2 bags (a folder with ``metadata.yaml`` and ``.db3`` or ``.mcap`` files) through rosbags.

Topics (configurable, RealSense ROS wrapper defaults):

- colour: ``sensor_msgs/msg/Image`` (bgr8, rgb8, bgra8, rgba8, mono8) or
  ``sensor_msgs/msg/CompressedImage`` (JPEG/PNG);
- depth aligned to colour: ``sensor_msgs/msg/Image`` 16UC1 / mono16 [mm] or 32FC1 [m];
- ``sensor_msgs/msg/CameraInfo``: K gives fx, fy, cx, cy;
- ``nav_msgs/msg/Odometry`` (``/odom``, used when the bag has it): each frame carries the
  robot's pose at its stamp (interpolated, :mod:`agribot.sources.odometry`), so the replay
  tracks people in the odometry frame while the robot drives (a moving camera).

Each colour image is paired with the depth image whose header stamp is nearest, within
``tolerance`` seconds; colour without a depth that close comes with ``depth=None``. Frame
times are colour header stamps relative to the first.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from agribot.sources.base import Frame, Intrinsics, SourceError, check_frame_size
from agribot.sources.odometry import OdometryTrack, planar_pose

COLOR_TOPIC = "/camera/color/image_raw"
DEPTH_TOPIC = "/camera/aligned_depth_to_color/image_raw"
INFO_TOPIC = "/camera/color/camera_info"
ODOM_TOPIC = "/odom"
ODOM_TYPE = "nav_msgs/msg/Odometry"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
PAIR_TOLERANCE = 0.02  # [s]: under half a frame at 30 fps

_CHANNELS = {"bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4, "mono8": 1, "8uc1": 1, "8uc3": 3,
             "16uc1": 1, "mono16": 1, "32fc1": 1}  # fmt: skip


def is_rosbag2(path: Path) -> bool:
    """A ROS 2 bag folder: holds ``metadata.yaml``."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def _stamp(msg: Any) -> int:
    """A header stamp in integer nanoseconds (a float of epoch seconds loses ~0.1 us)."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def decode_image(msg: Any, msgtype: str, topic: str) -> np.ndarray:
    """A ROS image message -> numpy: colour as BGR uint8 (H, W, 3); depth as float32 [m]."""
    if msgtype.endswith("CompressedImage"):
        if "compresseddepth" in msg.format.lower():
            raise SourceError(f"{topic}: compressedDepth images are not supported; record raw depth")
        img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise SourceError(f"{topic}: cannot decode a {msg.format!r} compressed image")
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return np.ascontiguousarray(img[:, :, :3])
    enc = msg.encoding.lower()
    if enc not in _CHANNELS:
        raise SourceError(f"{topic}: image encoding {msg.encoding!r} is not supported")
    ch = _CHANNELS[enc]
    dtype = {"16uc1": np.uint16, "mono16": np.uint16, "32fc1": np.float32}.get(enc, np.uint8)
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    raw = np.frombuffer(bytes(msg.data), np.uint8)
    if raw.size < h * step or step < w * ch * dt.itemsize:
        raise SourceError(f"{topic}: image data ({raw.size} bytes) does not fit {w}x{h} {msg.encoding}")
    rows = raw[: h * step].reshape(h, step)[:, : w * ch * dt.itemsize]
    img = np.ascontiguousarray(rows).view(dt).reshape(h, w, ch) if ch > 1 else np.ascontiguousarray(rows).view(dt)
    if enc in ("16uc1", "mono16"):
        return img.astype(np.float32) / np.float32(1000.0)  # millimetres -> metres
    if enc == "32fc1":
        return img.astype(np.float32)
    if enc in ("rgb8",):
        return cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    if enc == "rgba8":
        return cv2.cvtColor(img, cv2.COLOR_RGBA2BGR)
    if enc == "bgra8":
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if ch == 1:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(img)


class RosBagSource:
    """Colour (+ aligned depth, + camera_info) from a ROS 2 bag folder.

    ``depth_topic``/``info_topic`` None: use the defaults when the bag has them, else go
    without; an explicitly named topic that the bag lacks is an error naming the topics it has.
    """

    def __init__(self, path: str | Path, color_topic: str | None = None, depth_topic: str | None = None,
                 info_topic: str | None = None, tolerance: float = PAIR_TOLERANCE,
                 odom_topic: str | None = None) -> None:  # fmt: skip
        try:
            from rosbags.rosbag2 import Reader
            from rosbags.typesys import Stores, get_typestore
        except ImportError as exc:
            raise SourceError(f"ROS 2 bags need rosbags: pip install rosbags ({exc})") from None
        p = Path(path)
        if not p.exists():
            raise SourceError(f"{p}: no such ROS 2 bag")
        self.name = str(p)
        try:
            self._reader = Reader(p)
            self._reader.open()
        except Exception as exc:  # rosbags raises its own error types per storage plugin
            raise SourceError(f"{p}: not a readable ROS 2 bag: {exc}") from None
        self._typestore = get_typestore(Stores.LATEST)
        conns = {c.topic: c for c in self._reader.connections}
        images = sorted(t for t, c in conns.items() if c.msgtype in IMAGE_TYPES)

        def pick(topic: str | None, default: str, kind: str, required: bool) -> Any:
            name = topic or default
            if name in conns:
                return conns[name]
            if topic is not None or required:
                self._reader.close()
                raise SourceError(f"{p}: no {kind} topic {name!r}; image topics in the bag: {images or 'none'}")
            return None

        self._color = pick(color_topic, COLOR_TOPIC, "colour", True)
        self._depth = pick(depth_topic, DEPTH_TOPIC, "depth", False)
        self._info = pick(info_topic, INFO_TOPIC, "camera_info", False)
        self._odom = pick(odom_topic, ODOM_TOPIC, "odometry", False)
        if self._odom is not None and self._odom.msgtype != ODOM_TYPE:
            self._reader.close()
            raise SourceError(f"{p}: {self._odom.topic!r} is {self._odom.msgtype}, not {ODOM_TYPE}")
        self.has_odometry = self._odom is not None
        self.has_depth = self._depth is not None
        self.tolerance = tolerance
        n = self._color.msgcount
        dur = self._reader.duration * 1e-9
        self.fps: float | None = (n - 1) / dur if n > 1 and dur > 0 else None
        self.frame_size: tuple[int, int] | None = None  # (width, height) [px] of the first colour image
        try:
            self._intrinsics = self.first_intrinsics = self._first_intrinsics()
            self._check_first_image()
        except SourceError:
            self._reader.close()
            raise

    def _decode(self, conn: Any, raw: bytes) -> Any:
        return self._typestore.deserialize_cdr(raw, conn.msgtype)

    def _first_intrinsics(self) -> Intrinsics | None:
        if self._info is None:
            return None
        for conn, _, raw in self._reader.messages(connections=[self._info]):
            return self._camera_info(self._decode(conn, raw))
        return None

    def _check_first_image(self) -> None:
        """Refuse a bag whose first colour image cannot be decoded or is over
        :data:`~agribot.sources.base.MAX_FRAME_SIDE`; sets ``frame_size``."""
        for conn, _, raw in self._reader.messages(connections=[self._color]):
            img = decode_image(self._decode(conn, raw), conn.msgtype, conn.topic)
            h, w = img.shape[:2]
            check_frame_size(self.name, w, h)
            self.frame_size = (w, h)
            return
        raise SourceError(f"{self.name}: no message on the colour topic {self._color.topic!r}")

    @staticmethod
    def _camera_info(msg: Any) -> Intrinsics | None:
        k = np.asarray(msg.k, float)
        if k.shape != (9,) or k[0] <= 0 or k[4] <= 0:
            return None
        return Intrinsics(float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(msg.width), int(msg.height))

    def __iter__(self) -> Iterator[Frame]:
        wanted = [c for c in (self._color, self._depth, self._info, self._odom) if c is not None]
        odometry = OdometryTrack()
        odom_newest = -1  # [ns] stamp of the newest odometry read
        pending: deque[tuple[int, np.ndarray]] = deque()
        depths: deque[tuple[int, np.ndarray]] = deque(maxlen=8)
        tol = round(self.tolerance * 1e9)
        intr = self._intrinsics
        state = {"t0": None, "index": 0}

        def emit(stamp: int, color: np.ndarray) -> Frame:
            best = min(depths, key=lambda d: abs(d[0] - stamp), default=None)
            depth = best[1] if best is not None and abs(best[0] - stamp) <= tol else None
            if depth is not None and depth.shape != color.shape[:2]:
                raise SourceError(f"{self.name}: depth {depth.shape[::-1]} and colour {color.shape[1::-1]} sizes "
                                  f"differ: use the depth topic aligned to colour")  # fmt: skip
            t0 = state["t0"] = stamp if state["t0"] is None else state["t0"]
            at = odometry.at(stamp)
            frame = Frame(t=(stamp - t0) * 1e-9, index=state["index"], color=color, depth=depth, intrinsics=intr,
                          pose=None if at is None else at.as_tuple())  # fmt: skip
            state["index"] += 1
            return frame

        for conn, _, raw in self._reader.messages(connections=wanted):
            msg = self._decode(conn, raw)
            if conn is self._info:
                intr = self._camera_info(msg) or intr
                continue
            if conn is self._odom:
                odometry.add(_stamp(msg), planar_pose(msg))
                odom_newest = _stamp(msg)
            else:
                img = decode_image(msg, conn.msgtype, conn.topic)
                if conn is self._color:
                    pending.append((_stamp(msg), img))
                else:
                    depths.append((_stamp(msg), img))
            # A colour frame is complete once a depth at least `tolerance` newer has arrived
            # (no closer one can follow), or at once when the bag has no depth; and, with
            # odometry, once an odometry message at or after its stamp has (to interpolate).
            newest = depths[-1][0] if depths else None
            while pending:
                first = pending[0][0]
                depth_done = self._depth is None or (newest is not None and newest > first + tol)
                odom_done = self._odom is None or odom_newest >= first
                if not (depth_done and odom_done) and len(pending) <= 30:
                    break
                yield emit(*pending.popleft())
        while pending:
            yield emit(*pending.popleft())

    def close(self) -> None:
        self._reader.close()
