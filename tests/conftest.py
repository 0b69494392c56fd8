"""Shared fixtures: a clean py_trees blackboard for every test (style.md)."""

from __future__ import annotations

import py_trees
import pytest
import torch

#: The testing kit's fixtures (tree_harness, toy_vocabulary, tiny_mission, run_mission): README "Testing your modes".
pytest_plugins = ["agribot.testing.pytest_plugin"]


@pytest.fixture(autouse=True)
def clean_blackboard() -> None:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


torch.set_num_threads(1)
