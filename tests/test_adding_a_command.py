"""A new command with a new mode is three files -- the registration, one behaviour, the mission
(docs/adding_a_command.md, run as written by tests/test_docs.py) -- and forgetting a piece is an
error at load that names it: ``agribot run`` exits 2 before anything runs."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.docs_blocks import REPO, files

GUIDE = REPO / "docs" / "adding_a_command.md"
REGISTRATION, BEHAVIOUR, MISSION = "toy_stay.py", "toy_stay_behaviour.py", "toy_stay.yaml"


def test_the_guide_adds_a_command_and_its_mode_in_three_files_outside_the_package() -> None:
    guide = files(GUIDE)
    assert set(guide) == {REGISTRATION, BEHAVIOUR, MISSION}
    assert "register_mode(ModeSpec(" in guide[REGISTRATION] and "register_command(CommandSpec(" in guide[REGISTRATION]
    assert '@mode_behaviour("toy_stay")' in guide[BEHAVIOUR]
    assert f"plugins: [{REGISTRATION}, {BEHAVIOUR}]" in guide[MISSION]


def _replace(name: str, old: str, new: str) -> Callable[[dict[str, str]], None]:
    def edit(texts: dict[str, str]) -> None:
        assert old in texts[name], f"the guide's {name} no longer has {old!r}"
        texts[name] = texts[name].replace(old, new, 1)

    return edit


def _command_before_mode(texts: dict[str, str]) -> None:
    text = texts[REGISTRATION]
    mode_at, command_at = text.index("register_mode(ModeSpec("), text.index("register_command(CommandSpec(")
    texts[REGISTRATION] = text[:mode_at] + text[command_at:] + "\n" + text[mode_at:command_at]


FORGOTTEN = {  # what is left out -> (the edit, what the error must say)
    "the behaviour": (_replace(MISSION, f", {BEHAVIOUR}]", "]"),
                      "mode 'toy_stay' has no behaviour: register one with behaviours.tree.register_mode_behaviour"),
    "a property of the mode": (_replace(REGISTRATION, '    colour="#00897b",', ""),
                               "mode 'toy_stay' is missing the property 'colour'"),
    "the command": (_replace(REGISTRATION, "register_command(CommandSpec(", "dict(dict("),
                    "mode 'toy_stay' is entered by no command"),
    "the mode before its command": (_command_before_mode,
                                    "command 'toy_stay' enters mode 'toy_stay', which is not registered"),
    "the command's name, misspelt in the mission": (_replace(MISSION, "right_fist: toy_stay", "right_fist: toy_stai"),
                                                    "unknown command 'toy_stai' for 'right_fist'"),
    "the mode's name, misspelt in an expectation": (_replace(MISSION, "{mode: toy_stay, at: 16}",
                                                             "{mode: toy_stya, at: 16}"), "unknown mode 'toy_stya'"),
}  # fmt: skip


@pytest.mark.parametrize("forgotten", list(FORGOTTEN))
def test_forgetting_a_piece_fails_at_load_naming_it(forgotten: str, tmp_path: Path) -> None:
    texts = files(GUIDE)
    edit, message = FORGOTTEN[forgotten]
    edit(texts)
    for name, text in texts.items():
        (tmp_path / name).write_text(text)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "agribot.cli", "run", MISSION, "--out", str(out), "--quiet"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert message in " ".join(proc.stderr.split()), proc.stderr
    assert not out.exists()  # nothing ran, nothing was written
