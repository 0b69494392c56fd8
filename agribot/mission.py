"""Mission files: the YAML schema (pydantic) and a loader with file/line/field errors.

A mission is three parts, each in its own module: the robot/stack configuration
(:mod:`agribot.config.robot`, all a recording or a live robot needs: :meth:`Mission.stack_config`),
the scenario (:mod:`agribot.config.scenario`: workers and their scripts) and the expectations
(:mod:`agribot.config.expectations`). This module is the facade: :class:`Mission` with its
cross-field checks, the loader, and every public name of the three parts re-exported.

A mission declares the world (geodetic origin, crop rows, obstacles, sites), the robot and
its camera, the workers and their scripted timelines, perception noise, the recogniser
family, the gesture -> command map, the safety envelope and the expectations a run must
meet. Every model forbids unknown keys and is frozen: configuration flows from here into
constructors and nothing mutates it. README.md documents every field and its bounds.

Values are strict: a float field takes an int or a float but never a bool or a string, an
int field only an int, a bool field only a bool; every float is finite and every number has
physical bounds (README "Mission format"). The loader refuses, before anything is
validated: files over :data:`MAX_FILE_BYTES`, bytes that are not UTF-8, control characters,
aliases, duplicate keys, nesting deeper than :data:`MAX_DEPTH` and more than
:data:`MAX_NODES` values.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import yaml
from pydantic import (
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

if TYPE_CHECKING:
    from agribot.stack.config import StackConfig

from agribot.config.expectations import (  # noqa: F401 -- re-exported: agribot.mission is the facade
    EXPECT_KEYS,
    MODES,
    Expectation,
    ExpectFollowedOnly,
    ExpectFollowError,
    ExpectIdentitySwitches,
    ExpectIgnored,
    ExpectLocked,
    ExpectLockKept,
    ExpectMinGap,
    ExpectMode,
    ExpectNearGoalLoading,
    ExpectNoAwayFromStill,
    ExpectNoCollision,
    ExpectReached,
    ModeName,
    _expect_kind,
)
from agribot.config.robot import (  # noqa: F401 -- re-exported: agribot.mission is the facade
    Authority,
    Camera,
    CommandGate,
    Extent,
    Following,
    GeoPoint,
    Hold,
    Navigation,
    Obstacle,
    OcclusionZone,
    OperatorEvent,
    Perception,
    Pixels,
    RecogniserChoice,
    Recognisers,
    Robot,
    Row,
    Safety,
    Smoothing,
    Source,
    World,
    _choice,
)
from agribot.config.scenario import (  # noqa: F401 -- re-exported: agribot.mission is the facade
    ACTION_KEYS,
    Action,
    GestureAction,
    Harvest,
    Load,
    LoadSpec,
    Stand,
    Tempo,
    Transition,
    TransitionSpec,
    Turn,
    WalkTo,
    Worker,
    _Action,
    _action_kind,
)
from agribot.config.schema import (  # noqa: F401 -- re-exported: agribot.mission is the facade
    LEG_PREDICTION_TICK,
    MAX_DEPTH,
    MAX_DURATION,
    MAX_FILE_BYTES,
    MAX_GRID_CELLS,
    MAX_IMAGE_SIDE,
    MAX_NODES,
    MAX_STEP,
    MAX_WORLD,
    NAME_PATTERN,
    POSE_MARGIN,
    Bool,
    Coord,
    Finite,
    Fraction,
    Heading,
    Int,
    Name,
    Pos,
    Pose,
    StepTime,
    Strict,
    Time,
    _describe,
    _integer,
    _problems,
    _real,
)
from agribot.core.vocabulary import COMMANDS, VocabularyError, validate_vocabulary
from agribot.gestures import GESTURES, default_command_map
from agribot.plugins import PluginError, load_plugin, plugin_path

# --------------------------------------------------------------------------- mission


class Mission(Strict):
    name: Annotated[str, Field(pattern=NAME_PATTERN)]  # a safe file name: letters, digits, _ . -; not a dot first
    description: Annotated[str, Field(max_length=10_000)] = ""
    seed: Annotated[Int, Field(ge=0, le=2**32 - 1)] = 0
    duration: Annotated[Finite, Field(gt=0.0, le=MAX_DURATION)]  # simulated time [s]
    tick: Annotated[Finite, Field(ge=0.02, le=1.0)] = 0.1  # [s]; 10 Hz
    tick_jitter: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.0  # relative jitter of each tick's length
    world: World = World()
    robot: Robot = Robot()
    workers: list[Worker] = []
    perception: Perception = Perception()
    recognisers: Recognisers = Recognisers()
    gestures: dict[str, str] = {}  # gesture -> command overrides of the seed-002 defaults
    command_gate: CommandGate = CommandGate()
    safety: Safety = Safety()
    authority: Authority = Authority()
    following: Following = Following()
    smoothing: Smoothing = Smoothing()
    navigation: Navigation = Navigation()
    source: Source | None = None  # run on a recording instead of the simulator
    expect: list[Expectation] = []
    # Python files (.py, relative to the mission file's folder) or modules that register modes,
    # commands, gestures and behaviours; imported before anything else is validated.
    plugins: list[Annotated[str, Field(min_length=1, max_length=4096)]] = []

    @model_validator(mode="before")
    @classmethod
    def _load_plugins(cls, data: Any, info: ValidationInfo) -> Any:
        """Import the ``plugins`` first (once per process) and check the vocabulary as a whole
        (:func:`_check_vocabulary`), so the rest of the file is checked against what they register;
        the entries are kept as absolute paths."""
        if not isinstance(data, dict):
            return data
        plugins = data.get("plugins")
        if not isinstance(plugins, list):
            _check_vocabulary("plugins" if "plugins" in data else "")
            return data  # not a list: the field's own check says so
        base = (info.context or {}).get("base_dir")
        resolved, problems = [], []
        for i, spec in enumerate(plugins):
            if not isinstance(spec, str) or not spec:
                resolved.append(spec)
                continue
            try:
                load_plugin(spec, Path(base) if base is not None else None)
            except PluginError as exc:
                problems.append((f"plugins.{i}", str(exc)))
            path = plugin_path(spec, Path(base) if base is not None else None)
            resolved.append(str(path) if path is not None else spec)
        if problems:
            raise _problems(problems)
        _check_vocabulary("plugins")
        return {**data, "plugins": resolved}

    @model_validator(mode="after")
    def _consistent(self) -> Mission:
        problems = [*self._references(), *self._speed_caps(), *self._extent(), *self._timing(), *self._recording()]
        if problems:
            raise _problems(problems)
        return self

    def _references(self) -> list[tuple[str, str]]:
        """Worker ids unique; sites, workers named by navigation and expectations exist."""
        out = []
        ids = [w.id for w in self.workers]
        if len(set(ids)) != len(ids):
            out.append(("workers", f"worker ids must be unique, got {ids}"))
        if self.navigation.site is not None and self.navigation.site not in self.world.sites:
            out.append(("navigation.site", f"navigation.site {self.navigation.site!r} is not among world.sites"))
        sites = set(self.world.sites) | {"nav_start"}
        for i, exp in enumerate(self.expect):
            if isinstance(exp, ExpectReached) and exp.reached not in sites:
                out.append((f"expect.{i}.reached", f"expect: reached {exp.reached!r} is not a site"))
            if isinstance(exp, ExpectLocked) and exp.locked is not None and exp.locked not in ids:
                out.append((f"expect.{i}.locked", f"expect: locked {exp.locked!r} is not a worker id"))
            if isinstance(exp, ExpectFollowedOnly) and exp.followed_only not in ids:
                out.append((f"expect.{i}.followed_only",
                            f"expect: followed_only {exp.followed_only!r} is not a worker id"))
        return out

    def _speed_caps(self) -> list[tuple[str, str]]:
        """Every speed limit of the safety envelope and navigation within the robot's top speed; a
        problem is reported at the speed limit when the file sets it, else at ``robot.max_speed``."""
        top = self.robot.max_speed
        out = []
        for block, names in ((self.safety, ("near_speed", "follow_near_speed", "retreat_speed")),
                             (self.navigation, ("cruise_speed", "approach_speed"))):  # fmt: skip
            part = "safety" if block is self.safety else "navigation"
            for name in names:
                v = getattr(block, name)
                if v > top:
                    field = f"{part}.{name}" if name in block.model_fields_set else "robot.max_speed"
                    out.append((field, f"{part}.{name} {v:g} m/s exceeds robot.max_speed {top:g} m/s"))
        return out

    def _extent(self) -> list[tuple[str, str]]:
        """Planning grid small enough to allocate; poses and walk targets near the world."""
        out = []
        w, h = self.world.size
        res = self.navigation.grid_resolution
        cells = math.ceil(w / res) * math.ceil(h / res)
        if cells > MAX_GRID_CELLS:
            out.append(("world.size", f"the {w:g} x {h:g} m world at navigation.grid_resolution {res:g} m is "
                                      f"{cells} planning cells, over {MAX_GRID_CELLS}: make it smaller or coarser"))
        points = {"robot.pose": self.robot.pose[:2]}
        for i, worker in enumerate(self.workers):
            points[f"workers.{i}.pose"] = worker.pose[:2]
            for j, step in enumerate(worker.script):
                if isinstance(step, WalkTo):
                    points[f"workers.{i}.script.{j}.walk_to"] = step.walk_to
        for field, (x, y) in points.items():
            if not (-POSE_MARGIN <= x <= w + POSE_MARGIN and -POSE_MARGIN <= y <= h + POSE_MARGIN):
                out.append((field, f"({x:g}, {y:g}) m lies over {POSE_MARGIN:g} m outside the {w:g} x {h:g} m world"))
        return out

    def _timing(self) -> list[tuple[str, str]]:
        """The leg predictor's fixed rate."""
        if self.perception.leg_prediction and not math.isclose(self.tick, LEG_PREDICTION_TICK, rel_tol=1e-6):
            return [("tick", f"tick must be {LEG_PREDICTION_TICK} s while perception.leg_prediction is true "
                             f"(the shipped STS-GCN leg predictor is trained at 10 Hz); got {self.tick:g} s")]
        return []

    def _recording(self) -> list[tuple[str, str]]:
        """A recording has no ground truth for the oracle or the script."""
        if self.source is None:
            return []
        out = []
        for kind in ("gesture", "activity"):
            family = getattr(self.recognisers, kind).family
            if kind in self.recognisers.model_fields_set and family != "neural":
                out.append((f"recognisers.{kind}", f"recognisers.{kind}: {family!r} needs the simulator's ground "
                                                   f"truth; a mission with a source can only use 'neural'"))
        return out

    @field_validator("gestures")
    @classmethod
    def _known_gestures(cls, mapping: dict[str, str]) -> dict[str, str]:
        for g, c in mapping.items():
            if g not in GESTURES:
                raise ValueError(f"unknown gesture {g!r}; known: {', '.join(sorted(GESTURES))}")
            if c not in COMMANDS:
                raise ValueError(f"unknown command {c!r} for {g!r}; known: {', '.join(COMMANDS)}")
        return mapping

    def command_map(self) -> dict[str, str]:
        """Gesture -> command: seed 002 defaults with this mission's overrides."""
        return {**default_command_map(), **self.gestures}

    def stack_config(self) -> StackConfig:
        """The robot/stack part of this mission (:class:`agribot.stack.config.StackConfig`)."""
        from agribot.stack.config import StackConfig

        return StackConfig.from_mission(self)

    def target_site(self) -> str | None:
        """The site "navigate" drives to."""
        if self.navigation.site is not None:
            return self.navigation.site
        return next(iter(self.world.sites), None)


