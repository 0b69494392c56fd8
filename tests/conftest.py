"""Shared fixtures: a clean py_trees blackboard for every test (style.md)."""

from __future__ import annotations

import py_trees
import pytest
import torch


@pytest.fixture(autouse=True)
def clean_blackboard() -> None:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


torch.set_num_threads(1)
