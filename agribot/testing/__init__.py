"""The testing kit: unit-test modes, commands and gestures without reading internal code
(README "Testing your modes", docs/testing_modes.md).

- :class:`Script`: scripted recogniser outputs keyed by worker name (gestures, activities, or
  commands straight to the tree);
- :class:`TreeHarness`: the real tree and command gate ticked on snapshots of named workers;
  assert ``h.mode``, ``h.locked``, ``h.decisions``, ``h.mode_at(t)``, ``h.modes_entered()``;
- :func:`tiny_mission`, :func:`worker`, :func:`run_mission`, :class:`MissionResult`: small
  in-memory missions run in the simulator, asked by worker name;
- :class:`ToyVocabulary`: toy modes/commands/gestures/behaviours removed after the test;
- :mod:`agribot.testing.pytest_plugin`: the fixtures ``tree_harness``, ``toy_vocabulary``,
  ``tiny_mission``, ``run_mission``.

This is a tool beside the robot: it imports the stack, the behaviours and the simulator, and
nothing in the stack imports it (``lint-imports``).
"""

from agribot.testing.harness import HarnessDecision, TreeHarness
from agribot.testing.missions import MissionResult, WorkerBuilder, run_mission, tiny_mission, worker
from agribot.testing.script import Script, ScriptedWorkerRecogniser, Span
from agribot.testing.toys import TOY_PREFIX, ToyVocabulary

__all__ = [
    "TOY_PREFIX",
    "HarnessDecision",
    "MissionResult",
    "Script",
    "ScriptedWorkerRecogniser",
    "Span",
    "ToyVocabulary",
    "TreeHarness",
    "WorkerBuilder",
    "run_mission",
    "tiny_mission",
    "worker",
]
