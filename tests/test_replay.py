"""The robot stack on recordings, end to end through ``agribot run``, with a scripted pose backend.

The recordings (a video file, a ROS 2 bag with aligned depth) carry a simulated worker's
frames; the fake backend returns the simulator's projected keypoints for the frame it is
given, so everything after the pose network -- depth, geometry, tracker, the real neural
gesture and activity recognisers, the tree, control, the outputs -- runs as on real footage.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from replay_fakes import (
    FAKE,
    W,
    depth_image,
    indexed_frame,
    metric_landmarks,
    register_fake,
    simulated_people,
    wave_mission,
    write_video,
)

from agribot.cli import main

MISSION = """name: wave_clip
duration: 60
robot:
  camera: {{pitch_deg: 10, fx: 615, fy: 615}}
recognisers: {{gesture: neural, activity: neural}}
source: {{path: {path}, pose: {pose}}}
expect:
  - {{mode: idle, at: 0.5}}
  - {{mode: {mode}, at: 6}}
"""


@pytest.fixture(scope="module")
def people() -> tuple[list, list]:
    return simulated_people(wave_mission())


def _events(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


def test_video_replay_locks_on_a_wave_and_writes_everything(tmp_path: Path, people: tuple) -> None:
    keypoints, _ = people
    register_fake(keypoints)
    write_video(tmp_path / "clip.avi", len(keypoints))
    # estimated depth gives every joint one depth; the beckoning (arm towards the camera) is read all
    # the same, from the view plane (far away the fused keypoint depths are as flat: the recogniser
    # is trained on them), and the robot follows
    (tmp_path / "wave.yaml").write_text(MISSION.format(path="clip.avi", pose=FAKE, mode="follow"))  # path: relative
    out = tmp_path / "out"
    rc = main(["run", str(tmp_path / "wave.yaml"), "--out", str(out), "--every", "20", "--quiet",
               "--json", str(tmp_path / "m.json")])  # fmt: skip
    assert rc == 0
    events = _events(out)
    ticks = [e for e in events if e["type"] == "tick"]
    assert [e["frame"] for e in ticks] == list(range(len(keypoints)))  # every frame, in order
    locks = [e for e in events if e["type"] == "command_accepted" and e["command"] == "lock"]
    assert locks and locks[0]["gesture"] == "left_hand_wave" and 1.0 < locks[0]["t"] < 4.0
    assert any(e["type"] == "mode_change" and e["to"] == "locked" for e in events)
    seen = [p for e in ticks for p in e["people"]]
    assert seen and all(p["depth"] == "body_height" for p in seen)
    locked = [e for e in ticks if e["locked_track"] is not None]
    assert locked and all(e["depth"] == "estimated" for e in locked)
    # the skeleton estimate of a 1.7 m worker standing 3.5 m ahead (following point: nearest hip)
    dist = np.array([e["distance_m"] for e in locked])
    assert np.all(np.abs(dist - 3.5) < 0.35)
    assert all(e["v"] == 0.0 for e in locked if e["mode"] == "locked")  # holding: nothing to drive
    follow = [e for e in events if e["type"] == "command_accepted" and e["command"] == "follow"]
    assert follow and follow[0]["gesture"] == "left_hand_come"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics == json.loads((tmp_path / "m.json").read_text())
    assert metrics["annotated_pngs"] == 4
    assert metrics["frames_processed"] == len(keypoints) and metrics["fps"] > 0
    assert metrics["depth_estimated"] and metrics["time_in_mode_s"]["locked"] > 2.0
    assert set(metrics["stages"]) == {"source", "pose", "perception", "recognisers", "tree", "control"}
    assert all(e["passed"] for e in metrics["expectations"]) and len(metrics["expectations"]) == 2
    assert (out / "report.png").stat().st_size > 10_000
    pngs = sorted((out / "frames").glob("frame_*.png"))
    assert [p.name for p in pngs] == [f"frame_{i:06d}.png" for i in (0, 20, 40, 60)]
    img = cv2.imread(str(pngs[-1]))
    assert img.shape == (480, W, 3)
    assert not np.array_equal(img[:, :, 1], img[:, :, 0])  # the skeleton and labels are drawn in colour
    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(keypoints)
    cap.release()


def _write_rgbd_bag(path: Path, keypoints: list, depths: list) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.LATEST)
    Time, Header = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    Image, Info = ts.types["sensor_msgs/msg/Image"], ts.types["sensor_msgs/msg/CameraInfo"]
    RoI = ts.types["sensor_msgs/msg/RegionOfInterest"]

    def image(stamp: int, arr: np.ndarray, enc: str):
        data = np.ascontiguousarray(arr).view(np.uint8).reshape(-1)
        return Image(header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="c"),
                     height=arr.shape[0], width=arr.shape[1], encoding=enc, is_bigendian=0,
                     step=data.size // arr.shape[0], data=data)  # fmt: skip

    with Writer(path, version=9) as w:
        c = w.add_connection("/camera/color/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        d = w.add_connection("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        k = w.add_connection("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", typestore=ts)
        for i, (kp, dp) in enumerate(zip(keypoints, depths, strict=True)):
            stamp = 10**18 + i * 10**8
            mm = (depth_image(kp, dp) * 1000).round().astype(np.uint16)
            info = Info(header=Header(stamp=Time(sec=stamp // 10**9, nanosec=0), frame_id="c"), height=480,
                        width=640, distortion_model="plumb_bob", d=np.zeros(5),
                        k=np.array([615.0, 0, 320, 0, 615, 240, 0, 0, 1]), r=np.eye(3).ravel(), p=np.zeros(12),
                        binning_x=0, binning_y=0, roi=RoI(x_offset=0, y_offset=0, height=0, width=0,
                                                          do_rectify=False))  # fmt: skip
            w.write(k, stamp, ts.serialize_cdr(info, "sensor_msgs/msg/CameraInfo"))
            w.write(c, stamp, ts.serialize_cdr(image(stamp, indexed_frame(i), "bgr8"), "sensor_msgs/msg/Image"))
            w.write(d, stamp, ts.serialize_cdr(image(stamp, mm, "16UC1"), "sensor_msgs/msg/Image"))


def test_rgbd_bag_replay_uses_measured_depth(tmp_path: Path, people: tuple) -> None:
    pytest.importorskip("rosbags")
    keypoints, depths = people
    register_fake(keypoints)
    _write_rgbd_bag(tmp_path / "bag", keypoints, depths)
    out = tmp_path / "out"
    # no mission file: the default camera is pitched 20 deg; the bag's camera_info gives fx
    mission = tmp_path / "m.yaml"
    mission.write_text("name: rgbd\nduration: 60\nrobot: {camera: {pitch_deg: 10}}\n")
    rc = main(["run", str(mission), "--source", str(tmp_path / "bag"), "--pose", FAKE, "--out", str(out),
               "--quiet", "--no-video", "--every", "1000"])  # fmt: skip
    assert rc == 0
    events = _events(out)
    assert any(e["type"] == "command_accepted" and e["command"] == "lock" for e in events)
    locked = [e for e in events if e["type"] == "tick" and e["locked_track"] is not None]
    assert locked and all(e["depth"] == "measured" for e in locked)
    # measured depth: the tracked following point within a few centimetres of the true 3.5 m
    assert np.all(np.abs(np.array([e["distance_m"] for e in locked]) - 3.5) < 0.12)
    assert not (out / "annotated.mp4").exists() and len(list((out / "frames").glob("*.png"))) == 1


def test_ticks_take_the_newest_frame_at_the_mission_rate(tmp_path: Path, people: tuple) -> None:
    keypoints, _ = people
    register_fake([kp for kp in keypoints for _ in range(3)])  # the same scene at 30 fps
    write_video(tmp_path / "fast.avi", 3 * len(keypoints), fps=30.0)
    out = tmp_path / "out"
    rc = main(["run", "--source", str(tmp_path / "fast.avi"), "--pose", FAKE, "--out", str(out), "--quiet",
               "--no-video", "--no-report", "--max-frames", "25"])  # fmt: skip
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["frames_processed"] == 25 and m["frames_read"] == 73  # frames 0, 3, 6, ..., 72
    ticks = [e for e in _events(out) if e["type"] == "tick"]
    assert [e["frame"] for e in ticks] == list(range(0, 75, 3))
    assert not (out / "report.png").exists()


def test_unusable_runs_exit_2_and_say_why(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    register_fake([])
    write_video(tmp_path / "clip.avi", 3)
    bad = tmp_path / "oracle.yaml"
    bad.write_text("name: x\nduration: 5\nrecognisers: {gesture: oracle}\nsource: {path: clip.avi}\n")
    assert main(["run", str(bad)]) == 2
    assert "'oracle' needs the simulator's ground truth" in capsys.readouterr().err
    assert main(["run", "--source", str(tmp_path / "missing.mp4"), "--pose", FAKE]) == 2
    assert "missing.mp4: no such file" in capsys.readouterr().err
    assert main(["run", "--source", str(tmp_path / "clip.avi"), "--pose", "no-such-backend"]) == 2
    assert "unknown pose backend 'no-such-backend'" in capsys.readouterr().err
    expects_truth = tmp_path / "locked.yaml"
    expects_truth.write_text(f"name: y\nduration: 5\nsource: {{path: {tmp_path / 'clip.avi'}, pose: {FAKE}}}\n"
                             "expect: [{min_gap: 0.3}]\n")  # fmt: skip
    assert main(["run", str(expects_truth), "--out", str(tmp_path / "o"), "--no-video"]) == 0
    assert "not checked on a recording (they need ground truth): ExpectMinGap" in capsys.readouterr().out
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["expectations"] == []
    assert main(["run"]) == 2
    assert main(["run", "--source", str(tmp_path / "clip.avi"), "--pose", FAKE, "--every", "0"]) == 2
    assert "at least 1" in capsys.readouterr().err


def test_bench_row_says_skipped_without_mediapipe() -> None:
    try:
        import mediapipe  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("mediapipe is installed: the row is measured (tests/test_replay_mediapipe.py)")
    from agribot.replay.bench import measure_replay

    r = measure_replay()
    assert "skipped" in r and "mediapipe" in r["skipped"]


def test_metric_landmarks_estimate_the_distance_without_depth(tmp_path: Path, people: tuple) -> None:
    keypoints, depths = people
    metric = [[metric_landmarks(kp, d) for kp, d in zip(kps, ds, strict=True)]
              for kps, ds in zip(keypoints, depths, strict=True)]
    backend = register_fake(keypoints, metric)
    write_video(tmp_path / "clip.avi", len(keypoints))
    # per-joint depth from the landmarks: the beckoning (arm towards the camera) is read, the robot follows
    (tmp_path / "wave.yaml").write_text(MISSION.format(path="clip.avi", pose=FAKE, mode="follow"))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "wave.yaml"), "--out", str(out), "--quiet", "--no-video"]) == 0
    assert backend.seen == list(range(len(keypoints)))  # the source handed over every frame, in order
    events = _events(out)
    ticks = [e for e in events if e["type"] == "tick"]
    assert all(p["depth"] == "metric" for e in ticks for p in e["people"])
    locked = [e for e in ticks if e["locked_track"] is not None]
    assert locked and all(e["depth"] == "estimated" for e in locked)
    # weak perspective on exact landmarks: within a few centimetres of the true 3.5 m
    assert np.all(np.abs(np.array([e["distance_m"] for e in locked]) - 3.5) < 0.1)
    follow = [e for e in events if e["type"] == "command_accepted" and e["command"] == "follow"]
    assert follow and follow[0]["gesture"] == "left_hand_come"
    # following a worker 3.5 m away with a 2.0 m goal (1.4 + L/2): the robot would drive forward
    driving = [e["v"] for e in ticks if e["mode"] == "follow"]
    assert driving and max(driving) > 0.2 and min(driving) >= 0.0
