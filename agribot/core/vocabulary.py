"""The robot's vocabulary: its modes, the commands a gesture may give, the activity labels.

Modes and commands are declared once, here, each with every property its consumers read
(README "Adding a command or a mode"); nothing else names them:

- :class:`ModeSpec` (:func:`register_mode`): the report colour, whether the robot follows the
  locked worker in it (the lost-target check, the recorder's and the figures' following), its
  safety gaps (the governor's rules for the locked worker), whether a worker's lock holds in it,
  whether it is latched, where the robot's own events lead from it;
- :class:`CommandSpec` (:func:`register_command`): the mode it enters from each mode, who may
  give it, whether the command gate treats it as urgent.

The gate (:mod:`agribot.commands`), the mode machine (:mod:`behaviours.transitions`, the tree's
one behaviour per mode), the event log, the recorder, the wiring of the stack, the invariant
monitor, the report figure, the mission schema and its expectations read these registries. The
seven modes and seven commands of seed 002 are registered at the bottom of this module; a plugin
(a mission's ``plugins:``) registers more. :func:`validate_vocabulary` checks the whole (every
mode reachable, every reference known, every mode with a behaviour, every gesture's command
registered) and names the missing piece; the tree factory and the mission loader call it.

:class:`Mode` values are interned strings: ``Mode("follow") is Mode.FOLLOW``; a registered
mode is also an attribute (``Mode.TOY_STAY`` after registering ``toy_stay``), ``for m in Mode``
walks the registered modes in registration order, and ``Mode("nope")`` raises ``ValueError``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, ClassVar, Literal

# --------------------------------------------------------------------------- errors and names


class VocabularyError(ValueError):
    """A registration, or the vocabulary as a whole, lacks a piece; the message names it."""


#: Who may give a command: the locked worker (default), ``anyone`` in view (the emergency stop:
#: stopping is always safe) or, while nobody is locked, ``whoever_waves`` (``lock``).
Giver = Literal["locked_worker", "anyone", "whoever_waves"]
GIVERS: tuple[str, ...] = ("locked_worker", "anyone", "whoever_waves")
#: A mode's safety gaps: ``standard`` keeps everyone at ``safety.min_gap`` under the near-people
#: speed cap; ``following`` lets the locked worker be followed at ``safety.follow_near_speed`` and,
#: while she loads (a recognised transition/loading), approached down to ``safety.loading_gap``
#: (seed 000 Eq 15).
Gaps = Literal["standard", "following"]
GAPS: tuple[str, ...] = ("standard", "following")
#: A :attr:`CommandSpec.transitions` key: every mode whose :attr:`ModeSpec.holds_lock` is true
#: and that is not latched (a named mode's own row takes precedence).
ANY_LOCKED = "*"
#: A :attr:`ModeSpec.events` target: hold for the locked worker (``locked``), ``idle`` with nobody.
HOLD = "hold"
#: The robot's own events a mode may react to (:attr:`ModeSpec.events`): the operator's reset of
#: the emergency stop, a lost worker's ``release``, and a navigation behaviour's end.
EVENT_NAMES: tuple[str, ...] = ("reset", "release", "arrived", "unreachable")

_NAME = re.compile(r"^[a-z][a-z0-9_]{0,62}$")
_COLOUR = re.compile(r"^#[0-9a-fA-F]{6}$")
_REQUIRED: Any = object()  # the default of a property every registration must give


def _check_name(kind: str, name: object) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise VocabularyError(f"{kind} name {name!r}: must be lower-case letters, digits and _ (a letter first)")
    return name


def _missing(kind: str, spec: object, docs: Mapping[str, str]) -> None:
    """Raise naming the first property of ``spec`` left at its required default."""
    for f in fields(spec):  # type: ignore[arg-type]
        if getattr(spec, f.name) is _REQUIRED:
            name = getattr(spec, "name", "?")
            raise VocabularyError(f"{kind} {name!r} is missing the property {f.name!r}: {docs[f.name]}")


# --------------------------------------------------------------------------- modes


class _ModeType(type):
    """Lets ``Mode`` be walked, sized and searched like the Enum it replaces."""

    def __iter__(cls) -> Iterator[Mode]:
        return iter(tuple(_MODE_OBJECTS.values()))

    def __len__(cls) -> int:
        return len(_MODE_OBJECTS)

    def __contains__(cls, value: object) -> bool:
        return isinstance(value, str) and str.__str__(value) in _MODE_OBJECTS

    def __getitem__(cls, attribute: str) -> Mode:
        """``Mode["FOLLOW"]``: a mode by its attribute name."""
        for mode in _MODE_OBJECTS.values():
            if mode.name == attribute:
                return mode
        raise KeyError(attribute)


class Mode(str, metaclass=_ModeType):
    """A registered operating mode (seed 002 §2.3); the value is what logs and missions say.

    Instances are interned (one object per name), so ``mode is Mode.FOLLOW`` holds wherever the
    mode came from (a table, the blackboard, ``Mode("follow")``, a pickle); they compare and
    hash as their string. Only :func:`register_mode` makes new ones.
    """

    __slots__ = ()

    IDLE: ClassVar[Mode]  # nobody locked
    LOCKED: ClassVar[Mode]  # locked onto one worker, holding position
    FOLLOW: ClassVar[Mode]
    PAUSE: ClassVar[Mode]
    NAVIGATE: ClassVar[Mode]  # GPS navigation to the mission's site
    RETURN: ClassVar[Mode]  # back to where navigation was first activated
    ESTOP: ClassVar[Mode]  # latched; only the deliberate reset clears it

    def __new__(cls, value: str) -> Mode:
        if type(value) is cls:
            return value  # type: ignore[return-value]
        mode = _MODE_OBJECTS.get(value) if isinstance(value, str) else None
        if mode is None:
            raise ValueError(f"{value!r} is not a registered mode; registered: {', '.join(map(repr, _MODE_OBJECTS))}")
        return mode

    @property
    def value(self) -> str:
        """The mode's name as a plain string (what logs and missions say)."""
        return str.__str__(self)

    @property
    def name(self) -> str:
        """The attribute it is known by on :class:`Mode` (``ESTOP`` for ``emergency_stop``)."""
        return _ATTRIBUTES[str.__str__(self)]

    @property
    def spec(self) -> ModeSpec:
        """The registered properties of this mode."""
        return _MODES[str.__str__(self)]

    def __repr__(self) -> str:
        return f"<Mode.{self.name}: {self.value!r}>"

    def __str__(self) -> str:
        return f"Mode.{self.name}"  # as the Enum it replaces printed (f-strings included)

    def __format__(self, spec: str) -> str:
        return format(str(self), spec)

    def __reduce__(self) -> tuple[Callable[[str], Mode], tuple[str]]:
        return Mode, (self.value,)

    def __copy__(self) -> Mode:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Mode:
        return self


