"""The live runner's parts that need no stack: keys, CDR against rosbags, mailboxes, config, odometry."""

from __future__ import annotations

import itertools
import math
import threading
from pathlib import Path

import numpy as np
import pytest

from agribot.live import messages as m
from agribot.live.config import LiveConfig, LiveConfigError, parse_live, split_robot_yaml
from agribot.live.keys import bridge_key
from agribot.live.latch import EStopLatch
from agribot.live.mailbox import Latest
from agribot.live.pose_worker import TickGate
from agribot.sources.base import Intrinsics
from agribot.sources.odometry import OdometryTrack, PlanarPose, yaw_of_quaternion

rosbags = pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TS = get_typestore(Stores.LATEST)


def test_keys_are_the_bridges_topic_names_without_the_leading_slash_under_its_namespace() -> None:
    assert bridge_key("/camera/color/image_raw") == "camera/color/image_raw"
    assert bridge_key("/cmd_vel", "/bot1") == "bot1/cmd_vel"
    assert bridge_key("/tf", "/farm/bot2/") == "farm/bot2/tf"  # absolute names get the namespace too
    with pytest.raises(ValueError):
        bridge_key("cmd_vel")


def test_relative_topics_resolve_in_the_namespace() -> None:
    cfg = LiveConfig.model_validate({"namespace": "/bot1", "topics": {"cmd_vel": "cmd_vel", "odom": "~/odom"}})
    assert cfg.resolve(cfg.topics.cmd_vel) == "/bot1/cmd_vel"
    assert cfg.resolve(cfg.topics.odom) == "/bot1/odom"
    assert cfg.resolve(cfg.topics.color) == "/camera/color/image_raw"