Robot.model_rebuild()


def _check_vocabulary(field: str) -> None:
    """The registered vocabulary is whole: every mode reachable and with a behaviour, every
    gesture's command registered; a plugin that forgot a piece is named at ``field``."""
    from behaviours.tree import MODE_BEHAVIOURS  # the tree's registry: imported only to check it

    try:
        validate_vocabulary(gestures={g: s.command for g, s in GESTURES.items()}, behaviours=MODE_BEHAVIOURS)
    except VocabularyError as exc:
        raise _problems([(field, str(exc))]) from None


class MissionError(Exception):
    """A mission file that cannot be used; the message names file, line and field path."""


# --------------------------------------------------------------------------- loading

#: Characters YAML allows in a stream (PyYAML's reader check): no other control characters.
_NON_PRINTABLE = re.compile("[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


class _RefusedError(Exception):
    """A mission file refused by the loader at ``mark`` (a YAML mark; None: the whole file)."""

    def __init__(self, mark: yaml.Mark | None, message: str) -> None:
        super().__init__(message)
        self.mark, self.message = mark, message


class _MissionLoader(yaml.SafeLoader):
    """``yaml.safe_load``'s loader, stricter: no aliases, no duplicate keys, bounded depth and size;
    YAML 1.2 exponents (``1e-5``, ``2E3``) are floats, not strings."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise _RefusedError(event.start_mark, f"alias *{event.anchor} refused: a mission file may not use aliases")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise _RefusedError(event.start_mark, f"more than {MAX_NODES} values: a mission file is not that large")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _RefusedError(event.start_mark, f"nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # unhashable: the base class reports it
                continue
            if first is not key_node:
                raise _RefusedError(key_node.start_mark,
                               f"duplicate key {key!r} (first at line {first.start_mark.line + 1})")
        return super().construct_mapping(node, deep)


_MissionLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789")
)


def _decode(data: bytes, source: str) -> str:
    """Strict UTF-8 text of a mission file (a leading byte-order mark dropped); refuse others."""
    if len(data) > MAX_FILE_BYTES:
        raise MissionError(f"{source}: {len(data)} bytes: a mission file may be at most {MAX_FILE_BYTES} bytes")
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise MissionError(f"{source}:{line}:{column}: not UTF-8 text (byte 0x{data[exc.start]:02x})") from None


def _check_text(text: str, source: str) -> None:
    """Refuse text over the size limit or with characters YAML does not allow (control characters)."""
    if len(text) > MAX_FILE_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_BYTES:
        raise MissionError(f"{source}: a mission file may be at most {MAX_FILE_BYTES} bytes")
    bad = _NON_PRINTABLE.search(text)
    if bad is not None:
        line = text.count("\n", 0, bad.start()) + 1
        column = bad.start() - (text.rfind("\n", 0, bad.start()) + 1) + 1
        raise MissionError(f"{source}:{line}:{column}: control character U+{ord(bad.group()):04X} is not allowed")


def _load_yaml(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """The data and the node tree of ``text`` (see :class:`_MissionLoader`); MissionError on a refusal."""
    loader = _MissionLoader(text)
    try:
        root = loader.get_single_node()
        return (loader.construct_document(root) if root is not None else None), root
    except _RefusedError as exc:
        where = f"{source}:{exc.mark.line + 1}:{exc.mark.column + 1}" if exc.mark else source
        raise MissionError(f"{where}: {exc.message}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        raise MissionError(f"{where}: YAML syntax error: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise MissionError(f"{source}: YAML error: {exc}") from None
    finally:
        loader.dispose()


def _locate(node: yaml.Node | None, loc: tuple[int | str, ...]) -> yaml.Node | None:
    """The YAML node at a pydantic error location, as deep as the path resolves."""
    for key in loc:
        if isinstance(node, yaml.MappingNode):
            nxt = next((v for k, v in node.value if k.value == key), None)
            if nxt is None:
                nxt = next((k for k, _ in node.value if k.value == key), None)
                return nxt or node
            node = nxt
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            if key >= len(node.value):
                return node
            node = node.value[key]
        else:
            continue  # pydantic adds union tags to the path: skip them
    return node


def _problem_lines(exc: ValidationError, root: yaml.Node | None, source: str) -> list[str]:
    """One ``source:line: field.path: why`` per problem (cross-field errors expanded)."""
    lines = []
    for err in exc.errors():
        base = tuple(err["loc"])
        problems = (err.get("ctx") or {}).get("problems") if err["type"] == "mission" else None
        for sub, msg in problems or [("", err["msg"])]:
            rest = tuple(int(p) if p.isdigit() else p for p in sub.split(".") if p)
            node = _locate(root, base + rest) if root is not None else None
            line = f":{node.start_mark.line + 1}" if node is not None else ""
            path = ".".join(part for part in (_field_path(base) if base else "", sub) if part) or "(top level)"
            lines.append(f"{source}{line}: {path}: {msg}")
    return lines


def parse_mission(text: str | bytes, source: str = "<mission>", base_dir: str | Path | None = None) -> Mission:
    """Parse and validate mission YAML ``text`` (or the file's bytes); raise :class:`MissionError`
    on any problem, one ``source:line: field: why`` line per problem. ``base_dir``: where the
    ``plugins:`` files lie (the mission file's folder; default the working directory)."""
    text = _decode(text, source) if isinstance(text, bytes) else text
    _check_text(text, source)
    data, root = _load_yaml(text, source)
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping of keys, got {type(data).__name__}")
    try:
        return Mission.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as exc:
        raise MissionError("invalid mission\n  " + "\n  ".join(_problem_lines(exc, root, source))) from None


#: Mission keys that belong to a simulated scenario or its expectations, not to a robot.
SCENARIO_KEYS = ("duration", "tick_jitter", "workers", "expect")


def parse_stack_config(text: str | bytes, source: str = "<robot>", base_dir: str | Path | None = None) -> StackConfig:
    """A robot's stack configuration (for a recording or a live robot) from YAML ``text``: a
    mission file's robot/stack sections (``world``, ``robot``, ``perception``, ``recognisers``,
    ``gestures``, ``command_gate``, ``safety``, ``authority``, ``following``, ``smoothing``,
    ``navigation``, ``tick``, ``seed``, ``source``, ``plugins``), checked by the same schema, bounds and
    cross-field rules; a scenario key (:data:`SCENARIO_KEYS`) is an error. Raises
    :class:`MissionError` with one ``source:line: field: why`` line per problem."""
    text = _decode(text, source) if isinstance(text, bytes) else text
    _check_text(text, source)
    data, root = _load_yaml(text, source)
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a robot configuration must be a mapping of keys, got {type(data).__name__}")
    scenario = [k for k in SCENARIO_KEYS if k in data]
    if scenario:
        raise MissionError(f"{source}: {', '.join(scenario)}: a robot configuration has no scenario "
                           f"({', '.join(SCENARIO_KEYS)} belong to a mission)")  # fmt: skip
    try:
        mission = Mission.model_validate({"name": "robot", **data, "duration": MAX_DURATION},
                                         context={"base_dir": base_dir})  # fmt: skip
    except ValidationError as exc:
        raise MissionError("invalid robot configuration\n  " + "\n  ".join(_problem_lines(exc, root, source))) from None
    return mission.stack_config()


def _field_path(loc: tuple[int | str, ...]) -> str:
    """Dotted field path, without the union tags pydantic inserts after a list index."""
    parts: list[str] = []
    for i, part in enumerate(loc):
        is_tag = i > 0 and isinstance(loc[i - 1], int) and part in (*ACTION_KEYS, *EXPECT_KEYS)
        is_tag = is_tag or (isinstance(part, str) and "[" in part)  # a union member: float | literal['robot']
        if not is_tag:
            parts.append(str(part))
    return ".".join(parts) or "(top level)"


def with_overrides(mission: Mission, changes: dict[str, Any], origin: str = "command line") -> Mission:
    """``mission`` with top-level fields replaced (``{"duration": 30.0, "seed": 2}``), validated
    again as a whole (what the file left unset stays unset); raise :class:`MissionError` naming
    ``origin`` and the field."""
    data = mission.model_dump(by_alias=True, exclude_unset=True) | changes
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        raise MissionError("invalid override\n  " + "\n  ".join(_problem_lines(exc, None, origin))) from None


def _read(path: Path, what: str) -> bytes:
    """A configuration file's bytes (one more than the size limit, so the parser can refuse it)."""
    try:
        with path.open("rb") as f:
            return f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise MissionError(f"{path}: cannot read {what}: {exc.strerror}") from None


def load_mission(path: str | Path) -> Mission:
    """Load a mission file; raise :class:`MissionError` naming file, line and field."""
    return parse_mission(_read(Path(path), "mission file"), str(path), Path(path).parent)


def load_stack_config(path: str | Path) -> StackConfig:
    """Load a robot's stack configuration file (:func:`parse_stack_config`)."""
    return parse_stack_config(_read(Path(path), "robot configuration"), str(path), Path(path).parent)