_MODE_DOCS = {
    "name": "the value logs and missions use",
    "colour": "its colour in the report and the annotated video, '#rrggbb'",
    "follows_locked_worker": "whether the robot follows the locked worker in it (True/False): the lost-target "
                             "stop and check, the recorder's and the figures' following",
    "gaps": f"its safety gaps, one of {', '.join(map(repr, GAPS))}",
    "holds_lock": f"whether a worker's lock holds in it and she commands it (True/False): every command's "
                  f"{ANY_LOCKED!r} row applies",
}  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class ModeSpec:
    """One mode of the mode machine and every property its consumers read.

    Required: ``name``; ``colour`` ("#rrggbb": the robot's track and mode strip in ``report.png``,
    the banner of annotated video); ``follows_locked_worker`` (the robot follows the locked
    worker in it: the stack's lost-target stop and the monitor's ``lost_target_moving``, the
    recorder's who-was-followed series, the "Following in the loop" figures); ``gaps`` (the
    safety governor's rules for the locked worker, see :data:`Gaps`); ``holds_lock`` (a worker's
    lock holds in it and she commands it: every command's :data:`ANY_LOCKED` row applies; her
    command into a mode that holds no lock and is not latched releases her lock, as ``unlock``).

    Optional: ``latched`` (no command leaves it, only an event: the emergency stop);
    ``events`` (the robot's own event, one of :data:`EVENT_NAMES`, -> the mode it leads to, or
    :data:`HOLD`; a ``release`` without a row leads to idle); ``attribute`` (the name on
    :class:`Mode`, default the name upper-cased); ``description``.

    A mode also needs one behaviour (``behaviours.tree.register_mode_behaviour``) and a command
    or event that enters it; :func:`validate_vocabulary` checks both.
    """

    name: str = _REQUIRED
    colour: str = _REQUIRED
    follows_locked_worker: bool = _REQUIRED
    gaps: Gaps = _REQUIRED
    holds_lock: bool = _REQUIRED
    latched: bool = False
    events: Mapping[str, str] = field(default_factory=dict, hash=False)
    attribute: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if self.name is _REQUIRED:
            raise VocabularyError("a mode is missing the property 'name': the value logs and missions use")
        _check_name("mode", self.name)
        _missing("mode", self, _MODE_DOCS)
        if not isinstance(self.colour, str) or not _COLOUR.match(self.colour):
            raise VocabularyError(f"mode {self.name!r}: colour {self.colour!r} is not '#rrggbb'")
        for flag in ("follows_locked_worker", "holds_lock", "latched"):
            if not isinstance(getattr(self, flag), bool):
                raise VocabularyError(f"mode {self.name!r}: {flag} must be True or False, got {getattr(self, flag)!r}")
        if self.gaps not in GAPS:
            raise VocabularyError(f"mode {self.name!r}: gaps {self.gaps!r} is not one of {', '.join(map(repr, GAPS))}")
        for event in self.events:
            if event not in EVENT_NAMES:
                raise VocabularyError(f"mode {self.name!r}: unknown event {event!r}; events: {', '.join(EVENT_NAMES)}")
        object.__setattr__(self, "events", MappingProxyType(dict(self.events)))
        attribute = self.attribute or self.name.upper()
        if not attribute.isidentifier() or not attribute.isupper():
            raise VocabularyError(f"mode {self.name!r}: attribute {attribute!r} is not an upper-case identifier")
        object.__setattr__(self, "attribute", attribute)


