"""Mission files: the YAML schema (pydantic) and a loader with file/line/field errors.

A mission declares the world (geodetic origin, crop rows, obstacles, sites), the robot and
its camera, the workers and their scripted timelines, perception noise, the recogniser
family, the gesture -> command map, the safety envelope and the expectations a run must
meet. Every model forbids unknown keys and is frozen: configuration flows from here into
constructors and nothing mutates it. README.md documents every field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from agribot.gestures import GESTURES, default_command_map

COMMANDS: tuple[str, ...] = (
    "lock",
    "unlock",
    "follow",
    "pause",
    "navigate",
    "return",
    "emergency_stop",
)

Pos = tuple[float, float]
Pose = tuple[float, float, float]
NonNeg = Annotated[float, Field(ge=0.0)]
Pos_ = Annotated[float, Field(gt=0.0)]


class Strict(BaseModel):
    """Base for every mission model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


# --------------------------------------------------------------------------- world


class GeoPoint(Strict):
    lat: Annotated[float, Field(ge=-90.0, le=90.0)]
    lon: Annotated[float, Field(ge=-180.0, le=180.0)]


class Row(Strict):
    """A crop row: a box from ``from`` to ``to`` (its centre line) [m], blocking and hiding."""

    start: Pos = Field(alias="from")
    to: Pos
    width: Pos_ = 0.8
    height: Pos_ = 1.4


class Obstacle(Strict):
    """A solid box: centre [m], size (along x, along y) [m], height [m], yaw [deg]."""

    center: Pos
    size: tuple[Pos_, Pos_] = (1.0, 1.0)
    height: Pos_ = 1.0
    yaw_deg: float = 0.0


class OcclusionZone(Strict):
    """Foliage that hides joints below ``height`` [m] but does not block the robot."""

    center: Pos
    size: tuple[Pos_, Pos_]
    height: Pos_ = 0.8


class World(Strict):
    origin: GeoPoint = GeoPoint(lat=39.3621, lon=22.9420)
    size: tuple[Pos_, Pos_] = (50.0, 30.0)  # extent of the local east-north frame [m]
    rows: list[Row] = []
    obstacles: list[Obstacle] = []
    occlusion_zones: list[OcclusionZone] = []
    sites: dict[str, GeoPoint] = {}

    @model_validator(mode="after")
    def _sites_inside(self) -> World:
        from agribot.navigation.geodesy import LocalFrame

        frame = LocalFrame(self.origin.lat, self.origin.lon)
        w, h = self.size
        for name, site in self.sites.items():
            e, n = frame.to_local(site.lat, site.lon)
            if not (0.0 <= e <= w and 0.0 <= n <= h):
                raise ValueError(f"site {name!r} lies at ({e:.1f}, {n:.1f}) m, outside the world (0..{w}, 0..{h})")
        return self


# --------------------------------------------------------------------------- robot


class Camera(Strict):
    """Pinhole RGB-D camera at the robot's centre, ``height`` [m] up, pitched down."""

    height: Pos_ = 1.7
    pitch_deg: Annotated[float, Field(ge=-10.0, le=80.0)] = 20.0
    fx: Annotated[float, Field(gt=50.0, lt=5000.0)] = 615.0
    fy: Annotated[float, Field(gt=50.0, lt=5000.0)] = 615.0
    cx: Annotated[float, Field(gt=0.0)] = 320.0
    cy: Annotated[float, Field(gt=0.0)] = 240.0
    size: tuple[Annotated[int, Field(gt=0)], Annotated[int, Field(gt=0)]] = (640, 480)
    fps: Pos_ = 30.0
    max_range: Pos_ = 15.0  # seed 002 sensing range [m]
    min_range: NonNeg = 0.3

    @model_validator(mode="after")
    def _principal_point_inside(self) -> Camera:
        w, h = self.size
        if not (0 < self.cx < w and 0 < self.cy < h):
            raise ValueError(f"principal point ({self.cx}, {self.cy}) lies outside the {w}x{h} image")
        return self


