"""The vocabulary registry (agribot/core/vocabulary.py): modes and commands declared once, with
their properties; every consumer reads it; a missing piece is an error naming it."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from agribot.control.monitor import InvariantMonitor
from agribot.control.safety import PersonGap, SafeCommand
from agribot.core.contracts import Decision, Person
from agribot.core.vocabulary import (
    ANY_LOCKED,
    COMMANDS,
    MODE_NAMES,
    CommandSpec,
    Mode,
    ModeSpec,
    VocabularyError,
    event_table,
    mode_colours,
    mode_spec,
    register_command,
    register_mode,
    transition_table,
    unregister_command,
    unregister_mode,
    validate_vocabulary,
)
from agribot.gestures import GESTURES, GestureSpec, register_gesture, unregister_gesture
from agribot.mission import Robot, Safety
from agribot.stack.glue import person_gaps
from agribot.testing import ToyVocabulary
from behaviours.modes import Halt, TreeConfig
from behaviours.tree import MODE_BEHAVIOURS, create_tree, unregister_mode_behaviour

SHIPPED_MODES = ("idle", "locked", "follow", "pause", "navigate", "return", "emergency_stop")
SHIPPED_COMMANDS = ("lock", "unlock", "follow", "pause", "navigate", "return", "emergency_stop")


def _seed_002_table() -> dict[tuple[Mode, str], Mode]:
    """The transition table as it was written out by hand before the registry (seed 002 §2.3)."""
    m = Mode
    table = {(m.IDLE, "lock"): m.LOCKED, (m.IDLE, "emergency_stop"): m.ESTOP}
    for a in (m.LOCKED, m.FOLLOW, m.PAUSE, m.NAVIGATE, m.RETURN):
        table |= {(a, "unlock"): m.IDLE, (a, "emergency_stop"): m.ESTOP, (a, "navigate"): m.NAVIGATE,
                  (a, "return"): m.RETURN, (a, "follow"): m.FOLLOW}  # fmt: skip
    table |= {(m.FOLLOW, "pause"): m.PAUSE, (m.NAVIGATE, "pause"): m.LOCKED, (m.RETURN, "pause"): m.LOCKED}
    return table


def test_the_shipped_vocabulary_is_seed_002s_seven_modes_and_commands_with_the_old_tables() -> None:
    assert tuple(MODE_NAMES) == SHIPPED_MODES and tuple(COMMANDS) == SHIPPED_COMMANDS
    assert dict(transition_table()) == _seed_002_table()
    events = {(Mode.ESTOP, "reset"): Mode.IDLE, (Mode.ESTOP, "release"): Mode.ESTOP,
              (Mode.NAVIGATE, "release"): Mode.NAVIGATE, (Mode.RETURN, "release"): Mode.RETURN}  # fmt: skip
    for nav in (Mode.NAVIGATE, Mode.RETURN):
        events |= {(nav, "arrived"): "hold", (nav, "unreachable"): "hold"}
    assert dict(event_table()) == events
    validate_vocabulary(gestures={g: s.command for g, s in GESTURES.items()}, behaviours=MODE_BEHAVIOURS)


def test_modes_are_interned_strings_that_survive_pickling_and_copying() -> None:
    assert Mode("follow") is Mode.FOLLOW and Mode.FOLLOW == "follow" and Mode.ESTOP.value == "emergency_stop"
    assert pickle.loads(pickle.dumps(Mode.ESTOP)) is Mode.ESTOP and copy.deepcopy(Mode.PAUSE) is Mode.PAUSE
    assert list(Mode) == [Mode(n) for n in SHIPPED_MODES] and "follow" in Mode and "nope" not in Mode
    with pytest.raises(ValueError, match="'nope' is not a registered mode; registered: 'idle'"):
        Mode("nope")


@pytest.mark.parametrize("missing", ["colour", "follows_locked_worker", "gaps", "holds_lock"])
def test_a_mode_missing_a_property_is_refused_naming_it(missing: str) -> None:
    props = {"colour": "#00897b", "follows_locked_worker": False, "gaps": "standard", "holds_lock": True}
    del props[missing]
    with pytest.raises(VocabularyError, match=f"mode 'toy_test_x' is missing the property '{missing}'"):
        ModeSpec(name="toy_test_x", **props)  # type: ignore[arg-type]


def test_a_command_missing_its_transitions_or_naming_an_unknown_mode_is_refused() -> None:
    with pytest.raises(VocabularyError, match="command 'toy_test_c' is missing the property 'transitions'"):
        CommandSpec(name="toy_test_c")
    with pytest.raises(VocabularyError, match="command 'toy_test_c' enters mode 'toy_test_nowhere', which is not"):
        register_command(CommandSpec(name="toy_test_c", transitions={"follow": "toy_test_nowhere"}))
    assert "toy_test_c" not in COMMANDS


def test_a_gesture_mapped_to_an_unknown_command_is_refused_naming_it() -> None:
    with pytest.raises(VocabularyError, match="gesture 'toy_test_g' gives command 'toy_test_nope', which is not"):
        register_gesture(GestureSpec("toy_test_g", "toy_test_nope", None, "test only"))
    assert "toy_test_g" not in GESTURES


def test_a_mode_without_a_behaviour_or_without_a_way_in_fails_when_the_tree_is_built() -> None:
    register_mode(ModeSpec(name="toy_test_orphan", colour="#123456", follows_locked_worker=False, gaps="standard",
                           holds_lock=True))  # fmt: skip
    try:
        with pytest.raises(VocabularyError) as info:
            create_tree(TreeConfig())
        assert "mode 'toy_test_orphan' has no behaviour" in str(info.value)
        assert "mode 'toy_test_orphan' is entered by no command" in str(info.value)
    finally:
        unregister_mode("toy_test_orphan")
    create_tree(TreeConfig())  # whole again


def test_a_following_mode_must_hold_the_lock() -> None:
    register_mode(ModeSpec(name="toy_test_follow", colour="#123456", follows_locked_worker=True, gaps="following",
                           holds_lock=False))  # fmt: skip
    try:
        with pytest.raises(VocabularyError, match="follows the locked worker but holds no lock"):
            validate_vocabulary()
    finally:
        unregister_mode("toy_test_follow")


def test_the_shipped_vocabulary_cannot_be_removed_and_toys_remove_only_their_own() -> None:
    for remove, name in ((unregister_mode, "follow"), (unregister_command, "pause"),
                         (unregister_mode_behaviour, "locked")):  # fmt: skip
        with pytest.raises(VocabularyError, match="shipped"):
            remove(name)
    with pytest.raises(ValueError, match="shipped"):
        unregister_gesture("left_fist")
    before = (tuple(MODE_NAMES), tuple(COMMANDS), tuple(GESTURES), tuple(MODE_BEHAVIOURS))
    with ToyVocabulary() as toys:
        with pytest.raises(ValueError, match="starts with 'toy_'"):
            toys.mode("stay")
        toys.mode("toy_test_stay")
        toys.command("toy_test_stay", transitions={"follow": "toy_test_stay"})
        toys.gesture("toy_test_hands", "toy_test_stay")
        toys.behaviour("toy_test_stay", lambda c: Halt("staying", namespace=c.namespace))
        assert Mode.TOY_TEST_STAY in Mode and transition_table()[(Mode.FOLLOW, "toy_test_stay")] is Mode.TOY_TEST_STAY
        create_tree(TreeConfig())
    assert (tuple(MODE_NAMES), tuple(COMMANDS), tuple(GESTURES), tuple(MODE_BEHAVIOURS)) == before
    assert not hasattr(Mode, "TOY_TEST_STAY")


def test_an_any_locked_row_applies_in_a_new_locked_mode_and_a_named_row_wins(toy_vocabulary: ToyVocabulary) -> None:
    stay = toy_vocabulary.mode("toy_test_stay2")
    toy_vocabulary.command("toy_test_stay2", transitions={"follow": "toy_test_stay2", ANY_LOCKED: "locked"})
    table = transition_table()
    assert table[(Mode.FOLLOW, "toy_test_stay2")] is stay  # its own row
    assert table[(Mode.PAUSE, "toy_test_stay2")] is Mode.LOCKED  # every other locked mode
    assert (Mode.IDLE, "toy_test_stay2") not in table and (Mode.ESTOP, "toy_test_stay2") not in table
    assert table[(stay, "unlock")] is Mode.IDLE and table[(stay, "emergency_stop")] is Mode.ESTOP  # the shipped ones


def test_consumers_read_the_properties_not_the_name_follow(toy_vocabulary: ToyVocabulary) -> None:
    shadow = toy_vocabulary.mode("toy_test_shadow", colour="#010203", follows_locked_worker=True, gaps="following")
    assert mode_colours()["toy_test_shadow"] == "#010203" and mode_spec(shadow).gaps == "following"
    # the governor's gaps: the followed worker is marked, and may be approached while she loads
    gaps = person_gaps([Person(1, 1.5, 0.0, True)], [], shadow, 1, "loading")
    assert gaps == [PersonGap(1.5, 0.0, loading_approach=True, followed=True)]
    assert person_gaps([Person(1, 1.5, 0.0, True)], [], Mode.LOCKED, 1, "loading")[0].followed is False
    # the monitor's lost-target check covers every following mode
    monitor = InvariantMonitor(Safety(), Robot())
    moving = SafeCommand(0.3, 0.0, ())
    assert "lost_target_moving" in monitor.check(0.0, shadow, [], moving, [], 1, target_lost=True)
    assert "lost_target_moving" not in monitor.check(0.1, Mode.LOCKED, [], moving, [], 1, target_lost=True)


def test_the_monitor_takes_who_may_give_a_command_from_the_registry(toy_vocabulary: ToyVocabulary) -> None:
    toy_vocabulary.mode("toy_test_halt")
    toy_vocabulary.command("toy_test_halt", transitions={ANY_LOCKED: "toy_test_halt"}, given_by="anyone")
    monitor = InvariantMonitor(Safety(), Robot())
    d = Decision(0.0, 2, "toy_test_halt", "g", True, "", Mode.FOLLOW, Mode.TOY_TEST_HALT)
    assert "unauthorised_mode_change" not in monitor.check(0.0, Mode.TOY_TEST_HALT, [d], SafeCommand(0.0, 0.0, ()),
                                                           [], 1, False)  # fmt: skip


def test_the_figure_colours_follow_the_registry() -> None:
    assert mode_colours() == {"idle": "#9e9e9e", "locked": "#5c6bc0", "follow": "#43a047", "pause": "#fdd835",
                              "navigate": "#1e88e5", "return": "#8e24aa", "emergency_stop": "#e53935"}  # fmt: skip
    assert np.all([c.startswith("#") for c in mode_colours().values()])
