"""Toy vocabulary for tests: modes, commands, gestures and behaviours registered for one test and
removed after it -- only what the test added, never a name it did not register.

The registries are global to the process, so a test that registers must clean up, and a toy
must never take a name a user might give a real gesture or mode: every toy name starts with
:data:`TOY_PREFIX` (``toy_``), which the shipped vocabulary never uses, and
:class:`ToyVocabulary` refuses any other. Use it as a context manager or through the
``toy_vocabulary`` fixture (:mod:`agribot.testing.pytest_plugin`)::

    with ToyVocabulary() as toys:
        stay = toys.mode("toy_stay", colour="#00897b")
        toys.command("toy_stay", transitions={"follow": "toy_stay"})
        toys.behaviour("toy_stay", lambda c: Halt("staying", namespace=c.namespace))
        ...  # the toy mode exists here
    # ... and is gone here; anything registered before is untouched
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import TracebackType
from typing import Any

from agribot.core.vocabulary import (
    CommandSpec,
    Mode,
    ModeSpec,
    register_command,
    register_mode,
    unregister_command,
    unregister_mode,
)
from agribot.gestures import GestureMotion, GestureSpec, register_gesture, unregister_gesture
from behaviours.tree import BehaviourFactory, register_mode_behaviour, unregister_mode_behaviour

TOY_PREFIX = "toy_"


def _toy(kind: str, name: str) -> str:
    if not name.startswith(TOY_PREFIX):
        raise ValueError(f"toy {kind} {name!r}: a toy's name starts with {TOY_PREFIX!r}, so it never meets a user's")
    return name


class ToyVocabulary:
    """Registers toy modes, commands, gestures and behaviours; :meth:`close` (or leaving the
    ``with`` block) removes exactly those, newest first."""

    def __init__(self) -> None:
        self._undo: list[Callable[[], None]] = []

    def mode(self, name: str, *, colour: str = "#00897b", follows_locked_worker: bool = False,
             gaps: str = "standard", holds_lock: bool = True, **props: Any) -> Mode:  # fmt: skip
        """Register a toy mode (defaults: a mode a locked worker commands, standard gaps)."""
        spec = ModeSpec(name=_toy("mode", name), colour=colour, follows_locked_worker=follows_locked_worker,
                        gaps=gaps, holds_lock=holds_lock, **props)  # type: ignore[arg-type]
        mode = register_mode(spec)
        self._undo.append(lambda: unregister_mode(name))
        return mode

    def command(self, name: str, *, transitions: Mapping[str, str], **props: Any) -> CommandSpec:
        """Register a toy command entering the modes of ``transitions`` ({from: to})."""
        spec = register_command(CommandSpec(name=_toy("command", name), transitions=transitions, **props))
        self._undo.append(lambda: unregister_command(name))
        return spec

    def gesture(self, name: str, command: str | None, motion: GestureMotion | None = None,
                description: str = "a toy gesture", **props: Any) -> GestureSpec:  # fmt: skip
        """Register a toy gesture giving ``command`` (None: no command)."""
        spec = register_gesture(GestureSpec(_toy("gesture", name), command, motion, description, **props))
        self._undo.append(lambda: unregister_gesture(name))
        return spec

    def behaviour(self, mode: str, factory: BehaviourFactory) -> BehaviourFactory:
        """Register ``factory`` as the behaviour of the toy mode ``mode``."""
        register_mode_behaviour(_toy("mode", mode), factory)
        self._undo.append(lambda: unregister_mode_behaviour(mode))
        return factory

    def close(self) -> None:
        """Remove everything this object registered, newest first (nothing else)."""
        while self._undo:
            self._undo.pop()()

    def __enter__(self) -> ToyVocabulary:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:  # fmt: skip
        self.close()