class Robot(Strict):
    pose: Pose = (0.0, 0.0, 0.0)  # x, y [m], heading [rad]
    length: Pos_ = 1.2  # L in seed 000 Eq 15 [m]
    width: Pos_ = 0.7
    max_speed: Pos_ = 1.0  # [m/s]
    max_reverse: NonNeg = 0.3  # [m/s]
    max_accel: Pos_ = 0.8  # [m/s^2]
    max_yaw_rate: Pos_ = 1.2  # [rad/s]
    max_yaw_accel: Pos_ = 3.0  # [rad/s^2]
    camera: Camera = Camera()
    proximity_range: NonNeg = 2.5  # [m] 360-degree safety ring (LiDAR/bumper) that sees legs; 0: none
    operator: list[OperatorEvent] = []


class OperatorEvent(Strict):
    """Something a person does at the robot itself, e.g. the deliberate e-stop reset."""

    at: NonNeg
    reset_estop: bool = True


# --------------------------------------------------------------------------- workers


class _Action(Strict):
    at: NonNeg | None = None  # absolute start [s]; default: right after the previous action


class WalkTo(_Action):
    walk_to: Pos
    speed: Annotated[float, Field(gt=0.0, le=2.5)] = 1.0


class Stand(_Action):
    stand: Pos_  # duration [s]


class Turn(_Action):
    turn: float | Literal["robot"]  # heading [deg], or face the robot
    duration: Pos_ = 0.8


class GestureAction(_Action):
    gesture: str
    duration: Pos_ = Field(2.0, alias="for")  # movement time [s], onset/release included
    tempo: Pos_ = 1.0
    amplitude: Pos_ = 1.0

    @field_validator("gesture")
    @classmethod
    def _known_gesture(cls, v: str) -> str:
        if v not in GESTURES:
            raise ValueError(f"unknown gesture {v!r}; known: {', '.join(sorted(GESTURES))}")
        return v


class Harvest(_Action):
    harvest: Literal["standing", "semi_squat", "crouch"]
    side: Literal["left", "right"] = "left"
    duration: Pos_ = Field(10.0, alias="for")
    drift: Annotated[float, Field(ge=0.0, le=0.5)] = 0.0  # walking along the row [m/s]
    tempo: Pos_ = 0.8


class TransitionSpec(Strict):
    duration: Annotated[float, Field(gt=0.1, le=3.0)] = 0.8


class Transition(_Action):
    transition: TransitionSpec = TransitionSpec()


class LoadSpec(Strict):
    duration: Pos_ = Field(5.0, alias="for")


class Load(_Action):
    load: LoadSpec = LoadSpec()


ACTION_KEYS = ("walk_to", "stand", "turn", "gesture", "harvest", "transition", "load")


def _action_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        found = [k for k in ACTION_KEYS if k in value]
        return found[0] if len(found) == 1 else None
    return next((k for k in ACTION_KEYS if hasattr(value, k)), None)


Action = Annotated[
    Annotated[WalkTo, Tag("walk_to")]
    | Annotated[Stand, Tag("stand")]
    | Annotated[Turn, Tag("turn")]
    | Annotated[GestureAction, Tag("gesture")]
    | Annotated[Harvest, Tag("harvest")]
    | Annotated[Transition, Tag("transition")]
    | Annotated[Load, Tag("load")],
    Discriminator(
        _action_kind,
        custom_error_type="action",
        custom_error_message=f"each script step needs exactly one of: {', '.join(ACTION_KEYS)}",
    ),
]


class Worker(Strict):
    id: Annotated[str, Field(min_length=1)]
    height: Annotated[float, Field(ge=1.3, le=2.1)] = 1.7  # [m]
    build: Annotated[float, Field(ge=0.8, le=1.3)] = 1.0
    pose: Pose
    script: list[Action] = []


# --------------------------------------------------------------------------- perception etc.


class Perception(Strict):
    pixel_sigma: NonNeg = 1.5  # keypoint noise [px]
    depth_sigma: NonNeg = 0.005  # depth noise at 1 m [m]; grows with distance squared
    joint_dropout: Annotated[float, Field(ge=0.0, le=0.9)] = 0.02  # per joint and frame
    detection_min_joints: Annotated[int, Field(ge=1, le=17)] = 5
    following_point: Literal["hips", "hips_knees"] = "hips"  # seed 000 Eq 14 | seed 001
    # seed 001: STS-GCN lower-limb prediction fused with observations (Eq 1-2) in the tracker
    leg_prediction: bool = True  # measured better than Kalman-only: `agribot eval tracking`
    leg_weights: str | None = None  # tracking weights file; default: models/weights/tracking.pt
    stall_rate: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0  # chance per tick that the camera stalls
    stall_duration: NonNeg = 0.5  # [s] how long a stall lasts


