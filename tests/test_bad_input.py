"""Bad input to ``agribot run``: exit 2, one line per problem naming file, line and field,
no traceback, nothing written; checked before anything runs. Atomic, ordinary-mode outputs."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
from replay_fakes import FAKE, register_fake, write_video

from agribot import mission as schema
from agribot import output
from agribot.cli import main
from agribot.core.vocabulary import Mode
from agribot.mission import MODES, MissionError, load_mission, parse_mission, with_overrides
from agribot.output import reserve_temp, unwritable, write_atomic
from agribot.replay.cli import recording_name

GOOD = "name: ok\nduration: 5\n"
FAST = "recognisers: {gesture: oracle, activity: oracle}\nperception: {leg_prediction: false}\n"
WORKER = "workers:\n  - id: ana\n    pose: [3, 0, 3.14]\n    script:\n"

#: case -> (mission file text or bytes, what stderr must name: "LINE:" and/or field paths, messages)
FILES: dict[str, tuple[str | bytes, tuple[str, ...]]] = {
    # encoding, characters, YAML structure, size
    "not_utf8": (b"name: ok\nduration: 5\ndescription: caf\xe9\n", (":3:", "not UTF-8", "0xe9")),
    "control_character": (GOOD + "description: bell\x07\n", (":3:", "control character U+0007")),
    "duplicate_key": (
        GOOD + "robot:\n  max_speed: 1.0\n  max_speed: 2.0\n",
        (":5:", "duplicate key 'max_speed'", "first at line 4"),
    ),
    "duplicate_top_key": ("name: ok\nduration: 5\nduration: 1\n", (":3:", "duplicate key 'duration'", "line 2")),
    "alias": (GOOD + "robot: &r {max_speed: 1.0}\nsafety: *r\n", (":4:", "alias *r")),
    "deep_nesting": (GOOD + "description: " + "[" * 25 + "]" * 25 + "\n", (":3:", "deeper than 20")),
    "over_1_mib": (GOOD + "description: '" + "a" * (1 << 20) + "'\n", ("at most 1048576 bytes",)),
    "too_many_values": (GOOD + "description: [" + "1," * 100_001 + "]\n", (":3:", "more than 100000 values")),
    # strict types
    "bool_as_duration": ("name: ok\nduration: true\n", (":2:", "duration", "got bool")),
    "string_as_number": ("name: ok\nduration: '5'\n", (":2:", "duration", "got str")),
    "float_as_int": (GOOD + "seed: 1.5\n", (":3:", "seed", "integer")),
    "bool_as_int": (GOOD + "seed: true\n", (":3:", "seed", "integer")),
    "int_as_bool": (GOOD + "perception: {leg_prediction: 1}\n", (":3:", "perception.leg_prediction")),
    "float_camera_size": (GOOD + "robot: {camera: {size: [640.0, 480]}}\n", (":3:", "robot.camera.size.0")),
    # expectation values
    "mode_typo": (GOOD + "expect:\n  - {mode: folow, at: 3}\n", (":4:", "expect.0.mode", "'follow'")),
    # NaN / inf
    "nan_gain": (GOOD + "following: {kp: .nan}\n", (":3:", "following.kp", "finite")),
    "inf_pose": (GOOD + "robot: {pose: [.inf, 0, 0]}\n", (":3:", "robot.pose.0", "finite")),
    "inf_length": (GOOD + "robot: {length: .inf}\n", (":3:", "robot.length", "finite")),
    "nan_walk_to": (GOOD + WORKER + "      - {walk_to: [.nan, 1]}\n", (":7:", "workers.0.script.0.walk_to.0")),
    "inf_turn": (GOOD + WORKER + "      - {turn: .inf}\n", (":7:", "workers.0.script.0.turn", "finite")),
    "nan_confusion": (
        GOOD + "recognisers: {activity: {family: oracle, confusion: {loading: {walking: .nan}}}}\n",
        (":3:", "recognisers.activity.confusion.loading.walking"),
    ),
    # physical bounds
    "max_speed_1e9": (GOOD + "robot: {max_speed: 1e9}\n", (":3:", "robot.max_speed", "less than or equal to 3")),
    "max_accel_1e9": (GOOD + "robot: {max_accel: 1.0e9}\n", (":3:", "robot.max_accel")),
    "cruise_speed_1e9": (GOOD + "navigation: {cruise_speed: 1e9}\n", (":3:", "navigation.cruise_speed")),
    "min_gap_1e-9": (GOOD + "safety: {min_gap: 1e-9}\n", (":3:", "safety.min_gap", "0.3")),
    "near_speed_1e9": (GOOD + "safety: {near_speed: 1e9}\n", (":3:", "safety.near_speed")),
    "kp_too_large": (GOOD + "following: {kp: 50}\n", (":3:", "following.kp")),
    "duration_1e7": ("name: ok\nduration: 1e7\n", (":2:", "duration", "86400")),
    "duration_inf": ("name: ok\nduration: .inf\n", (":2:", "duration")),
    "world_size_inf": (GOOD + "world: {size: [.inf, 30]}\n", (":3:", "world.size.0")),
    "world_size_1e7": (GOOD + "world: {size: [1e7, 30]}\n", (":3:", "world.size.0")),
    "grid_cells": (GOOD + "world: {size: [2000, 2000]}\n", (":3:", "world.size", "planning cells")),
    "pose_far_outside": (GOOD + "robot: {pose: [-1500, 0, 0]}\n", (":3:", "robot.pose.0")),
    "walk_far_outside": (
        GOOD + "world: {size: [50, 30]}\n" + WORKER + "      - {walk_to: [2500, 1]}\n",
        (":8:", "workers.0.script.0.walk_to", "outside"),
    ),
    "camera_fps": (GOOD + "robot: {camera: {fps: 1000}}\n", (":3:", "robot.camera.fps")),
    "pixel_sigma": (GOOD + "perception: {pixel_sigma: 500}\n", (":3:", "perception.pixel_sigma")),
    # cross-field
    "near_speed_over_max_speed": (
        GOOD + "robot: {max_speed: 0.3}\nsafety: {near_speed: 0.4}\n",
        (":4:", "safety.near_speed", "exceeds robot.max_speed"),
    ),
    "max_speed_under_default_caps": (GOOD + "robot: {max_speed: 0.1}\n", (":3:", "robot.max_speed", "cruise_speed")),
    "tick_with_leg_prediction": (GOOD + "tick: 0.05\n", (":3:", "tick", "leg_prediction")),
    "tick_too_small": (GOOD + "tick: 0.001\nperception: {leg_prediction: false}\n", (":3:", "tick")),
    # names that are not safe file names
    "name_dotdot": ("name: '..'\nduration: 5\n", (":1:", "name")),
    "name_dot": ("name: .\nduration: 5\n", (":1:", "name")),
    "name_300": (f"name: {'a' * 300}\nduration: 5\n", (":1:", "name")),
    "name_slash": ("name: a/b\nduration: 5\n", (":1:", "name")),
}


def _refused(rc: int, err: str, out: Path) -> None:
    """The common promise: exit 2, an error line, no traceback, nothing written."""
    assert rc == 2, err
    assert "error" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(FILES))
def test_bad_mission_file_exits_2_naming_file_line_and_field(case: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    text, named = FILES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--quiet", "--no-report"])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    for want in named:
        assert (f"{case}.yaml{want}" if want.startswith(":") else want) in err, err


#: case -> (extra command-line arguments, what stderr must name)
OVERRIDES: dict[str, tuple[list[str], tuple[str, ...]]] = {
    "duration_zero": (["--duration", "0"], ("duration", "greater than 0")),
    "duration_negative": (["--duration", "-1"], ("duration",)),
    "duration_nan": (["--duration", "nan"], ("duration", "finite")),
    "duration_inf": (["--duration", "inf"], ("duration",)),
    "duration_1e7": (["--duration", "1e7"], ("duration", "86400")),
    "seed_negative": (["--seed", "-1"], ("seed",)),
}


@pytest.mark.parametrize("case", sorted(OVERRIDES))
def test_bad_override_exits_2_naming_the_field(case: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "m.yaml"
    path.write_text(GOOD + FAST)
    out = tmp_path / "out"
    extra, named = OVERRIDES[case]
    rc = main(["run", str(path), "--out", str(out), "--quiet", "--no-report", *extra])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    assert all(n in err for n in named), err


def _file(tmp: Path) -> Path:
    (tmp / "a_file").write_text("x")
    return tmp / "a_file"


#: case -> (arguments given the tmp folder, the path stderr must name)
OUTPUTS = {
    "out_is_a_file": (lambda t: ["--out", str(_file(t))], "a_file is not a folder"),
    "out_under_a_file": (lambda t: ["--out", str(_file(t) / "run")], "a_file is not a folder"),
    "json_is_a_folder": (lambda t: ["--out", str(t / "out"), "--json", str(t)], "is a folder, not a file"),
    "json_under_a_file": (lambda t: ["--out", str(t / "out"), "--json", str(_file(t) / "m.json")], "a_file"),
    "events_is_a_folder": (lambda t: ["--out", str(t / "o")], "events.jsonl is a folder"),
}


@pytest.mark.parametrize("case", sorted(OUTPUTS))
def test_unwritable_output_exits_2_before_the_run(case: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "m.yaml"
    path.write_text(GOOD + FAST)
    if case == "events_is_a_folder":
        (tmp_path / "o" / "events.jsonl").mkdir(parents=True)
    args, named = OUTPUTS[case]
    before = set(tmp_path.rglob("*"))
    rc = main(["run", str(path), "--quiet", "--no-report", *args(tmp_path)])  # type: ignore[no-untyped-call]
    err = capsys.readouterr().err
    assert rc == 2 and named in err and "Traceback" not in err, err
    assert set(tmp_path.rglob("*")) - before <= {tmp_path / "a_file"}  # nothing but the test's own file


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into read-only folders")
def test_read_only_output_folder_exits_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "m.yaml"
    path.write_text(GOOD + FAST)
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    rc = main(["run", str(path), "--quiet", "--out", str(locked / "out")])
    assert rc == 2 and "not writable" in capsys.readouterr().err
    assert not (locked / "out").exists()


def test_unwritable_creates_nothing(tmp_path: Path) -> None:
    assert unwritable(tmp_path / "a" / "b" / "c") is None
    assert unwritable(tmp_path / "a" / "m.json", kind="file") is None
    assert list(tmp_path.iterdir()) == []


#: case -> (mission lines, the weights file the message must name); no network is ever built
WEIGHTS = {
    "gesture_missing": (
        "recognisers: {{gesture: {{family: neural, weights: {missing}}}, activity: oracle}}\n",
        "missing.pt",
    ),
    "gesture_truncated": (
        "recognisers: {{gesture: {{family: neural, weights: {truncated}}}, activity: oracle}}\n",
        "truncated.pt",
    ),
    "gesture_of_another_model": (
        "recognisers: {{gesture: {{family: neural, weights: {tracking}}}, activity: oracle}}\n",
        "tracking.pt",
    ),
    "activity_of_another_model": (
        "recognisers: {{gesture: oracle, activity: {{family: neural, weights: {gesture}}}}}\n",
        "gesture.pt",
    ),
    "leg_weights_truncated": (
        "recognisers: {{gesture: oracle, activity: oracle}}\nperception: {{leg_weights: {truncated}}}\n",
        "truncated.pt",
    ),
    "leg_weights_missing": (
        "recognisers: {{gesture: oracle, activity: oracle}}\nperception: {{leg_weights: {missing}}}\n",
        "missing.pt",
    ),
}


@pytest.mark.parametrize("case", sorted(WEIGHTS))
def test_bad_weights_file_exits_2_naming_it(case: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    shipped = Path(__file__).resolve().parents[1] / "models" / "weights"
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes((shipped / "gesture.pt").read_bytes()[:4000])
    files = {"missing": tmp_path / "missing.pt", "truncated": truncated,
             "tracking": shipped / "tracking.pt", "gesture": shipped / "gesture.pt"}  # fmt: skip
    text, named = WEIGHTS[case]
    path = tmp_path / "m.yaml"
    path.write_text("name: w\nduration: 1\n" + text.format(**files))
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--quiet", "--no-report"])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    assert named in err, err


def test_expected_modes_are_the_behaviour_tree_modes() -> None:
    assert set(MODES) == {m.value for m in Mode}


def test_every_shipped_mission_loads_under_the_strict_schema() -> None:
    missions = sorted((Path(__file__).resolve().parents[1] / "missions").rglob("*.yaml"))
    assert len(missions) > 10
    for path in missions:
        load_mission(path)


@pytest.mark.parametrize(("text", "value"), [("1e-5", 1e-5), ("2E3", 2000.0), ("1.0e-5", 1e-5), ("3", 3.0)])
def test_yaml_exponents_are_numbers(text: str, value: float) -> None:
    assert parse_mission(f"{GOOD}navigation: {{blocked_timeout: {text}}}\n").navigation.blocked_timeout == value


def test_every_cross_field_problem_gets_its_own_line() -> None:
    with pytest.raises(MissionError) as info:
        parse_mission(GOOD + "robot: {max_speed: 0.25}\nsafety: {follow_near_speed: 0.3}\n", "m.yaml")
    lines = str(info.value).splitlines()[1:]
    assert len(lines) == 3  # follow_near_speed (set in the file), cruise_speed, approach_speed (defaults)
    assert lines[0].strip().startswith("m.yaml:4: safety.follow_near_speed:")
    assert all(line.strip().startswith("m.yaml:3: robot.max_speed:") for line in lines[1:])


def test_overrides_are_validated_and_keep_what_the_file_set() -> None:
    m = parse_mission(GOOD + "robot: {camera: {fx: 600}}\n")
    again = with_overrides(m, {"duration": 7.0, "seed": 3})
    assert (again.duration, again.seed) == (7.0, 3)
    assert again.robot.camera.model_fields_set == m.robot.camera.model_fields_set == {"fx"}
    with pytest.raises(MissionError, match="duration"):
        with_overrides(m, {"duration": float("nan")})


@pytest.mark.parametrize(("source", "name"), [
    ("...mp4", "recording"), (".mp4", "mp4"), ("/", "recording"), ("camera:0", "camera_0"),
    ("/data/clip 1.mp4", "clip_1"), ("x/" + "a" * 300 + ".avi", "a" * 64), ("-x.mp4", "x"),
])  # fmt: skip
def test_recording_names_are_safe_file_names(source: str, name: str) -> None:
    assert recording_name(source) == name
    assert parse_mission(f"name: {name}\nduration: 1\n").name == name


def _mission_with_source(tmp_path: Path, video: str, extra: str = "") -> Path:
    path = tmp_path / "rec.yaml"
    path.write_text(f"name: rec\nduration: 2\nsource: {{path: {video}, pose: {FAKE}}}\n{extra}")
    return path


def test_video_that_opens_but_decodes_no_frame_exits_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    register_fake([])
    cv2.VideoWriter(str(tmp_path / "empty.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48)).release()
    assert cv2.VideoCapture(str(tmp_path / "empty.avi")).isOpened()  # it opens; it has no frame
    out = tmp_path / "out"
    rc = main(["run", str(_mission_with_source(tmp_path, "empty.avi")), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    assert "empty.avi: no frame could be decoded" in err


def test_oversized_frames_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    register_fake([])
    writer = cv2.VideoWriter(str(tmp_path / "wide.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (4112, 16))
    writer.write(np.zeros((16, 4112, 3), np.uint8))
    writer.release()
    out = tmp_path / "out"
    rc = main(["run", str(_mission_with_source(tmp_path, "wide.avi")), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    assert "4112x16 frames are not supported" in err


def test_intrinsics_outside_the_camera_schema_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    register_fake([])
    write_video(tmp_path / "clip.avi", 2)  # 640x480: the mission's fx 4000 at 320 px wide becomes 8000
    camera = "robot: {camera: {fx: 4000, fy: 4000, cx: 160, cy: 120, size: [320, 240]}}\n"
    out = tmp_path / "out"
    rc = main(["run", str(_mission_with_source(tmp_path, "clip.avi", camera)), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    _refused(rc, err, out)
    assert "unusable camera intrinsics" in err and "fx" in err


def test_replay_refuses_bad_overrides_and_outputs(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    register_fake([])
    write_video(tmp_path / "clip.avi", 2)
    mission = _mission_with_source(tmp_path, "clip.avi")
    out = tmp_path / "out"
    assert main(["run", str(mission), "--out", str(out), "--duration", "nan", "--quiet"]) == 2
    assert "duration" in capsys.readouterr().err
    assert main(["run", str(mission), "--out", str(_file(tmp_path)), "--quiet"]) == 2
    assert "a_file is not a folder" in capsys.readouterr().err
    assert main(["run", str(mission), "--out", str(out), "--json", str(tmp_path), "--quiet"]) == 2
    assert not out.exists()


# --------------------------------------------------------------------------- atomic outputs


def test_temporary_names_are_unique(tmp_path: Path) -> None:
    names = set()
    for _ in range(20):
        fd, tmp = reserve_temp(tmp_path / "report.png")
        os.close(fd)
        names.add(tmp.name)
    assert len(names) == 20 and all(n.startswith(".report.png.") and n.endswith(".tmp.png") for n in names)


def test_concurrent_writes_to_one_file_never_splice(tmp_path: Path) -> None:
    target = tmp_path / "metrics.json"
    payloads = [bytes([65 + k]) * 200_000 for k in range(2)]

    def writer(data: bytes) -> None:
        for _ in range(30):
            write_atomic(target, data)

    threads = [threading.Thread(target=writer, args=(p,)) for p in payloads]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert target.read_bytes() in payloads
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]  # no temporary file left


def test_a_symlink_at_a_would_be_temporary_name_is_not_followed(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = tmp_path / "events.jsonl"
    (tmp_path / ".events.jsonl.guess.tmp.jsonl").symlink_to(victim)
    tokens = iter(["guess", "fresh"])
    monkeypatch.setattr(output, "_token", lambda: next(tokens))
    write_atomic(target, b"new\n")
    assert victim.read_text() == "precious"
    assert target.read_bytes() == b"new\n" and not target.is_symlink()


def test_outputs_get_ordinary_modes(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "events.jsonl", b"{}\n")
    finally:
        os.umask(old)
    assert (tmp_path / "events.jsonl").stat().st_mode & 0o777 == 0o644


def test_a_run_writes_its_report_atomically_with_ordinary_modes(tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    path.write_text("name: tiny\nduration: 1\n" + FAST)
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.png"
    victim.write_bytes(b"precious")
    (out / ".report.png.tmp.png").symlink_to(victim)  # the name report.png was once written through
    old = os.umask(0o022)
    try:
        assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert victim.read_bytes() == b"precious"
    for name in ("events.jsonl", "metrics.json", "report.png"):
        assert (out / name).stat().st_mode & 0o777 == 0o644
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".report.png.tmp.png"]


def test_limits_are_the_documented_ones() -> None:
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert schema.MAX_FILE_BYTES == 1 << 20 and "1 MiB" in readme
    assert schema.MAX_DURATION == 86_400 and "86400" in readme