# --------------------------------------------------------------------------- commands

_COMMAND_DOCS = {
    "name": "the name a mission maps gestures onto",
    "transitions": f"which mode it enters from which: {{mode it is given in (or {ANY_LOCKED!r}): mode it enters}}",
}


@dataclass(frozen=True, kw_only=True)
class CommandSpec:
    """One command a gesture may give, and every property its consumers read.

    Required: ``name``; ``transitions``: the mode it enters from each mode it applies in,
    ``{from: to}`` by mode name, where the key :data:`ANY_LOCKED` stands for every mode in which a
    worker's lock holds (a named mode's own row takes precedence); a mode without a row ignores
    the command. Optional: ``given_by`` (see :data:`Giver`), ``urgent`` (the command gate fires it
    after ``command_gate.emergency_hold`` rather than ``hold``, and the arbiter applies it before
    the other commands of its tick), ``description``.
    """

    name: str = _REQUIRED
    transitions: Mapping[str, str] = field(default=_REQUIRED, hash=False)
    given_by: Giver = "locked_worker"
    urgent: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        if self.name is _REQUIRED:
            raise VocabularyError("a command is missing the property 'name': the name a mission maps gestures onto")
        _check_name("command", self.name)
        _missing("command", self, _COMMAND_DOCS)
        if not isinstance(self.transitions, Mapping) or not self.transitions:
            raise VocabularyError(f"command {self.name!r}: transitions must name at least one mode it enters, "
                                  f"{{from: to}}")  # fmt: skip
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in self.transitions.items()):
            raise VocabularyError(f"command {self.name!r}: transitions map mode names to mode names")
        object.__setattr__(self, "transitions", MappingProxyType({str(k): str(v) for k, v in self.transitions.items()}))
        if self.given_by not in GIVERS:
            raise VocabularyError(f"command {self.name!r}: given_by {self.given_by!r} is not one of "
                                  f"{', '.join(map(repr, GIVERS))}")  # fmt: skip
        if not isinstance(self.urgent, bool):
            raise VocabularyError(f"command {self.name!r}: urgent must be True or False, got {self.urgent!r}")


