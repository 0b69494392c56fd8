"""Adding a mode touches three places: the vocabulary, the transition table and one behaviour
(README "Adding a mode"). A toy mode, ``stay`` ("stay here while I fetch a crate"), is added to
a copy of the packages with exactly those three edits, and the robot is driven through it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: (file, text it must contain, text inserted right after it): the whole change
EDITS = (
    ("agribot/core/vocabulary.py", '    ESTOP = "emergency_stop"  # latched; only the deliberate reset clears it\n',
     '    STAY = "stay"  # toy: hold still until the worker calls the robot again\n'),
    ("agribot/core/vocabulary.py", '    "emergency_stop",\n)', '\nCOMMANDS = (*COMMANDS, "stay")'),
    ("behaviours/transitions.py", "TRANSITIONS[(Mode.RETURN, \"pause\")] = Mode.LOCKED\n",
     "TRANSITIONS[(Mode.FOLLOW, 'stay')] = Mode.STAY\nTRANSITIONS[(Mode.STAY, 'follow')] = Mode.FOLLOW\n"
     "TRANSITIONS[(Mode.STAY, 'unlock')] = Mode.IDLE\nTRANSITIONS[(Mode.STAY, 'emergency_stop')] = Mode.ESTOP\n"),
    ("behaviours/tree.py", "    (Mode.LOCKED, HoldForWorker),\n",
     "    (Mode.STAY, lambda c: Halt('staying put', name='HaltStay', namespace=c.namespace,\n"
     "                               status=py_trees.common.Status.RUNNING)),\n"),
)

DRIVE = r"""
from agribot.core.contracts import CommandEvent, Person, Snapshot
from agribot.core.vocabulary import Mode
from behaviours.keys import tree_namespace
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, snapshot_writer, tree_reader

ns = tree_namespace()
tree, writer, reader = create_tree(TreeConfig(namespace=ns)), snapshot_writer(ns), tree_reader(ns)
seen = []
for i, command in enumerate(["lock", "follow", None, "stay", None, "follow", "stay", "emergency_stop"]):
    cmds = () if command is None else (CommandEvent(1, "g", command, 0.1 * i, 0.9),)
    writer.snapshot = Snapshot(t=0.1 * i, pose=(0.0, 0.0, 0.0), commands=cmds, people=(Person(1, 3.0, 0.0, True),),
                               known_tracks=frozenset({1}))
    tree.tick()
    seen.append(f"{reader.mode.value}:{reader.goal.kind}:{tree.tip().name}")
from agribot.config.expectations import MODES  # a mission may expect the new mode: no fourth edit
assert "stay" in MODES
print(" ".join(seen))
"""


def test_a_toy_mode_needs_the_vocabulary_a_table_row_and_one_behaviour(tmp_path: Path) -> None:
    for pkg in ("agribot", "behaviours", "models"):
        shutil.copytree(REPO / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__", "weights"))
    touched = set()
    for rel, anchor, insert in EDITS:
        path = tmp_path / rel
        text = path.read_text()
        assert anchor in text, f"{rel} no longer has the place a mode is added"
        path.write_text(text.replace(anchor, anchor + insert, 1))
        touched.add(rel)
    assert touched == {"agribot/core/vocabulary.py", "behaviours/transitions.py", "behaviours/tree.py"}
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    result = subprocess.run([sys.executable, "-c", DRIVE], cwd=tmp_path, env=env, capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    ticks = result.stdout.split()
    assert ticks[3] == "stay:stop:HaltStay"  # the worker's "stay" from following: the robot holds still
    assert ticks[4] == "stay:stop:HaltStay"
    assert ticks[5].startswith("follow:follow:")  # "follow" resumes following
    assert ticks[6] == "stay:stop:HaltStay"
    assert ticks[7].startswith("emergency_stop:")  # the e-stop pre-empts the new mode as any other