def test_our_cdr_is_what_rosbags_reads_and_writes() -> None:
    stamp = 1_700_000_000_123_456_789
    bgr = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    raw = m.serialize(m.image_msg(stamp, bgr, "bgr8"))
    msg = TS.deserialize_cdr(raw, "sensor_msgs/msg/Image")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
    assert (msg.width, msg.height, msg.encoding, msg.step) == (6, 4, "bgr8", 18)
    img = m.decode_image_bytes(raw, "/c")
    assert img.stamp == stamp and np.array_equal(img.array, bgr)
    # depth as 16UC1 millimetres and 32FC1 metres, serialised by rosbags itself
    mm = np.array([[1000, 2500], [0, 65535]], np.uint16)
    Image = TS.types["sensor_msgs/msg/Image"]
    hdr = m.header(stamp)
    for arr, enc, want in ((mm, "16UC1", mm / 1000.0), (mm / 1000.0, "32FC1", mm / 1000.0)):
        arr = np.ascontiguousarray(arr.astype(np.float32) if enc == "32FC1" else arr)
        data = arr.view(np.uint8).reshape(-1)
        ros = Image(header=hdr, height=2, width=2, encoding=enc, is_bigendian=0, step=data.size // 2, data=data)
        got = m.decode_image_bytes(bytes(TS.serialize_cdr(ros, "sensor_msgs/msg/Image")), "/d").array
        assert np.allclose(got, want, atol=1e-6)
    # camera info, odometry, fix, twist, string, bool, empty, diagnostics
    intr = Intrinsics(600.0, 601.0, 320.5, 239.5, 640, 480)
    assert m.decode_camera_info(m.serialize(m.camera_info_msg(stamp, intr))) == intr
    pose = PlanarPose(1.5, -2.0, 2.5, 0.4, -0.2)
    raw = m.serialize(m.odometry_msg(stamp, pose))
    ros = TS.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
    assert ros.child_frame_id == "base_link" and ros.pose.pose.position.x == 1.5
    got_stamp, got = m.decode_odometry(raw)
    assert got_stamp == stamp and got.x == 1.5 and got.y == -2.0 and math.isclose(got.heading, 2.5)
    assert (got.v, got.w) == (0.4, -0.2)
    fix = m.decode_navsatfix(m.serialize(m.navsatfix_msg(stamp, 39.36, 22.94, 80.0)))
    assert (fix.lat, fix.lon, fix.alt, fix.ok) == (39.36, 22.94, 80.0, True)
    assert not m.decode_navsatfix(m.serialize(m.navsatfix_msg(stamp, 39.36, 22.94, status=-1))).ok
    tw = TS.deserialize_cdr(m.serialize(m.twist_msg(0.25, -0.5)), "geometry_msgs/msg/Twist")
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == (0.25, 0.0, -0.5)
    ts = TS.deserialize_cdr(m.serialize(m.twist_stamped_msg(0.25, -0.5, stamp, "base_footprint")),
                            "geometry_msgs/msg/TwistStamped")  # fmt: skip
    assert ts.header.frame_id == "base_footprint" and ts.twist.angular.z == -0.5
    ros_twist = TS.types["geometry_msgs/msg/Twist"](linear=tw.linear, angular=tw.angular)
    assert m.decode_twist(bytes(TS.serialize_cdr(ros_twist, "geometry_msgs/msg/Twist")), False) == (0.25, -0.5)
    assert TS.deserialize_cdr(m.serialize(m.string_msg('{"mode": "idle"}')), "std_msgs/msg/String").data == (
        '{"mode": "idle"}')
    assert m.decode_reset(bytes(TS.serialize_cdr(TS.types["std_msgs/msg/Bool"](data=True), "std_msgs/msg/Bool")),
                          "bool")  # fmt: skip
    assert not m.decode_reset(m.serialize(m.bool_msg(False)), "bool")
    assert m.decode_reset(m.serialize(m.empty_msg()), "empty")
    diag = TS.deserialize_cdr(m.serialize(m.diagnostic_array_msg(stamp, 2, "agribot: stack", "camera stale",
                                                                  {"mode": "follow"})),
                              "diagnostic_msgs/msg/DiagnosticArray")  # fmt: skip
    st = diag.status[0]
    assert (st.level, st.name, st.message, st.values[0].key, st.values[0].value) == (
        2, "agribot: stack", "camera stale", "mode", "follow")


def test_a_malformed_message_raises() -> None:
    with pytest.raises(Exception):  # noqa: B017 - rosbags raises several types for truncated CDR
        m.decode_odometry(m.serialize(m.odometry_msg(0, PlanarPose(0, 0, 0)))[:20])


def test_latest_mailbox_keeps_only_the_newest_and_counts_the_dropped() -> None:
    box: Latest[int] = Latest()
    assert box.take(timeout=0.01) is None and box.age() == math.inf
    for i in range(5):
        box.put(i)
    got = box.take(timeout=0.1)
    assert got is not None and got.item == 4 and box.dropped == 4 and box.received == 5
    assert box.take(timeout=0.01) is None  # nothing new
    threading.Timer(0.05, box.put, args=(9,)).start()
    later = box.take(timeout=2.0)
    assert later is not None and later.item == 9


def test_tick_gate_takes_the_first_image_at_or_after_each_tick() -> None:
    gate = TickGate(0.1)
    stamps = [i / 30 for i in range(30)]  # a 30 Hz camera for one second
    due = [t for t in stamps if gate.due(t)]
    assert len(due) == 10 and all(0.09 < b - a < 0.14 for a, b in itertools.pairwise(due))


def test_odometry_track_interpolates_between_stamps_and_holds_at_the_ends() -> None:
    track = OdometryTrack()
    assert track.at(0) is None
    track.add(1_000, PlanarPose(0.0, 0.0, math.pi - 0.1))
    track.add(2_000, PlanarPose(1.0, 2.0, -math.pi + 0.1))  # across +-pi: the short way round
    mid = track.at(1_500)
    assert mid is not None and (mid.x, mid.y) == (0.5, 1.0) and abs(abs(mid.heading) - math.pi) < 1e-9
    assert track.at(0).x == 0.0 and track.at(5_000).x == 1.0
    assert math.isclose(yaw_of_quaternion(0.0, 0.0, math.sin(0.3), math.cos(0.3)), 0.6)


def test_live_config_defaults_are_ros_and_the_yaml_section_is_strict(tmp_path: Path) -> None:
    cfg = LiveConfig()
    t = cfg.topics
    assert (t.color, t.depth, t.camera_info, t.odom, t.gnss, t.cmd_vel) == (
        "/camera/color/image_raw", "/camera/aligned_depth_to_color/image_raw", "/camera/color/camera_info",
        "/odom", "/fix", "/cmd_vel")  # fmt: skip
    assert cfg.stale.camera == 0.5 and cfg.stale.odom == 0.5 and cfg.cmd_type == "twist"
    f = tmp_path / "robot.yaml"
    f.write_text("name: field\nlive:\n  cmd_type: twist_stamped\n  stale: {camera: 0.3}\n"
                 "  camera: {height: 1.2, pitch_deg: 15, offset: [0.4, 0.0]}\n")  # fmt: skip
    rest, live = split_robot_yaml(f)
    assert rest == {"name": "field"} and live.cmd_type == "twist_stamped" and live.stale.camera == 0.3
    assert live.camera.offset == (0.4, 0.0) and live.stop_limit == 0.3
    with pytest.raises(LiveConfigError, match=r"live\.stale\.camera"):
        parse_live({"stale": {"camera": -1}})
    with pytest.raises(LiveConfigError, match=r"live\.topics\.cmd_vel"):
        parse_live({"topics": {"cmd_vel": "/bad topic"}})
    with pytest.raises(LiveConfigError, match=r"live\.spare"):
        parse_live({"spare": 1})


def test_estop_latch_survives_a_new_object_and_only_clear_unlatches(tmp_path: Path) -> None:
    latch = EStopLatch(tmp_path / "estop.latch")
    assert not latch.latched and not latch.clear()
    latch.engage("both hands waved")
    again = EStopLatch(tmp_path / "estop.latch")  # a restarted stack
    assert again.latched
    assert again.clear() and not latch.latched


def test_output_never_sends_a_command_once_a_fault_is_active() -> None:
    from agribot.live.watchdog import CommandOutput

    sent: list[tuple[float, float]] = []
    out = CommandOutput(lambda v, w: sent.append((v, w)))
    assert out.command(0.4, 0.1) and sent == [(0.4, 0.1)]
    out.set_faults(("camera stale",))
    assert not out.command(0.4, 0.1)
    assert sent[1:] == [(0.0, 0.0), (0.0, 0.0)]
    out.set_faults(())
    assert out.command(0.3, 0.0)
    out.close()
    assert sent[-1] == (0.0, 0.0) and not out.command(0.5, 0.0) and sent[-1] == (0.0, 0.0)
    assert out.stats.passed == 2 and out.stats.zeros == 3
