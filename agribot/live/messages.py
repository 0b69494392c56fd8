"""ROS 2 messages as CDR bytes, through the ``rosbags`` typestore (no ROS installation needed).

What goes on the wire between agribot and a robot (zenoh-bridge-ros2dds carries each
message's CDR serialisation, with its 4-byte encapsulation header, as the Zenoh payload):

- in: ``sensor_msgs/msg/Image`` (colour, aligned depth), ``sensor_msgs/msg/CameraInfo``,
  ``nav_msgs/msg/Odometry``, ``sensor_msgs/msg/NavSatFix``, ``std_msgs/msg/Bool`` or
  ``std_msgs/msg/Empty`` (the operator's e-stop reset);
- out: ``geometry_msgs/msg/Twist`` or ``TwistStamped`` (``cmd_vel``), ``std_msgs/msg/String``
  (the state as JSON), ``diagnostic_msgs/msg/DiagnosticArray``.

Stamps are integer nanoseconds of the robot's clock. Builders make the messages a scripted
robot (the tests, the benchmark) publishes; decoders turn what arrives into numpy/plain values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from agribot.core.sensing import Intrinsics
from agribot.sources.odometry import PlanarPose, planar_pose, stamp_ns
from agribot.sources.rosbag import decode_image

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY = "nav_msgs/msg/Odometry"
NAVSATFIX = "sensor_msgs/msg/NavSatFix"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
STRING = "std_msgs/msg/String"
BOOL = "std_msgs/msg/Bool"
EMPTY = "std_msgs/msg/Empty"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The rosbags typestore of the latest ROS 2 distribution's message definitions."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.LATEST)


def _t(name: str) -> Any:
    return typestore().types[name]


def serialize(msg: Any) -> bytes:
    """A rosbags message object -> CDR bytes (little-endian, with the encapsulation header)."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def deserialize(data: bytes, msgtype: str) -> Any:
    """CDR bytes -> the rosbags message object of ``msgtype``; malformed bytes raise."""
    return typestore().deserialize_cdr(data, msgtype)


def header(stamp: int, frame_id: str = "") -> Any:
    """A ``std_msgs/msg/Header`` stamped ``stamp`` [ns]."""
    return _t("std_msgs/msg/Header")(stamp=_t("builtin_interfaces/msg/Time")(sec=stamp // 1_000_000_000,
                                                                             nanosec=stamp % 1_000_000_000),
                                     frame_id=frame_id)  # fmt: skip


