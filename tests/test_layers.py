"""The layers of issue 19: the import contracts can fail, and the robot stack runs on a
recording with the simulator, the reports, the tools and the training code absent."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.replay_fakes import depth_image, simulated_people, wave_mission

REPO = Path(__file__).resolve().parents[1]
LINT = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))


def _copy_tree(dest: Path, drop: tuple[str, ...] = ()) -> Path:
    """The three packages and pyproject.toml under ``dest``, without the paths in ``drop``
    (relative to the repository; a folder or a ``.py`` file) and without caches."""
    dropped = {REPO / d for d in drop}

    def ignore(folder: str, names: list[str]) -> set[str]:
        return {n for n in names if n == "__pycache__" or Path(folder, n) in dropped}

    for pkg in ("agribot", "behaviours", "models"):
        shutil.copytree(REPO / pkg, dest / pkg, ignore=ignore)
    shutil.copy(REPO / "pyproject.toml", dest / "pyproject.toml")
    return dest


def _lint(tree: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run([LINT, str(tree / "pyproject.toml"), "--no-cache"], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip


@pytest.fixture(scope="module")
def lint_tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _copy_tree(tmp_path_factory.mktemp("lint"))


def test_the_shipped_tree_keeps_every_contract(lint_tree: Path) -> None:
    result = _lint(lint_tree)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@pytest.mark.parametrize(("module", "line", "contract"), [
    ("agribot/core/vocabulary.py", "import agribot.control.safety", "core imports nothing else of agribot"),
    ("agribot/stack/events.py", "import agribot.sim.simulator", "never import the simulator, runners"),
    ("behaviours/tree.py", "import agribot.testing", "never import the simulator, runners"),  # the kit is a tool
    ("behaviours/modes.py", "import models.activity.train", "never import the simulator, runners"),
    ("agribot/replay/runner.py", "import agribot.runtime", "the recording runner never imports the simulator"),
    ("models/activity/data.py", "import models.activity.evaluate", "no import cycles"),  # evaluate imports data
])  # fmt: skip
def test_a_forbidden_import_breaks_its_contract(lint_tree: Path, module: str, line: str, contract: str) -> None:
    path = lint_tree / module
    original = path.read_text()
    try:
        path.write_text(original + f"\n{line}  # injected by the test\n")
        result = _lint(lint_tree)
    finally:
        path.write_text(original)
    assert result.returncode != 0
    broken = result.stdout.split("Broken contracts", 1)[-1]
    assert contract in broken, result.stdout


#: What a robot on a recording does not have: the simulator, its runner and reports, the
#: tools, and the networks' data synthesis, training, evaluation and calibration.
ABSENT = (
    "agribot/sim", "agribot/runtime.py", "agribot/report", "agribot/bench.py", "agribot/tickbench.py",
    "agribot/fuzz.py", "agribot/sweep.py", "agribot/soak.py", "agribot/behaviour_bench.py", "agribot/export.py",
    "agribot/navbench.py", "agribot/trials.py", "agribot/testing", "models/realdata.py",
    *(f"models/{net}/{part}.py" for net in ("activity", "gesture", "tracking")
      for part in ("synth", "train", "evaluate", "calibrate", "bench", "card", "real", "data", "utd_mhad",
                   "metrics", "baselines")),
)  # fmt: skip

REPLAY = r"""
import json, sys
import numpy as np
from agribot.mission import Mission
from agribot.pose.base import PoseDetection
from agribot.replay.runner import ReplayRunner
from agribot.sources.base import Frame

rec = np.load(sys.argv[1])
spec = json.loads(sys.argv[2])

class Source:
    name, fps, has_depth, frame_size, first_intrinsics = "memory", 10.0, True, (640, 480), None
    def __iter__(self):
        for i in range(len(rec["keypoints"])):
            color = np.full((480, 640, 3), 90, np.uint8)
            color[0, 0, 0] = i % 256
            yield Frame(0.1 * i, i, color, rec["depth"][i])
    def close(self): pass

class Backend:
    name = "recorded"
    def estimate(self, image):
        return [PoseDetection(rec["keypoints"][int(image[0, 0, 0])], 0.9)]
    def close(self): pass

runner = ReplayRunner(Mission.model_validate(spec), Source(), Backend())
log = runner.run()
absent = [m for m in ("agribot.sim", "agribot.runtime", "agribot.report", "models.activity.synth",
                      "models.activity.train", "models.gesture.synth", "models.tracking.train") if m in sys.modules]
print(json.dumps({"events": [e for e in log.events if e["type"] != "tick"], "loaded": absent}))
"""


def test_the_stack_steps_on_a_recording_without_simulator_or_training(tmp_path: Path) -> None:
    mission = wave_mission()
    keypoints, depths = simulated_people(mission)
    assert all(len(k) == 1 for k in keypoints)  # one worker in every frame
    np.savez(tmp_path / "rec.npz", keypoints=np.stack([k[0] for k in keypoints]),
             depth=np.stack([depth_image(k, d) for k, d in zip(keypoints, depths, strict=True)]))  # fmt: skip
    tree = _copy_tree(tmp_path / "robot", drop=ABSENT)
    assert not (tree / "agribot" / "sim").exists() and not (tree / "models" / "activity" / "synth.py").exists()
    spec = mission.model_dump(mode="json", by_alias=True, exclude={"workers", "perception"})
    env = {**os.environ, "PYTHONPATH": str(tree)}
    result = subprocess.run([sys.executable, "-c", REPLAY, str(tmp_path / "rec.npz"), json.dumps(spec)], cwd=tree,
                            env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["loaded"] == []
    accepted = [e["command"] for e in out["events"] if e["type"] == "command_accepted"]
    assert accepted[:2] == ["lock", "follow"], out["events"]
    assert [e["to"] for e in out["events"] if e["type"] == "mode_change"][:3] == ["idle", "locked", "follow"]
