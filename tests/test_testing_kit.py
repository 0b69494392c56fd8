"""The testing kit itself (agribot.testing): scripted outputs by worker name, the tree harness,
tiny missions, toy vocabulary. README "Testing your modes" is written from these."""

from __future__ import annotations

import pytest

from agribot.core.vocabulary import Mode
from agribot.testing import Script, ToyVocabulary, TreeHarness, run_mission, tiny_mission, worker
from behaviours.modes import Halt


def test_a_gesture_goes_through_the_real_command_gate() -> None:
    script = (Script().gesture("anna", "left_hand_wave", at=1.0)  # held 1 s: the gate's 0.3 s hold passes
              .gesture("anna", "left_hand_come", at=3.0, hold=0.2))  # a flicker shorter than the hold
    h = TreeHarness(script).run(until=5.0)
    assert h.mode_changes() == [(1.3, Mode.LOCKED)]
    assert h.locked == "anna" and h.accepted("anna", "lock")[0].gesture == "left_hand_wave"


def test_workers_are_asked_by_name_and_the_harness_keeps_the_timeline() -> None:
    script = (Script().gesture("anna", "left_hand_wave", at=1.0).gesture("anna", "left_hand_come", at=3.0)
              .gesture("ben", "left_fist", at=5.0).gesture("anna", "left_fist", at=7.0))
    h = TreeHarness(script, ["anna", "ben"]).run(until=9.0)
    assert h.modes_entered() == [Mode.LOCKED, Mode.FOLLOW, Mode.PAUSE]
    assert h.mode_at(2.0) is Mode.LOCKED and h.mode_at(6.0) is Mode.FOLLOW and h.mode is Mode.PAUSE
    (ignored,) = h.ignored("ben")
    assert ignored.command == "pause" and "not the locked worker" in ignored.why
    assert h.time_in(Mode.FOLLOW) == pytest.approx(4.0)


def test_commands_can_skip_the_gate_and_activities_reach_the_locked_worker_only() -> None:
    script = (Script().command("anna", "lock", at=0.0).command("anna", "follow", at=0.1)
              .activity("anna", "harvest_crouch", start=0.0, end=2.0).activity("ben", "loading"))
    h = TreeHarness(script, ["anna", "ben"]).run(until=1.0)
    assert h.mode is Mode.FOLLOW and "harvest_crouch" in h.goal.reason


def test_scripts_refuse_labels_that_are_not_registered() -> None:
    with pytest.raises(KeyError, match="unknown gesture 'left_hand_wav'"):
        Script().gesture("anna", "left_hand_wav", at=1.0)
    with pytest.raises(KeyError, match="unknown activity 'lodaing'"):
        Script().activity("anna", "lodaing")
    with pytest.raises(KeyError, match="unknown command 'folow'"):
        Script().command("anna", "folow", at=1.0)
    with pytest.raises(ValueError, match="not through a recogniser"):
        Script().command("anna", "lock", at=0.0).recogniser("gesture")


def test_a_toy_mode_is_driven_through_the_harness(toy_vocabulary: ToyVocabulary) -> None:
    toy_vocabulary.mode("toy_test_wait")
    toy_vocabulary.command("toy_test_wait", transitions={"follow": "toy_test_wait"})
    toy_vocabulary.behaviour("toy_test_wait", lambda c: Halt("waiting", name="HaltWait", namespace=c.namespace))
    script = Script().command("anna", "lock", at=0.0).command("anna", "follow", at=0.1)
    h = TreeHarness(script.command("anna", "toy_test_wait", at=0.5).command("anna", "follow", at=1.0)).run(until=1.5)
    assert h.modes_entered() == [Mode.LOCKED, Mode.FOLLOW, Mode.TOY_TEST_WAIT, Mode.FOLLOW]
    assert h.mode_at(0.7) is Mode.TOY_TEST_WAIT


def test_a_tiny_mission_is_asked_by_worker_name() -> None:
    mission = tiny_mission(
        worker("anna").gesture("left_hand_wave", at=1.0).gesture("left_hand_come").stand(10),
        worker("ben").stand(2).gesture("left_fist", at=5.0).stand(5),
        duration=9.0, expect=[{"mode": "follow", "at": 8.0}, {"locked": "anna", "at": 8.0}],
    )  # fmt: skip
    result = run_mission(mission)
    assert result.modes_entered() == [Mode.LOCKED, Mode.FOLLOW]
    assert result.locked_at(8.0) == "anna" and result.mode_at(8.0) is Mode.FOLLOW
    assert [e["command"] for e in result.ignored("ben")] == ["pause"]
    assert result.failed() == []


def test_a_script_replaces_the_recognisers_of_a_mission_by_worker_name() -> None:
    script = Script().gesture("ben", "left_hand_wave", at=1.0).gesture("anna", "left_hand_come", at=3.0)
    result = run_mission(tiny_mission(worker("anna").stand(8), worker("ben").stand(8), duration=6.0), script)
    assert result.locked_at(5.0) == "ben"  # ben waved, not anna; no track id anywhere
    assert result.modes_entered() == [Mode.LOCKED]
    assert result.ignored("anna", "follow")