# --------------------------------------------------------------------------- the registries

_MODES: dict[str, ModeSpec] = {}
_MODE_OBJECTS: dict[str, Mode] = {}
_ATTRIBUTES: dict[str, str] = {}
_COMMANDS: dict[str, CommandSpec] = {}
_BUILT_IN: set[tuple[str, str]] = set()  # ("mode" | "command", name) of the shipped vocabulary
_state = {"generation": 0}  # bumped on every change: derived tables are recomputed
_cache: dict[str, tuple[int, Any]] = {}


def _changed() -> None:
    _state["generation"] += 1


def _cached(key: str, build: Callable[[], Any]) -> Any:
    gen = _state["generation"]
    hit = _cache.get(key)
    if hit is None or hit[0] != gen:
        hit = (gen, build())
        _cache[key] = hit
    return hit[1]


def register_mode(spec: ModeSpec) -> Mode:
    """Add a mode; returns its :class:`Mode` (also set as ``Mode.<attribute>``). Names are unique."""
    if not isinstance(spec, ModeSpec):
        raise VocabularyError(f"register_mode takes a ModeSpec, got {type(spec).__name__}")
    if spec.name in _MODES:
        raise VocabularyError(f"mode {spec.name!r} is already registered")
    if any(a == spec.attribute for a in _ATTRIBUTES.values()):
        raise VocabularyError(f"mode {spec.name!r}: attribute Mode.{spec.attribute} is already another mode's")
    mode = str.__new__(Mode, spec.name)
    _MODES[spec.name], _MODE_OBJECTS[spec.name], _ATTRIBUTES[spec.name] = spec, mode, spec.attribute
    setattr(Mode, spec.attribute, mode)
    _changed()
    return mode


def register_command(spec: CommandSpec) -> CommandSpec:
    """Add a command; every mode its transitions name must be registered first. Names are unique."""
    if not isinstance(spec, CommandSpec):
        raise VocabularyError(f"register_command takes a CommandSpec, got {type(spec).__name__}")
    if spec.name in _COMMANDS:
        raise VocabularyError(f"command {spec.name!r} is already registered")
    for src, dst in spec.transitions.items():
        for role, mode in (("is given in", src), ("enters", dst)):
            if mode not in _MODES and not (role == "is given in" and mode == ANY_LOCKED):
                raise VocabularyError(f"command {spec.name!r} {role} mode {mode!r}, which is not registered "
                                      f"(register_mode first); registered: {', '.join(_MODES)}")  # fmt: skip
    _COMMANDS[spec.name] = spec
    _changed()
    return spec


def unregister_command(name: str) -> None:
    """Remove a command that a plugin or test registered (the shipped ones stay)."""
    if ("command", name) in _BUILT_IN:
        raise VocabularyError(f"command {name!r} is part of the shipped vocabulary and cannot be removed")
    if name not in _COMMANDS:
        raise VocabularyError(f"command {name!r} is not registered")
    del _COMMANDS[name]
    _changed()


def unregister_mode(name: str) -> None:
    """Remove a mode that a plugin or test registered (the shipped ones stay); no registered
    command may still name it."""
    if ("mode", name) in _BUILT_IN:
        raise VocabularyError(f"mode {name!r} is part of the shipped vocabulary and cannot be removed")
    if name not in _MODES:
        raise VocabularyError(f"mode {name!r} is not registered")
    users = [c.name for c in _COMMANDS.values() if name in c.transitions or name in c.transitions.values()]
    if users:
        raise VocabularyError(f"mode {name!r} is still named by command(s) {', '.join(users)}: unregister them first")
    delattr(Mode, _ATTRIBUTES[name])
    del _MODES[name], _MODE_OBJECTS[name], _ATTRIBUTES[name]
    _changed()


def mode_spec(mode: str) -> ModeSpec:
    """The properties of a registered mode (by :class:`Mode` or name)."""
    try:
        return _MODES[str.__str__(mode)]
    except KeyError:
        raise VocabularyError(f"mode {mode!r} is not registered; registered: {', '.join(_MODES)}") from None


