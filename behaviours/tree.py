"""The tree factory: agribot's mode machine as one py_trees tree.

Shape (style.md: Nav2 follow_point, py_trees tutorial two): the arbiter applies this
tick's commands, then a ``Selector(memory=False)`` ordered by priority -- emergency stop
first -- picks the one mode action that writes the goal. A higher-priority mode pre-empts
and terminates a running one on the very tick it becomes active.
"""

from __future__ import annotations

import py_trees

from agribot.core.vocabulary import Mode
from behaviours import keys
from behaviours.modes import (
    EmergencyRetreat,
    FollowTarget,
    Halt,
    HoldForWorker,
    ModeArbiter,
    NavigateTo,
    TreeConfig,
)


def _mode(mode: Mode, action: py_trees.behaviour.Behaviour, namespace: str) -> py_trees.behaviour.Behaviour:
    """``action`` guarded by "the mode is ``mode``", re-checked every tick (EternalGuard), so a
    mode change pre-empts and terminates the running action. The guards are mutually exclusive
    (one mode at a time): py_trees' ``either_or`` idiom, written as guards under a selector."""
    bb = py_trees.blackboard.Client(name=f"In{mode.name.title()}?", namespace=namespace)
    bb.register_key(key=keys.MODE, access=py_trees.common.Access.READ)
    return py_trees.decorators.EternalGuard(mode.value, action, condition=lambda: bb.mode is mode)


def create_root(config: TreeConfig | None = None) -> py_trees.behaviour.Behaviour:
    """The root behaviour of the mode machine."""
    config = config or TreeConfig()
    ns = config.namespace
    follow = py_trees.composites.Selector("FollowOrHalt", memory=False, children=[
        FollowTarget(config),
        Halt("target lost", name="HaltTargetLost", namespace=ns, status=py_trees.common.Status.RUNNING)])  # fmt: skip
    modes = py_trees.composites.Selector("Modes", memory=False, children=[
        _mode(Mode.ESTOP, EmergencyRetreat(config), ns),
        _mode(Mode.NAVIGATE, NavigateTo("site", config), ns),
        _mode(Mode.RETURN, NavigateTo("nav_start", config), ns),
        _mode(Mode.FOLLOW, follow, ns),
        _mode(Mode.PAUSE, HoldForWorker(config, "following paused", name="HoldPaused"), ns),
        _mode(Mode.LOCKED, HoldForWorker(config), ns),
        Halt("nobody locked", name="HaltIdle", namespace=ns),
    ])  # fmt: skip
    arbiter = ModeArbiter(authority=config.authority, namespace=ns)
    return py_trees.composites.Sequence("agribot", memory=False, children=[arbiter, modes])


def create_tree(config: TreeConfig | None = None) -> py_trees.trees.BehaviourTree:
    """A ready-to-tick tree; the caller writes ``/agribot/snapshot`` before each tick."""
    tree = py_trees.trees.BehaviourTree(create_root(config))
    tree.setup(timeout=1.0)
    return tree


def snapshot_writer(namespace: str = keys.NAMESPACE) -> py_trees.blackboard.Client:
    """The single writer of ``<namespace>/snapshot`` (the runtime's perception side)."""
    bb = py_trees.blackboard.Client(name="Perception", namespace=namespace)
    bb.register_key(key=keys.SNAPSHOT, access=py_trees.common.Access.WRITE)
    return bb


def tree_reader(namespace: str = keys.NAMESPACE) -> py_trees.blackboard.Client:
    """A read-only view of what the tree decided (mode, goal, decisions, lock)."""
    bb = py_trees.blackboard.Client(name="Runtime", namespace=namespace)
    for k in (keys.MODE, keys.GOAL, keys.DECISIONS, keys.LOCKED_ID, keys.NAV_START):
        bb.register_key(key=k, access=py_trees.common.Access.READ)
    return bb


def release_namespace(namespace: str) -> None:
    """Forget everything a tree kept under ``namespace`` (its runner is gone): a process that
    runs thousands of missions (fuzz, sweep) does not accumulate their blackboards."""
    bb = py_trees.blackboard.Blackboard
    prefix = namespace.rstrip("/") + "/"
    for key in [k for k in bb.storage if k.startswith(prefix)]:
        bb.unset(key)
    for key in [k for k in bb.metadata if k.startswith(prefix)]:
        del bb.metadata[key]
