"""Mission files: clear errors with file, line and field; exit code 2; nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from agribot.cli import main
from agribot.mission import MissionError, parse_mission

GOOD = "name: ok\nduration: 5\n"


def test_minimal_mission_has_seed_defaults() -> None:
    m = parse_mission(GOOD)
    assert m.robot.length == 1.2 and m.robot.camera.height == 1.7
    assert m.command_map()["left_hand_wave"] == "lock"
    assert m.safety.min_gap == 0.5


def test_yaml_syntax_error_names_line_and_column() -> None:
    with pytest.raises(MissionError, match=r"m.yaml:\d+:\d+: YAML syntax error"):
        parse_mission("name: x\nduration: 5\nworld: {rows: [\n", "m.yaml")


def test_schema_errors_name_the_field_path_and_line() -> None:
    text = GOOD + "workers:\n  - id: a\n    pose: [1, 2, 0]\n    script:\n      - {walk_to: [3, 4], speed: -1}\n"
    with pytest.raises(MissionError, match=r"m.yaml:7: workers.0.script.0.speed"):
        parse_mission(text, "m.yaml")


def test_unknown_keys_and_gestures_are_rejected() -> None:
    with pytest.raises(MissionError, match="Extra inputs are not permitted"):
        parse_mission(GOOD + "colour: red\n")
    with pytest.raises(MissionError, match="unknown gesture 'wave_left'"):
        parse_mission(GOOD + "workers:\n  - {id: a, pose: [0, 0, 0], script: [{gesture: wave_left}]}\n")
    with pytest.raises(MissionError, match="unknown command 'dance'"):
        parse_mission(GOOD + "gestures: {left_hand_wave: dance}\n")


def test_site_outside_world_and_bad_intrinsics() -> None:
    with pytest.raises(MissionError, match="outside the world"):
        parse_mission(GOOD + "world: {size: [10, 10], sites: {far: {lat: 39.4, lon: 22.9420}}}\n")
    with pytest.raises(MissionError, match="principal point"):
        parse_mission(GOOD + "robot: {camera: {cx: 900}}\n")


def test_cli_exits_2_and_writes_nothing_on_a_bad_mission(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nduration: -3\n")
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
    assert main(["run", str(tmp_path / "missing.yaml"), "--quiet"]) == 2


BAD_CASES = {
    "yaml_syntax": "name: x\nduration: [1, 2\n",
    "schema_type": "name: x\nduration: soon\n",
    "unknown_gesture": GOOD + "workers:\n  - {id: a, pose: [0, 0, 0], script: [{gesture: jazz_hands}]}\n",
    "unknown_command": GOOD + "gestures: {left_hand_wave: teleport}\n",
    "intrinsics": GOOD + "robot: {camera: {fx: 10}}\n",
    "site_outside": GOOD + "world: {size: [10, 10], sites: {far: {lat: 39.5, lon: 22.9420}}}\n",
    "not_a_mapping": "- just\n- a list\n",
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_every_bad_mission_is_refused_cleanly(case: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / f"{case}.yaml"
    path.write_text(BAD_CASES[case])
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
    err = capsys.readouterr().err
    assert f"{case}.yaml:" in err and "error" in err