def command_spec(name: str) -> CommandSpec:
    """The properties of a registered command."""
    try:
        return _COMMANDS[name]
    except KeyError:
        raise VocabularyError(f"command {name!r} is not registered; registered: {', '.join(_COMMANDS)}") from None


def is_command(name: str) -> bool:
    """Whether ``name`` is a registered command (not a robot event such as ``release``)."""
    return name in _COMMANDS


def modes() -> tuple[Mode, ...]:
    """Every registered mode, in registration order."""
    return tuple(_MODE_OBJECTS.values())


def mode_specs() -> tuple[ModeSpec, ...]:
    """Every registered mode's properties, in registration order."""
    return tuple(_MODES.values())


def command_specs() -> tuple[CommandSpec, ...]:
    """Every registered command's properties, in registration order."""
    return tuple(_COMMANDS.values())


def mode_colours() -> dict[str, str]:
    """Mode name -> its report colour ("#rrggbb"), in registration order."""
    return _cached("colours", lambda: {s.name: s.colour for s in _MODES.values()})


def following_modes() -> frozenset[str]:
    """Names of the modes in which the robot follows the locked worker."""
    return _cached("following", lambda: frozenset(s.name for s in _MODES.values() if s.follows_locked_worker))


def transition_table() -> Mapping[tuple[Mode, str], Mode]:
    """``{(mode, command): mode entered}`` for every registered pair (commands' rows applied)."""

    def build() -> Mapping[tuple[Mode, str], Mode]:
        table: dict[tuple[Mode, str], Mode] = {}
        for cmd in _COMMANDS.values():
            for name, spec in _MODES.items():
                target = cmd.transitions.get(name)
                if target is None and spec.holds_lock and not spec.latched:
                    target = cmd.transitions.get(ANY_LOCKED)
                if target is not None and target in _MODE_OBJECTS:
                    table[(_MODE_OBJECTS[name], cmd.name)] = _MODE_OBJECTS[target]
        return MappingProxyType(table)

    return _cached("transitions", build)


def event_table() -> Mapping[tuple[Mode, str], Mode | str]:
    """``{(mode, event): mode entered or HOLD}`` from every mode's :attr:`ModeSpec.events`."""

    def build() -> Mapping[tuple[Mode, str], Mode | str]:
        table: dict[tuple[Mode, str], Mode | str] = {}
        for name, spec in _MODES.items():
            for event, target in spec.events.items():
                if target == HOLD:
                    table[(_MODE_OBJECTS[name], event)] = HOLD
                elif target in _MODE_OBJECTS:
                    table[(_MODE_OBJECTS[name], event)] = _MODE_OBJECTS[target]
        return MappingProxyType(table)

    return _cached("events", build)