class RecogniserChoice(Strict):
    """Which family backs a recogniser, and the oracle's imperfections."""

    family: Literal["scripted", "oracle", "neural"] = "oracle"
    delay: NonNeg = 0.5  # oracle: ground truth seen this late [s]
    confidence: Annotated[float, Field(gt=0.0, le=1.0)] = 0.95
    flicker: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0  # oracle: chance per tick of a wrong label
    confusion: dict[str, dict[str, Annotated[float, Field(ge=0.0, le=1.0)]]] = {}
    weights: str | None = None  # neural: weights file; default: the shipped model


def _choice(v: Any) -> Any:
    return {"family": v} if isinstance(v, str) else v


class Recognisers(Strict):
    gesture: RecogniserChoice = RecogniserChoice(family="neural")  # the shipped LSTM (seed 002)
    activity: RecogniserChoice = RecogniserChoice(family="neural")  # the shipped ST-GCN (seed 000)

    @field_validator("gesture", "activity", mode="before")
    @classmethod
    def _shorthand(cls, v: Any) -> Any:
        return _choice(v)


class CommandGate(Strict):
    """A command fires when its gesture is held this long at this confidence."""

    hold: NonNeg = 0.3  # [s]
    emergency_hold: NonNeg = 0.1  # [s]: emergency stop uses the shortest window
    min_confidence: Annotated[float, Field(gt=0.0, le=1.0)] = 0.7
    rearm: NonNeg = 0.5  # [s] of another label before the same gesture fires again


class Safety(Strict):
    """The safety envelope (README "Safety envelope").

    Seed 002 keeps 0.5 m from people; seed 000's loading stand-off leaves 0.4 m between the
    robot's front and the worker. Both hold: ``min_gap`` applies to everyone, except the
    locked worker while near-following (transition/loading), who may be approached to
    ``loading_gap``. Nothing ever closes a gap below ``hard_gap``.
    """

    min_gap: Pos_ = 0.5  # [m] robot front to a person's following point
    loading_gap: Pos_ = 0.4  # [m]
    hard_gap: Pos_ = 0.3  # [m]
    perception_margin: NonNeg = 0.1  # [m] braking room kept for error in the tracked position
    near_radius: Pos_ = 1.5  # "near people" [m] from the robot front
    near_speed: Pos_ = 0.2  # seed 002 speed cap near people [m/s]
    follow_near_speed: Pos_ = 0.5  # cap near the locked worker while following (seed 000 Fig. 8)
    obstacle_margin: NonNeg = 0.3  # "near obstacles" [m]
    stale_after: Pos_ = 0.3  # perception older than this stops the robot [s]
    estop_clearance: Pos_ = 1.5  # e-stop retreat restores this distance to people [m]
    retreat_speed: Pos_ = 0.2  # [m/s]

    @model_validator(mode="after")
    def _ordered(self) -> Safety:
        if not self.hard_gap <= self.loading_gap <= self.min_gap:
            raise ValueError("safety gaps must satisfy hard_gap <= loading_gap <= min_gap")
        return self


class Following(Strict):
    """Seed 000 Eq 15-17 constants."""

    far_offset: Pos_ = 1.4  # d_goal = far_offset + L/2 while harvesting, walking, standing [m]
    near_offset: Pos_ = 0.4  # d_goal = near_offset + L/2 in transition and loading [m]
    kp: float = 0.8
    ki: float = 1e-5
    kd: float = 0.1
    lost_after: Pos_ = 1.0  # coast the Kalman target at most this long [s]
    feedforward: bool = True  # add the target's Kalman radial speed to Eq 16's output