# --------------------------------------------------------------------------- builders (robot side)
def image_msg(stamp: int, array: np.ndarray, encoding: str, frame_id: str = "camera_color_optical_frame") -> Any:
    """An Image from ``array``: (H, W, 3) uint8 for bgr8/rgb8, (H, W) uint16 [mm] for 16UC1, float32 [m] for 32FC1."""
    h, w = array.shape[:2]
    data = np.ascontiguousarray(array).view(np.uint8).reshape(-1)
    return _t(IMAGE)(header=header(stamp, frame_id), height=h, width=w, encoding=encoding, is_bigendian=0,
                     step=data.size // h, data=data)  # fmt: skip


def camera_info_msg(stamp: int, intr: Intrinsics, frame_id: str = "camera_color_optical_frame") -> Any:
    """A CameraInfo with K from ``intr`` (no distortion)."""
    k = np.array([intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0])
    p = np.array([intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = _t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return _t(CAMERA_INFO)(header=header(stamp, frame_id), height=intr.height, width=intr.width,
                           distortion_model="plumb_bob", d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p,
                           binning_x=0, binning_y=0, roi=roi)  # fmt: skip


def odometry_msg(stamp: int, pose: PlanarPose, frame_id: str = "odom", child: str = "base_link") -> Any:
    """An Odometry at planar ``pose`` (yaw as a quaternion about z) with its forward speed and yaw rate."""
    v3, q = _t("geometry_msgs/msg/Vector3"), _t("geometry_msgs/msg/Quaternion")
    point = _t("geometry_msgs/msg/Point")(x=pose.x, y=pose.y, z=0.0)
    orient = q(x=0.0, y=0.0, z=math.sin(pose.heading / 2), w=math.cos(pose.heading / 2))
    cov = np.zeros(36)
    p = _t("geometry_msgs/msg/PoseWithCovariance")(pose=_t("geometry_msgs/msg/Pose")(position=point,
                                                                                    orientation=orient),
                                                   covariance=cov)  # fmt: skip
    tw = _t("geometry_msgs/msg/TwistWithCovariance")(twist=_t(TWIST)(linear=v3(x=pose.v, y=0.0, z=0.0),
                                                                    angular=v3(x=0.0, y=0.0, z=pose.w)),
                                                     covariance=cov)  # fmt: skip
    return _t(ODOMETRY)(header=header(stamp, frame_id), child_frame_id=child, pose=p, twist=tw)


def navsatfix_msg(stamp: int, lat: float, lon: float, alt: float = 0.0, status: int = 0) -> Any:
    """A NavSatFix [deg, deg, m]; ``status`` 0 fix, -1 no fix (sensor_msgs/NavSatStatus)."""
    st = _t("sensor_msgs/msg/NavSatStatus")(status=status, service=1)
    return _t(NAVSATFIX)(header=header(stamp, "gps"), status=st, latitude=lat, longitude=lon, altitude=alt,
                         position_covariance=np.zeros(9), position_covariance_type=0)  # fmt: skip


def bool_msg(value: bool) -> Any:
    """A std_msgs/Bool."""
    return _t(BOOL)(data=bool(value))


def empty_msg() -> Any:
    """A std_msgs/Empty."""
    return _t(EMPTY)()


# --------------------------------------------------------------------------- builders (agribot side)
def twist_msg(v: float, w: float) -> Any:
    """A Twist: ``v`` [m/s] forward (linear.x), ``w`` [rad/s] yaw rate (angular.z), base_link frame."""
    v3 = _t("geometry_msgs/msg/Vector3")
    return _t(TWIST)(linear=v3(x=float(v), y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=float(w)))


def twist_stamped_msg(v: float, w: float, stamp: int, frame_id: str = "base_link") -> Any:
    """A TwistStamped: :func:`twist_msg` with a header."""
    return _t(TWIST_STAMPED)(header=header(stamp, frame_id), twist=twist_msg(v, w))


def string_msg(text: str) -> Any:
    """A std_msgs/String."""
    return _t(STRING)(data=text)


def diagnostic_array_msg(stamp: int, level: int, name: str, message: str, values: dict[str, str],
                         hardware_id: str = "agribot") -> Any:  # fmt: skip
    """A DiagnosticArray with one status: ``level`` 0 OK, 1 WARN, 2 ERROR, 3 STALE."""
    kv = _t("diagnostic_msgs/msg/KeyValue")
    pairs = [kv(key=k, value=v) for k, v in values.items()]
    status = _t("diagnostic_msgs/msg/DiagnosticStatus")(level=int(level), name=name, message=message,
                                                         hardware_id=hardware_id, values=pairs)  # fmt: skip
    return _t(DIAGNOSTIC_ARRAY)(header=header(stamp), status=[status])


# --------------------------------------------------------------------------- decoders
@dataclass(frozen=True)
class StampedImage:
    """A decoded image: colour BGR uint8 (H, W, 3) or depth float32 (H, W) [m]; ``stamp`` [ns]."""

    stamp: int
    array: np.ndarray


def decode_image_bytes(data: bytes, topic: str) -> StampedImage:
    """Image CDR bytes -> :class:`StampedImage` (encodings as :func:`agribot.sources.rosbag.decode_image`)."""
    msg = deserialize(data, IMAGE)
    return StampedImage(stamp_ns(msg), decode_image(msg, IMAGE, topic))


def decode_camera_info(data: bytes) -> Intrinsics | None:
    """CameraInfo CDR bytes -> intrinsics from K (None when K is unset)."""
    msg = deserialize(data, CAMERA_INFO)
    k = np.asarray(msg.k, float)
    if k.shape != (9,) or not (k[0] > 0 and k[4] > 0):
        return None
    return Intrinsics(float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(msg.width), int(msg.height))


def decode_odometry(data: bytes) -> tuple[int, PlanarPose]:
    """Odometry CDR bytes -> (stamp [ns], planar pose in the odometry frame)."""
    msg = deserialize(data, ODOMETRY)
    return stamp_ns(msg), planar_pose(msg)


@dataclass(frozen=True)
class Fix:
    """A GNSS fix: WGS84 ``lat``, ``lon`` [deg], ``alt`` [m]; ``ok`` when the receiver has a fix."""

    stamp: int
    lat: float
    lon: float
    alt: float
    ok: bool


def decode_navsatfix(data: bytes) -> Fix:
    """NavSatFix CDR bytes -> :class:`Fix` (status < 0 or a non-finite position: no fix)."""
    msg = deserialize(data, NAVSATFIX)
    ok = int(msg.status.status) >= 0 and all(math.isfinite(x) for x in (msg.latitude, msg.longitude))
    return Fix(stamp_ns(msg), float(msg.latitude), float(msg.longitude), float(msg.altitude), ok)


def decode_reset(data: bytes, reset_type: str) -> bool:
    """Whether reset-topic CDR bytes ask for the e-stop reset: a Bool that is true, or any Empty."""
    if reset_type == "empty":
        deserialize(data, EMPTY)
        return True
    return bool(deserialize(data, BOOL).data)


def decode_twist(data: bytes, stamped: bool) -> tuple[float, float]:
    """Twist or TwistStamped CDR bytes -> (v [m/s], w [rad/s])."""
    msg = deserialize(data, TWIST_STAMPED if stamped else TWIST)
    tw = msg.twist if stamped else msg
    return float(tw.linear.x), float(tw.angular.z)