def validate_vocabulary(*, gestures: Mapping[str, str | None] | None = None,
                        behaviours: Collection[str] | None = None) -> None:  # fmt: skip
    """Check the registered vocabulary as a whole; raise :class:`VocabularyError` naming every
    missing piece: a command naming an unknown mode, an event leading to one, a mode nothing
    enters, a following mode without a lock, and -- where given -- a gesture (``gestures``:
    gesture -> command or None) mapped to an unknown command, a mode without a behaviour
    (``behaviours``: the modes that have one; idle, the tree's fallback, needs none) or a
    behaviour for an unknown mode."""
    problems: list[str] = []
    entered = {"idle"}  # the mode the robot starts in
    for cmd in _COMMANDS.values():
        for src, dst in cmd.transitions.items():
            if src != ANY_LOCKED and src not in _MODES:
                problems.append(f"command {cmd.name!r} is given in mode {src!r}, which is not registered")
            if dst not in _MODES:
                problems.append(f"command {cmd.name!r} enters mode {dst!r}, which is not registered")
    entered |= {m.value for (_, _), m in transition_table().items()}
    for spec in _MODES.values():
        for event, target in spec.events.items():
            if target != HOLD and target not in _MODES:
                problems.append(f"mode {spec.name!r}: event {event!r} leads to mode {target!r}, "
                                f"which is not registered")  # fmt: skip
            entered |= {"locked", "idle"} if target == HOLD else {target}
        if spec.follows_locked_worker and not spec.holds_lock:
            problems.append(f"mode {spec.name!r} follows the locked worker but holds no lock (holds_lock=False)")
        if spec.gaps == "following" and not spec.holds_lock:
            problems.append(f"mode {spec.name!r} has the following gaps but holds no lock (holds_lock=False)")
    for spec in _MODES.values():
        if spec.name not in entered:
            problems.append(f"mode {spec.name!r} is entered by no command: name it in a CommandSpec's transitions "
                            f"(or in another mode's events)")  # fmt: skip
    if behaviours is not None:
        have = {str.__str__(b) for b in behaviours}
        for spec in _MODES.values():
            if spec.name != "idle" and spec.name not in have:
                problems.append(f"mode {spec.name!r} has no behaviour: register one with "
                                f"behaviours.tree.register_mode_behaviour({spec.name!r}, factory)")  # fmt: skip
        for name in sorted(have - set(_MODES)):
            problems.append(f"a behaviour is registered for mode {name!r}, which is not registered")
    for gesture, command in (gestures or {}).items():
        if command is not None and command not in _COMMANDS:
            problems.append(f"gesture {gesture!r} is mapped to command {command!r}, which is not registered; "
                            f"registered: {', '.join(_COMMANDS)}")  # fmt: skip
    if problems:
        raise VocabularyError("the vocabulary is incomplete: " + "; ".join(problems))


# --------------------------------------------------------------------------- live views