class Navigation(Strict):
    site: str | None = None  # target site for "navigate"; default: the only/first site
    cruise_speed: Pos_ = 0.8  # [m/s]
    approach_radius: Pos_ = 3.0  # slow final approach inside this distance [m]
    approach_speed: Pos_ = 0.3  # [m/s]
    arrival_tolerance: Pos_ = 0.3  # [m]
    lookahead: Pos_ = 1.5  # pure-pursuit lookahead [m]
    gnss: Literal["rtk", "standard"] = "rtk"  # receiver preset (agribot.navigation.gnss.GNSS_PRESETS)
    gnss_sigma: NonNeg | None = None  # override the preset's white fix noise per axis [m]
    gnss_dropout_rate: NonNeg = 0.0  # GNSS outages begun per second of driving [1/s]
    gnss_outage: Pos_ = 3.0  # mean outage length [s] (exponential)
    keep_out_sigmas: NonNeg = 2.0  # plan this many σ of the receiver's uncorrelatable bias wider [m/m]
    odometry_sigma: NonNeg = 0.02  # relative wheel-speed noise
    grid_resolution: Annotated[float, Field(gt=0.02, le=1.0)] = 0.2  # planning grid cell [m]
    clearance_weight: NonNeg = 2.0  # planning cost added at the obstacle keep-out (x free cost)
    clearance_decay: Pos_ = 0.4  # ... decaying over this distance [m]
    blocked_timeout: Pos_ = 15.0  # no progress this long [s] -> unreachable: halt, wait for the worker
    replan_period: Pos_ = 1.0  # at most one replan per this many seconds while blocked [s]
    give_way: NonNeg = 2.0  # wait this long [s] for a person on the path before planning round them


class Source(Strict):
    """A recording or camera to run the stack on instead of the simulator (``agribot run``;
    README "Running on a recording"). ``duration`` then caps the recording time used."""

    path: Annotated[str, Field(min_length=1)]  # video, camera:N, realsense, .bag/.db3, ROS 2 bag folder
    pose: str = "mediapipe"  # pose backend (agribot.pose)
    pose_model: str | None = None  # model file for backends that need one (yolo-onnx)
    color_topic: str | None = None  # ROS 2 bags: default /camera/color/image_raw
    depth_topic: str | None = None  # default /camera/aligned_depth_to_color/image_raw
    camera_info_topic: str | None = None  # default /camera/color/camera_info
    body_height: Annotated[float, Field(ge=1.0, le=2.2)] = 1.7  # [m] assumed for distance without depth


# --------------------------------------------------------------------------- expectations


class ExpectMode(Strict):
    mode: str
    at: NonNeg


class ExpectLocked(Strict):
    locked: str | None  # worker id, or null for "nobody"
    at: NonNeg


class ExpectReached(Strict):
    reached: str  # a site name, or "nav_start"
    within: Pos_  # [s] of mission time


class ExpectMinGap(Strict):
    min_gap: Pos_  # [m] robot front to every person, over the whole run


class ExpectIgnored(Strict):
    ignored_commands_from_others: bool


class ExpectFollowError(Strict):
    follow_distance_rms: Pos_  # [m] per activity, after settling
    settle: NonNeg = 3.0  # [s] after each change of distance goal


class ExpectNoCollision(Strict):
    no_collision: bool


class ExpectIdentitySwitches(Strict):
    identity_switches: Annotated[int, Field(ge=0)]  # at most this many track identity switches


class ExpectFollowedOnly(Strict):
    followed_only: str  # worker id: while following, the locked track only ever saw this worker


EXPECT_KEYS = ("mode", "locked", "reached", "min_gap", "ignored_commands_from_others",
               "follow_distance_rms", "no_collision", "identity_switches", "followed_only")  # fmt: skip


def _expect_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        found = [k for k in EXPECT_KEYS if k in value]
        return found[0] if len(found) == 1 else None
    return next((k for k in EXPECT_KEYS if hasattr(value, k)), None)


Expectation = Annotated[
    Annotated[ExpectMode, Tag("mode")]
    | Annotated[ExpectLocked, Tag("locked")]
    | Annotated[ExpectReached, Tag("reached")]
    | Annotated[ExpectMinGap, Tag("min_gap")]
    | Annotated[ExpectIgnored, Tag("ignored_commands_from_others")]
    | Annotated[ExpectFollowError, Tag("follow_distance_rms")]
    | Annotated[ExpectNoCollision, Tag("no_collision")]
    | Annotated[ExpectIdentitySwitches, Tag("identity_switches")]
    | Annotated[ExpectFollowedOnly, Tag("followed_only")],
    Discriminator(
        _expect_kind,
        custom_error_type="expectation",
        custom_error_message=f"each expectation needs exactly one of: {', '.join(EXPECT_KEYS)}",
    ),
]


