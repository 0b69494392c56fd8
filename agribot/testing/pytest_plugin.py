"""pytest fixtures of the testing kit. Load them from a ``conftest.py``::

    pytest_plugins = ["agribot.testing.pytest_plugin"]

- ``tree_harness``: a factory of :class:`~agribot.testing.harness.TreeHarness` (same arguments);
- ``toy_vocabulary``: a :class:`~agribot.testing.toys.ToyVocabulary` cleaned up after the test;
- ``tiny_mission`` / ``run_mission``: :func:`agribot.testing.missions.tiny_mission` and
  :func:`agribot.testing.missions.run_mission`, as fixtures for tests that prefer them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from agribot.testing.harness import TreeHarness
from agribot.testing.missions import run_mission as _run_mission
from agribot.testing.missions import tiny_mission as _tiny_mission
from agribot.testing.toys import ToyVocabulary


@pytest.fixture
def tree_harness() -> Callable[..., TreeHarness]:
    """``tree_harness(script, workers, **options)`` -> a fresh :class:`TreeHarness`."""
    return TreeHarness


@pytest.fixture
def toy_vocabulary() -> Iterator[ToyVocabulary]:
    """Toy modes, commands, gestures and behaviours for this test; removed afterwards (only those)."""
    toys = ToyVocabulary()
    try:
        yield toys
    finally:
        toys.close()


@pytest.fixture
def tiny_mission() -> Callable[..., Any]:
    """:func:`agribot.testing.missions.tiny_mission`."""
    return _tiny_mission


@pytest.fixture
def run_mission() -> Callable[..., Any]:
    """:func:`agribot.testing.missions.run_mission`."""
    return _run_mission
