"""The tree factory: agribot's mode machine as one py_trees tree.

Shape: ``Sequence(ModeArbiter, Selector(guarded mode actions..., HaltIdle))``. The arbiter
decides the mode first (:func:`behaviours.arbitration.arbitrate` on the transition tables:
the emergency stop before every other command, the e-stop latch, who may command); the
selector then runs the one action whose guard ("the mode is M", re-checked every tick)
holds. The guards are mutually exclusive -- py_trees' ``either_or`` idiom, written as
``EternalGuard`` s under a ``Selector(memory=False)`` -- so the selector's order decides
nothing: pre-emption is the arbiter's. When the arbiter changes the mode, the action of the
mode left is terminated on that same tick (its guard fails and stops it, or the selector
stops it when an earlier child runs) and the new mode's action starts at once; an action
that was not running is initialised afresh. Idle has no action of its own: the selector's last
child halts (``HaltIdle``).

Each mode's action is registered by mode name (:func:`register_mode_behaviour`, or the
:func:`mode_behaviour` decorator), as Nav2 registers its BT plugins by name;
:func:`create_root` builds one guarded action per registered mode and refuses a vocabulary
with a mode that has no behaviour (:func:`agribot.core.vocabulary.validate_vocabulary`),
naming it. Adding a mode: its :class:`~agribot.core.vocabulary.ModeSpec`, the command that
enters it and one behaviour here (README "Adding a command or a mode", docs/adding_a_command.md).
"""

from __future__ import annotations

from collections.abc import Callable

import py_trees

from agribot.core.vocabulary import Mode, VocabularyError, validate_vocabulary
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


def _follow_or_halt(config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Follow the locked worker; while her target is lost, halt (RUNNING: following goes on)."""
    halt = Halt("target lost", name="HaltTargetLost", namespace=config.namespace, status=py_trees.common.Status.RUNNING)
    return py_trees.composites.Selector("FollowOrHalt", memory=False, children=[FollowTarget(config), halt])


#: A mode's action: the factory of its behaviour from the tree's config.
BehaviourFactory = Callable[[TreeConfig], py_trees.behaviour.Behaviour]
#: The action of each mode, by mode name: one entry a mode (idle, the selector's fallback, has
#: none). The order is only the order of the selector's children (the guards exclude each other).
MODE_BEHAVIOURS: dict[str, BehaviourFactory] = {}
_SHIPPED: set[str] = set()


def register_mode_behaviour(mode: str, factory: BehaviourFactory) -> BehaviourFactory:
    """Register ``factory`` as the action of the registered mode ``mode`` (one per mode)."""
    name = Mode(mode).value  # ValueError naming the registered modes for an unknown one
    if name == Mode.IDLE.value:
        raise VocabularyError("idle has no behaviour of its own: it is the tree's fallback (HaltIdle)")
    if name in MODE_BEHAVIOURS:
        raise VocabularyError(f"mode {name!r} already has a behaviour")
    MODE_BEHAVIOURS[name] = factory
    return factory


def mode_behaviour(mode: str) -> Callable[[BehaviourFactory], BehaviourFactory]:
    """Decorator: ``@mode_behaviour("toy_stay")`` registers the decorated factory as that mode's action."""

    def deco(factory: BehaviourFactory) -> BehaviourFactory:
        return register_mode_behaviour(mode, factory)

    return deco


def unregister_mode_behaviour(mode: str) -> None:
    """Remove the action a plugin or test registered for ``mode`` (the shipped ones stay)."""
    name = str.__str__(mode)
    if name in _SHIPPED:
        raise VocabularyError(f"the behaviour of mode {name!r} is shipped and cannot be removed")
    if MODE_BEHAVIOURS.pop(name, None) is None:
        raise VocabularyError(f"mode {name!r} has no registered behaviour")


for _mode_name, _factory in (
    (Mode.ESTOP, EmergencyRetreat),
    (Mode.NAVIGATE, lambda c: NavigateTo("site", c)),
    (Mode.RETURN, lambda c: NavigateTo("nav_start", c)),
    (Mode.FOLLOW, _follow_or_halt),
    (Mode.PAUSE, lambda c: HoldForWorker(c, "following paused", name="HoldPaused")),
    (Mode.LOCKED, HoldForWorker),
):
    register_mode_behaviour(_mode_name, _factory)
    _SHIPPED.add(_mode_name.value)
del _mode_name, _factory


def validate_tree_vocabulary() -> None:
    """Raise :class:`~agribot.core.vocabulary.VocabularyError` naming every mode without a
    behaviour (and every other gap of the vocabulary the tree depends on)."""
    validate_vocabulary(behaviours=MODE_BEHAVIOURS)


def create_root(config: TreeConfig | None = None) -> py_trees.behaviour.Behaviour:
    """The root behaviour of the mode machine (one guarded action per registered mode)."""
    validate_tree_vocabulary()
    config = config or TreeConfig()
    ns = config.namespace
    modes = py_trees.composites.Selector("Modes", memory=False, children=[
        *(_mode(Mode(mode), action(config), ns) for mode, action in MODE_BEHAVIOURS.items()),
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