class NamesView(Sequence[str]):
    """A read-only, always current sequence of registered names (``in``, iteration, ``len``)."""

    def __init__(self, names: Callable[[], tuple[str, ...]], what: str) -> None:
        self._names, self._what = names, what

    def __getitem__(self, index: int) -> str:  # type: ignore[override]
        return self._names()[index]

    def __len__(self) -> int:
        return len(self._names())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __contains__(self, value: object) -> bool:
        return value in self._names()

    def __eq__(self, other: object) -> bool:
        return tuple(self) == (tuple(other) if isinstance(other, Sequence) and not isinstance(other, str) else other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<registered {self._what}: {self._names()!r}>"


class TableView(Mapping[Any, Any]):
    """A read-only, always current mapping derived from the registries."""

    def __init__(self, table: Callable[[], Mapping[Any, Any]], what: str) -> None:
        self._table, self._what = table, what

    def __getitem__(self, key: Any) -> Any:
        return self._table()[key]

    def __len__(self) -> int:
        return len(self._table())

    def __iter__(self) -> Iterator[Any]:
        return iter(self._table())

    def __repr__(self) -> str:
        return f"<{self._what}: {dict(self._table())!r}>"


class ModeSetView(AbstractSet[Mode]):
    """A read-only, always current set of the registered modes that match a property."""

    def __init__(self, test: Callable[[ModeSpec], bool], what: str) -> None:
        self._test, self._what = test, what

    def _members(self) -> tuple[Mode, ...]:
        return tuple(_MODE_OBJECTS[s.name] for s in _MODES.values() if self._test(s))

    def __contains__(self, value: object) -> bool:
        return isinstance(value, str) and str.__str__(value) in _MODES and self._test(_MODES[str.__str__(value)])

    def __iter__(self) -> Iterator[Mode]:
        return iter(self._members())

    def __len__(self) -> int:
        return len(self._members())

    def __repr__(self) -> str:
        return f"<{self._what}: {set(self._members())!r}>"


#: What a gesture may command (seed 002 §2.2, and every registered command); a mission maps
#: gestures onto these. A live view of the registry.
COMMANDS: Sequence[str] = NamesView(lambda: tuple(_COMMANDS), "commands")
#: The names of the registered modes (what ``expect: {mode: ...}`` may name); a live view.
MODE_NAMES: Sequence[str] = NamesView(lambda: tuple(_MODES), "modes")

# --------------------------------------------------------------------------- the shipped vocabulary


def _builtin_mode(spec: ModeSpec) -> Mode:
    _BUILT_IN.add(("mode", spec.name))
    return register_mode(spec)


def _builtin_command(spec: CommandSpec) -> None:
    _BUILT_IN.add(("command", spec.name))
    register_command(spec)


# A lost worker's errand goes on (the robot keeps her goal); its end holds for the locked worker.
_errand = {"arrived": HOLD, "unreachable": HOLD}
_builtin_mode(ModeSpec(name="idle", colour="#9e9e9e", follows_locked_worker=False, gaps="standard", holds_lock=False,
                       description="nobody locked"))
_builtin_mode(ModeSpec(name="locked", colour="#5c6bc0", follows_locked_worker=False, gaps="standard", holds_lock=True,
                       description="locked onto one worker, holding position and facing her"))
_builtin_mode(ModeSpec(name="follow", colour="#43a047", follows_locked_worker=True, gaps="following",
                       holds_lock=True, description="following the locked worker at the activity's distance"))
_builtin_mode(ModeSpec(name="pause", colour="#fdd835", follows_locked_worker=False, gaps="standard", holds_lock=True,
                       description="following paused, holding for the worker"))
_builtin_mode(ModeSpec(name="navigate", colour="#1e88e5", follows_locked_worker=False, gaps="standard",
                       holds_lock=True, events={"release": "navigate", **_errand},
                       description="GPS navigation to the mission's site"))
_builtin_mode(ModeSpec(name="return", colour="#8e24aa", follows_locked_worker=False, gaps="standard",
                       holds_lock=True, events={"release": "return", **_errand},
                       description="back to where navigation was first activated"))
_builtin_mode(ModeSpec(name="emergency_stop", attribute="ESTOP", colour="#e53935", follows_locked_worker=False,
                       gaps="standard", holds_lock=False, latched=True,
                       events={"reset": "idle", "release": "emergency_stop"},  # the latch holds a lost worker
                       description="latched; only the operator's deliberate reset clears it"))
del _errand

_builtin_command(CommandSpec(name="lock", transitions={"idle": "locked"}, given_by="whoever_waves",
                             description="lock onto the person who waved"))
_builtin_command(CommandSpec(name="unlock", transitions={ANY_LOCKED: "idle"}, description="release the lock"))
_builtin_command(CommandSpec(name="follow", transitions={ANY_LOCKED: "follow"}, description="follow me"))
_builtin_command(CommandSpec(name="pause", transitions={"follow": "pause", "navigate": "locked", "return": "locked"},
                             description="pause following; halt a navigation and wait for the worker"))
_builtin_command(CommandSpec(name="navigate", transitions={ANY_LOCKED: "navigate"},
                             description="drive to the mission's site by GPS"))
_builtin_command(CommandSpec(name="return", transitions={ANY_LOCKED: "return"},
                             description="return to where navigation was first activated"))
_builtin_command(CommandSpec(name="emergency_stop",
                             transitions={"idle": "emergency_stop", ANY_LOCKED: "emergency_stop"},
                             given_by="anyone", urgent=True, description="halt everything and move away from people"))

# --------------------------------------------------------------------------- activities

#: The activity classes the harvest/loading recogniser reports (seed 000 §III-A), in the
#: order of the shipped ST-GCN checkpoint's softmax (the checkpoint stores the list and the
#: loader checks it against :data:`ACTIVITY_CLASSES`).
ACTIVITY_LABELS: tuple[str, ...] = (
    "harvest_standing",
    "harvest_semi_squat",
    "harvest_crouch",
    "transition",
    "loading",
)
#: Every class of the activity network: the activity labels plus the two situation labels
#: it is also trained on (a worker who stands or walks is not harvesting).
ACTIVITY_CLASSES: tuple[str, ...] = (*ACTIVITY_LABELS, "standing", "walking")
#: Labels after which the robot comes near (seed 000 Eq 15); every other label keeps it far.
NEAR_ACTIVITIES: frozenset[str] = frozenset({"transition", "loading"})
#: The harvest postures of seed 000 (the activity labels ``harvest_<posture>``).
HARVEST_POSTURES: tuple[str, ...] = ("standing", "semi_squat", "crouch")