# --------------------------------------------------------------------------- mission


class Mission(Strict):
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    seed: int = 0
    duration: Pos_  # simulated time [s]
    tick: Annotated[float, Field(gt=0.0, le=1.0)] = 0.1  # [s]; 10 Hz
    tick_jitter: Annotated[float, Field(ge=0.0, le=0.5)] = 0.0  # relative jitter of each tick's length
    world: World = World()
    robot: Robot = Robot()
    workers: list[Worker] = []
    perception: Perception = Perception()
    recognisers: Recognisers = Recognisers()
    gestures: dict[str, str] = {}  # gesture -> command overrides of the seed-002 defaults
    command_gate: CommandGate = CommandGate()
    safety: Safety = Safety()
    following: Following = Following()
    navigation: Navigation = Navigation()
    source: Source | None = None  # run on a recording instead of the simulator
    expect: list[Expectation] = []

    @model_validator(mode="after")
    def _consistent(self) -> Mission:
        ids = [w.id for w in self.workers]
        if len(set(ids)) != len(ids):
            raise ValueError(f"worker ids must be unique, got {ids}")
        if self.navigation.site is not None and self.navigation.site not in self.world.sites:
            raise ValueError(f"navigation.site {self.navigation.site!r} is not among world.sites")
        sites = set(self.world.sites) | {"nav_start"}
        for exp in self.expect:
            if isinstance(exp, ExpectReached) and exp.reached not in sites:
                raise ValueError(f"expect: reached {exp.reached!r} is not a site")
            if isinstance(exp, ExpectLocked) and exp.locked is not None and exp.locked not in ids:
                raise ValueError(f"expect: locked {exp.locked!r} is not a worker id")
            if isinstance(exp, ExpectFollowedOnly) and exp.followed_only not in ids:
                raise ValueError(f"expect: followed_only {exp.followed_only!r} is not a worker id")
        if self.source is not None:  # a recording has no ground truth for the oracle or the script
            for kind in ("gesture", "activity"):
                family = getattr(self.recognisers, kind).family
                if kind in self.recognisers.model_fields_set and family != "neural":
                    raise ValueError(f"recognisers.{kind}: {family!r} needs the simulator's ground truth; "
                                     f"a mission with a source can only use 'neural'")
        return self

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

    def target_site(self) -> str | None:
        """The site "navigate" drives to."""
        if self.navigation.site is not None:
            return self.navigation.site
        return next(iter(self.world.sites), None)


Robot.model_rebuild()


class MissionError(Exception):
    """A mission file that cannot be used; the message names file, line and field path."""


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


def parse_mission(text: str, source: str = "<mission>") -> Mission:
    """Parse and validate mission YAML ``text``; raise :class:`MissionError` on any problem."""
    try:
        data = yaml.safe_load(text)
        root = yaml.compose(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        raise MissionError(f"{where}: YAML syntax error: {exc.problem}") from None
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping of keys, got {type(data).__name__}")
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = tuple(err["loc"])
            node = _locate(root, loc)
            line = f"{node.start_mark.line + 1}" if node is not None else "?"
            path = _field_path(loc)
            lines.append(f"{source}:{line}: {path}: {err['msg']}")
        raise MissionError("invalid mission\n  " + "\n  ".join(lines)) from None


def _field_path(loc: tuple[int | str, ...]) -> str:
    """Dotted field path, without the union tags pydantic inserts after a list index."""
    parts: list[str] = []
    for i, part in enumerate(loc):
        is_tag = i > 0 and isinstance(loc[i - 1], int) and part in (*ACTION_KEYS, *EXPECT_KEYS)
        if not is_tag:
            parts.append(str(part))
    return ".".join(parts) or "(top level)"


def load_mission(path: str | Path) -> Mission:
    """Load a mission file; raise :class:`MissionError` naming file, line and field."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise MissionError(f"{path}: cannot read mission file: {exc.strerror}") from None
    return parse_mission(text, str(path))

