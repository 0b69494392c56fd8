"""Mission files: the YAML schema (pydantic) and a loader with file/line/field errors.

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
import numbers
import re
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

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

#: The behaviour tree's modes (``behaviours.types.Mode`` values; a test keeps them equal).
ModeName = Literal["idle", "locked", "follow", "pause", "navigate", "return", "emergency_stop"]
MODES: tuple[str, ...] = get_args(ModeName)

# --------------------------------------------------------------------------- limits

MAX_FILE_BYTES = 1 << 20  # a mission file is at most 1 MiB
MAX_DEPTH = 20  # levels of nested mappings/sequences
MAX_NODES = 100_000  # YAML values (keys included) in one file
MAX_DURATION = 86_400.0  # [s] of simulated time: 24 h
MAX_STEP = 3_600.0  # [s] longest script step
MAX_WORLD = 2_000.0  # [m] longest side of the world
POSE_MARGIN = 1_000.0  # [m] poses and targets may lie this far outside the world
MAX_GRID_CELLS = 4_000_000  # planning grid cells: (size_x / grid_resolution) * (size_y / grid_resolution)
MAX_IMAGE_SIDE = 8_192  # [px] camera image width or height
LEG_PREDICTION_TICK = 0.1  # [s] the shipped STS-GCN leg predictor is trained at 10 Hz
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$"  # a safe file name: runs/<name>/


def _describe(v: Any) -> str:
    """``v`` for an error message: its type and a short repr."""
    text = repr(v)
    return f"{type(v).__name__} {text[:40] + '...' if len(text) > 40 else text}"


def _real(v: Any) -> Any:
    """Before every float field: an int or a float, never a bool or a string (YAML ``true``, ``"5"``)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise PydanticCustomError("number_type", "Input should be a number, got {got}", {"got": _describe(v)})
    try:
        return float(v)
    except OverflowError:
        raise PydanticCustomError("finite_number", "Input should be a finite number") from None


def _integer(v: Any) -> Any:
    """Before every int field: an int, never a bool, a float (1.5, 2.0) or a string."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise PydanticCustomError("int_type", "Input should be an integer, got {got}", {"got": _describe(v)})
    return int(v)


Finite = Annotated[float, BeforeValidator(_real), AllowInfNan(False)]
Int = Annotated[int, BeforeValidator(_integer)]
Bool = StrictBool
Coord = Annotated[Finite, Field(ge=-POSE_MARGIN, le=MAX_WORLD + POSE_MARGIN)]  # [m] local east or north
Heading = Annotated[Finite, Field(ge=-4.0 * math.pi, le=4.0 * math.pi)]  # [rad]
Pos = tuple[Coord, Coord]
Pose = tuple[Coord, Coord, Heading]
Fraction = Annotated[Finite, Field(ge=0.0, le=1.0)]
Time = Annotated[Finite, Field(ge=0.0, le=MAX_DURATION)]  # [s] of mission time
StepTime = Annotated[Finite, Field(gt=0.0, le=MAX_STEP)]  # [s] a script step's length
Name = Annotated[str, Field(min_length=1, max_length=64)]


class Strict(BaseModel):
    """Base for every mission model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def _problems(problems: list[tuple[str, str]]) -> PydanticCustomError:
    """One validation error carrying several cross-field ``(field path, why)`` problems;
    :func:`parse_mission` prints one line per problem at the line of its field."""
    summary = "; ".join(f"{field}: {why}" for field, why in problems)
    return PydanticCustomError("mission", "{summary}", {"summary": summary, "problems": problems})


# --------------------------------------------------------------------------- world


class GeoPoint(Strict):
    lat: Annotated[Finite, Field(ge=-90.0, le=90.0)]  # [deg]
    lon: Annotated[Finite, Field(ge=-180.0, le=180.0)]  # [deg]


class Row(Strict):
    """A crop row: a box from ``from`` to ``to`` (its centre line) [m], blocking and hiding."""

    start: Pos = Field(alias="from")
    to: Pos
    width: Annotated[Finite, Field(gt=0.0, le=20.0)] = 0.8  # [m]
    height: Annotated[Finite, Field(gt=0.0, le=10.0)] = 1.4  # [m]


Extent = Annotated[Finite, Field(gt=0.0, le=MAX_WORLD)]  # [m]


class Obstacle(Strict):
    """A solid box: centre [m], size (along x, along y) [m], height [m], yaw [deg]."""

    center: Pos
    size: tuple[Extent, Extent] = (1.0, 1.0)
    height: Annotated[Finite, Field(gt=0.0, le=100.0)] = 1.0
    yaw_deg: Annotated[Finite, Field(ge=-360.0, le=360.0)] = 0.0


class OcclusionZone(Strict):
    """Foliage that hides joints below ``height`` [m] but does not block the robot."""

    center: Pos
    size: tuple[Extent, Extent]
    height: Annotated[Finite, Field(gt=0.0, le=10.0)] = 0.8


class World(Strict):
    origin: GeoPoint = GeoPoint(lat=39.3621, lon=22.9420)
    size: tuple[Extent, Extent] = (50.0, 30.0)  # extent of the local east-north frame [m]
    rows: list[Row] = []
    obstacles: list[Obstacle] = []
    occlusion_zones: list[OcclusionZone] = []
    sites: dict[Name, GeoPoint] = {}

    @model_validator(mode="after")
    def _sites_inside(self) -> World:
        from agribot.navigation.geodesy import LocalFrame

        frame = LocalFrame(self.origin.lat, self.origin.lon)
        w, h = self.size
        outside = []
        for name, site in self.sites.items():
            e, n = frame.to_local(site.lat, site.lon)
            if not (0.0 <= e <= w and 0.0 <= n <= h):
                outside.append((f"sites.{name}",
                                f"site {name!r} lies at ({e:.1f}, {n:.1f}) m, outside the world (0..{w}, 0..{h})"))
        if outside:
            raise _problems(outside)
        return self


# --------------------------------------------------------------------------- robot


Pixels = Annotated[Int, Field(gt=0, le=MAX_IMAGE_SIDE)]  # [px] an image side


class Camera(Strict):
    """Pinhole RGB-D camera at the robot's centre, ``height`` [m] up, pitched down."""

    height: Annotated[Finite, Field(ge=0.2, le=3.0)] = 1.7  # [m]
    pitch_deg: Annotated[Finite, Field(ge=-10.0, le=80.0)] = 20.0
    fx: Annotated[Finite, Field(gt=50.0, lt=5000.0)] = 615.0  # [px]
    fy: Annotated[Finite, Field(gt=50.0, lt=5000.0)] = 615.0  # [px]
    cx: Annotated[Finite, Field(gt=0.0, lt=MAX_IMAGE_SIDE)] = 320.0  # [px]
    cy: Annotated[Finite, Field(gt=0.0, lt=MAX_IMAGE_SIDE)] = 240.0  # [px]
    size: tuple[Pixels, Pixels] = (640, 480)  # [px] width, height
    fps: Annotated[Finite, Field(gt=0.0, le=240.0)] = 30.0  # [1/s]
    max_range: Annotated[Finite, Field(gt=0.0, le=100.0)] = 15.0  # seed 002 sensing range [m]
    min_range: Annotated[Finite, Field(ge=0.0, le=10.0)] = 0.3  # [m]

    @model_validator(mode="after")
    def _principal_point_inside(self) -> Camera:
        w, h = self.size
        if not (0 < self.cx < w and 0 < self.cy < h):
            raise ValueError(f"principal point ({self.cx}, {self.cy}) lies outside the {w}x{h} image")
        if self.min_range >= self.max_range:
            raise _problems([("min_range", f"min_range {self.min_range} m must be below max_range {self.max_range} m")])
        return self


class Robot(Strict):
    pose: Pose = (0.0, 0.0, 0.0)  # x, y [m], heading [rad]
    length: Annotated[Finite, Field(ge=0.3, le=4.0)] = 1.2  # L in seed 000 Eq 15 [m]
    width: Annotated[Finite, Field(ge=0.3, le=3.0)] = 0.7  # [m]
    max_speed: Annotated[Finite, Field(gt=0.0, le=3.0)] = 1.0  # [m/s]
    max_reverse: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.3  # [m/s]
    max_accel: Annotated[Finite, Field(gt=0.0, le=5.0)] = 0.8  # [m/s^2]
    max_yaw_rate: Annotated[Finite, Field(gt=0.0, le=3.0)] = 1.2  # [rad/s]
    max_yaw_accel: Annotated[Finite, Field(gt=0.0, le=10.0)] = 3.0  # [rad/s^2]
    camera: Camera = Camera()
    proximity_range: Annotated[Finite, Field(ge=0.0, le=20.0)] = 2.5  # [m] 360-degree safety ring; 0: none
    operator: list[OperatorEvent] = []


class OperatorEvent(Strict):
    """Something a person does at the robot itself, e.g. the deliberate e-stop reset."""

    at: Time
    reset_estop: Bool = True


# --------------------------------------------------------------------------- workers


class _Action(Strict):
    at: Time | None = None  # absolute start [s]; default: right after the previous action


class WalkTo(_Action):
    walk_to: Pos
    speed: Annotated[Finite, Field(gt=0.0, le=2.5)] = 1.0  # [m/s]


class Stand(_Action):
    stand: StepTime  # duration [s]


class Turn(_Action):
    turn: Annotated[Finite, Field(ge=-720.0, le=720.0)] | Literal["robot"]  # heading [deg], or face the robot
    duration: StepTime = 0.8


Tempo = Annotated[Finite, Field(gt=0.0, le=5.0)]  # relative to the recorded movement


class GestureAction(_Action):
    gesture: str
    duration: StepTime = Field(2.0, alias="for")  # movement time [s], onset/release included
    tempo: Tempo = 1.0
    amplitude: Tempo = 1.0

    @field_validator("gesture")
    @classmethod
    def _known_gesture(cls, v: str) -> str:
        if v not in GESTURES:
            raise ValueError(f"unknown gesture {v!r}; known: {', '.join(sorted(GESTURES))}")
        return v


class Harvest(_Action):
    harvest: Literal["standing", "semi_squat", "crouch"]
    side: Literal["left", "right"] = "left"
    duration: StepTime = Field(10.0, alias="for")
    drift: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.0  # walking along the row [m/s]
    tempo: Tempo = 0.8


class TransitionSpec(Strict):
    duration: Annotated[Finite, Field(gt=0.1, le=3.0)] = 0.8


class Transition(_Action):
    transition: TransitionSpec = TransitionSpec()


class LoadSpec(Strict):
    duration: StepTime = Field(5.0, alias="for")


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
    id: Name
    height: Annotated[Finite, Field(ge=1.3, le=2.1)] = 1.7  # [m]
    build: Annotated[Finite, Field(ge=0.8, le=1.3)] = 1.0
    pose: Pose
    script: list[Action] = []


# --------------------------------------------------------------------------- perception etc.


class Perception(Strict):
    pixel_sigma: Annotated[Finite, Field(ge=0.0, le=50.0)] = 1.5  # keypoint noise [px]
    depth_sigma: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.005  # depth noise at 1 m [m]; grows with distance²
    joint_dropout: Annotated[Finite, Field(ge=0.0, le=0.9)] = 0.02  # per joint and frame
    detection_min_joints: Annotated[Int, Field(ge=1, le=17)] = 5
    following_point: Literal["hips", "hips_knees"] = "hips"  # seed 000 Eq 14 | seed 001
    # seed 001: STS-GCN lower-limb prediction fused with observations (Eq 1-2) in the tracker
    leg_prediction: Bool = True  # measured better than Kalman-only: `agribot eval tracking`
    leg_weights: Annotated[str, Field(min_length=1)] | None = None  # weights file; default models/weights/tracking.pt
    stall_rate: Fraction = 0.0  # chance per tick that the camera stalls
    stall_duration: Annotated[Finite, Field(ge=0.0, le=10.0)] = 0.5  # [s] how long a stall lasts


class RecogniserChoice(Strict):
    """Which family backs a recogniser, and the oracle's imperfections."""

    family: Literal["scripted", "oracle", "neural"] = "oracle"
    delay: Annotated[Finite, Field(ge=0.0, le=10.0)] = 0.5  # oracle: ground truth seen this late [s]
    confidence: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.95
    flicker: Fraction = 0.0  # oracle: chance per tick of a wrong label
    confusion: dict[str, dict[str, Fraction]] = {}
    weights: Annotated[str, Field(min_length=1)] | None = None  # neural: weights file; default: the shipped model


def _choice(v: Any) -> Any:
    return {"family": v} if isinstance(v, str) else v


class Recognisers(Strict):
    gesture: RecogniserChoice = RecogniserChoice(family="neural")  # the shipped LSTM (seed 002)
    activity: RecogniserChoice = RecogniserChoice(family="neural")  # the shipped ST-GCN (seed 000)

    @field_validator("gesture", "activity", mode="before")
    @classmethod
    def _shorthand(cls, v: Any) -> Any:
        return _choice(v)


Hold = Annotated[Finite, Field(ge=0.0, le=10.0)]  # [s]


class CommandGate(Strict):
    """A command fires when its gesture is held this long at this confidence."""

    hold: Hold = 0.3  # [s]
    emergency_hold: Hold = 0.1  # [s]: emergency stop uses the shortest window
    min_confidence: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.7
    rearm: Hold = 0.5  # [s] of another label before the same gesture fires again


class Authority(Strict):
    """Who the robot obeys (README "Who the robot obeys").

    The emergency stop is obeyed from anyone in view, in every mode; every other command only
    from the locked worker. When she is lost while the robot is away on her errand (navigate,
    return) it keeps her goal and accepts no new lock while it moves; another person may lock
    only once the robot has stopped, if ``takeover`` allows it, ``takeover_after`` seconds after
    the worker was lost. While nobody was locked before, anyone may lock at once.
    """

    takeover: Bool = True  # another person may lock once the robot has stopped without its worker
    takeover_after: Annotated[Finite, Field(ge=0.0, le=3600.0)] = 0.0  # [s] after the worker was lost
    identity_check: Bool = True  # obey the locked track only while it still looks like who locked
    identity_tolerance: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.06  # clothing chromaticity distance
    reacquire_within: Annotated[Finite, Field(ge=0.0, le=600.0)] = 10.0  # [s] a lost worker keeps her lock this
    #   long while the robot holds and looks for her (re-identified on a new track: the lock follows her)


class Safety(Strict):
    """The safety envelope (README "Safety envelope").

    Seed 002 keeps 0.5 m from people; seed 000's loading stand-off leaves 0.4 m between the
    robot's front and the worker. Both hold: ``min_gap`` applies to everyone, except the
    locked worker while near-following (transition/loading), who may be approached to
    ``loading_gap``. Nothing ever closes a gap below ``hard_gap``. The lower bounds keep the
    envelope switched on: no value turns a gap or a speed cap off.
    """

    min_gap: Annotated[Finite, Field(ge=0.3, le=3.0)] = 0.5  # [m] robot front to a person's following point
    loading_gap: Annotated[Finite, Field(ge=0.25, le=3.0)] = 0.4  # [m]
    hard_gap: Annotated[Finite, Field(ge=0.2, le=3.0)] = 0.3  # [m]
    perception_margin: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.1  # [m] braking room for tracking error
    near_radius: Annotated[Finite, Field(ge=0.5, le=5.0)] = 1.5  # "near people" [m] from the robot front
    near_speed: Annotated[Finite, Field(gt=0.0, le=0.5)] = 0.2  # seed 002 speed cap near people [m/s]
    follow_near_speed: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.5  # cap near the locked worker (seed 000 Fig. 8)
    obstacle_margin: Annotated[Finite, Field(ge=0.0, le=3.0)] = 0.3  # "near obstacles" [m]
    stale_after: Annotated[Finite, Field(gt=0.0, le=2.0)] = 0.3  # perception older than this stops the robot [s]
    estop_clearance: Annotated[Finite, Field(gt=0.0, le=5.0)] = 1.5  # e-stop retreat restores this distance [m]
    retreat_speed: Annotated[Finite, Field(gt=0.0, le=0.5)] = 0.2  # [m/s]

    @model_validator(mode="after")
    def _ordered(self) -> Safety:
        if not self.hard_gap <= self.loading_gap <= self.min_gap:
            raise ValueError("safety gaps must satisfy hard_gap <= loading_gap <= min_gap")
        return self


class Following(Strict):
    """Seed 000 Eq 15-17 constants."""

    far_offset: Annotated[Finite, Field(gt=0.0, le=10.0)] = 1.4  # d_goal = far_offset + L/2 (harvest, walk, stand)
    near_offset: Annotated[Finite, Field(gt=0.0, le=5.0)] = 0.4  # d_goal = near_offset + L/2 (transition, loading)
    kp: Annotated[Finite, Field(ge=0.0, le=5.0)] = 0.8  # [1/s]
    ki: Annotated[Finite, Field(ge=0.0, le=1.0)] = 1e-5  # [1/s²]
    kd: Annotated[Finite, Field(ge=0.0, le=2.0)] = 0.1  # [-]
    lost_after: Annotated[Finite, Field(gt=0.0, le=5.0)] = 1.0  # coast the Kalman target at most this long [s]
    feedforward: Bool = True  # add the target's Kalman radial speed to Eq 16's output
    distance_deadband: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.03  # [m] |eta| below this is not corrected
    approach_decel: Annotated[Finite, Field(ge=0.0, le=2.0)] = 0.3  # [m/s²] Eq 16's speed is never below the
    #   profile sqrt(2 a (eta - band)) that brakes at this rate onto the goal; 0: Eq 16 alone
    # Closed-loop rules (README "Following in the loop"):
    reverse_margin: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.1  # reverse only when she is this much inside the
    #   near stand-off (she stepped towards the robot); never back away from a worker loading or harvesting
    near_hold_radius: Annotated[Finite, Field(ge=0.0, le=3.0)] = 0.8  # [m] the near goal is held while she stays
    #   within this of the near stand-off ...
    near_release_after: Annotated[Finite, Field(ge=0.0, le=10.0)] = 1.0  # [s] ... until a harvest/walking label
    #   holds this long (she turned back) or she walks away
    near_after_harvest: Annotated[Finite, Field(ge=0.0, le=600.0)] = 15.0  # [s] a transition/loading label brings
    #   the robot near only within this of a harvest label (seed 000: harvest -> transition -> load); 0: always


class Smoothing(Strict):
    """Velocity smoother between the controllers and the safety governor (as Nav2's
    velocity_smoother): acceleration, deceleration and jerk limits and a deadband. The
    governor after it keeps the last word; its state follows the governed command."""

    enabled: Bool = True
    max_decel: Annotated[Finite, Field(gt=0.0, le=10.0)] | None = None  # [m/s²]; default: robot.max_accel
    max_jerk: Annotated[Finite, Field(gt=0.0, le=100.0)] = 4.0  # [m/s³]
    max_yaw_jerk: Annotated[Finite, Field(gt=0.0, le=200.0)] = 20.0  # [rad/s³]
    deadband: Annotated[Finite, Field(ge=0.0, le=0.2)] = 0.04  # [m/s] smaller speed commands are zero
    hold_band: Annotated[Finite, Field(ge=0.0, le=0.2)] = 0.03  # [m/s] a steady speed is kept within this


class Navigation(Strict):
    site: Name | None = None  # target site for "navigate"; default: the only/first site
    cruise_speed: Annotated[Finite, Field(gt=0.0, le=3.0)] = 0.8  # [m/s]
    approach_radius: Annotated[Finite, Field(gt=0.0, le=50.0)] = 3.0  # slow final approach inside this distance [m]
    approach_speed: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.3  # [m/s]
    arrival_tolerance: Annotated[Finite, Field(gt=0.0, le=10.0)] = 0.3  # [m]
    lookahead: Annotated[Finite, Field(gt=0.0, le=20.0)] = 1.5  # pure-pursuit lookahead [m]
    gnss: Literal["rtk", "standard"] = "rtk"  # receiver preset (agribot.navigation.gnss.GNSS_PRESETS)
    gnss_sigma: Annotated[Finite, Field(ge=0.0, le=20.0)] | None = None  # override the preset's fix noise per axis [m]
    gnss_dropout_rate: Annotated[Finite, Field(ge=0.0, le=10.0)] = 0.0  # GNSS outages begun per second [1/s]
    gnss_outage: Annotated[Finite, Field(gt=0.0, le=600.0)] = 3.0  # mean outage length [s] (exponential)
    keep_out_sigmas: Annotated[Finite, Field(ge=0.0, le=10.0)] = 2.0  # plan this many σ of the bias wider [m/m]
    odometry_sigma: Fraction = 0.02  # relative wheel-speed noise
    grid_resolution: Annotated[Finite, Field(gt=0.02, le=1.0)] = 0.2  # planning grid cell [m]
    clearance_weight: Annotated[Finite, Field(ge=0.0, le=100.0)] = 2.0  # cost added at the keep-out (x free cost)
    clearance_decay: Annotated[Finite, Field(gt=0.0, le=20.0)] = 0.4  # ... decaying over this distance [m]
    blocked_timeout: Annotated[Finite, Field(gt=0.0, le=MAX_STEP)] = 15.0  # no progress this long [s] -> unreachable
    replan_period: Annotated[Finite, Field(gt=0.0, le=600.0)] = 1.0  # at most one replan per this many s while blocked
    give_way: Annotated[Finite, Field(ge=0.0, le=600.0)] = 2.0  # wait this long [s] for a person on the path


class Source(Strict):
    """A recording or camera to run the stack on instead of the simulator (``agribot run``;
    README "Running on a recording"). ``duration`` then caps the recording time used."""

    path: Annotated[str, Field(min_length=1, max_length=4096)]  # video, camera:N, realsense, .bag/.db3, bag folder
    pose: str = "mediapipe"  # pose backend (agribot.pose)
    pose_model: str | None = None  # model file for backends that need one (yolo-onnx)
    color_topic: str | None = None  # ROS 2 bags: default /camera/color/image_raw
    depth_topic: str | None = None  # default /camera/aligned_depth_to_color/image_raw
    camera_info_topic: str | None = None  # default /camera/color/camera_info
    body_height: Annotated[Finite, Field(ge=1.0, le=2.2)] = 1.7  # [m] assumed for distance without depth


# --------------------------------------------------------------------------- expectations


class ExpectMode(Strict):
    mode: ModeName
    at: Time


class ExpectLocked(Strict):
    locked: str | None  # worker id, or null for "nobody"
    at: Time


class ExpectReached(Strict):
    reached: str  # a site name, or "nav_start"
    within: Annotated[Finite, Field(gt=0.0, le=MAX_DURATION)]  # [s] of mission time


class ExpectMinGap(Strict):
    min_gap: Annotated[Finite, Field(gt=0.0, le=10.0)]  # [m] robot front to every person, over the whole run


class ExpectIgnored(Strict):
    ignored_commands_from_others: Bool


class ExpectFollowError(Strict):
    follow_distance_rms: Annotated[Finite, Field(gt=0.0, le=10.0)]  # [m] per activity, after settling
    settle: Annotated[Finite, Field(ge=0.0, le=MAX_STEP)] = 3.0  # [s] after each change of distance goal


class ExpectNoCollision(Strict):
    no_collision: Bool


class ExpectIdentitySwitches(Strict):
    identity_switches: Annotated[Int, Field(ge=0, le=1_000_000)]  # at most this many track identity switches


class ExpectFollowedOnly(Strict):
    followed_only: str  # worker id: while following, the locked track only ever saw this worker


class ExpectNearGoalLoading(Strict):
    near_goal_loading: Fraction  # at least this share of true-loading ticks with the near goal


class ExpectNoAwayFromStill(Strict):
    no_reversing_from_still: Bool  # never reverses from a still, loading or harvesting worker


class ExpectLockKept(Strict):
    lock_kept: Bool  # the lock is never lost while the worker is within the camera's range


EXPECT_KEYS = ("mode", "locked", "reached", "min_gap", "ignored_commands_from_others",
               "follow_distance_rms", "no_collision", "identity_switches", "followed_only",
               "near_goal_loading", "no_reversing_from_still", "lock_kept")  # fmt: skip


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
    | Annotated[ExpectFollowedOnly, Tag("followed_only")]
    | Annotated[ExpectNearGoalLoading, Tag("near_goal_loading")]
    | Annotated[ExpectNoAwayFromStill, Tag("no_reversing_from_still")]
    | Annotated[ExpectLockKept, Tag("lock_kept")],
    Discriminator(
        _expect_kind,
        custom_error_type="expectation",
        custom_error_message=f"each expectation needs exactly one of: {', '.join(EXPECT_KEYS)}",
    ),
]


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

    def target_site(self) -> str | None:
        """The site "navigate" drives to."""
        if self.navigation.site is not None:
            return self.navigation.site
        return next(iter(self.world.sites), None)


Robot.model_rebuild()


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


def parse_mission(text: str | bytes, source: str = "<mission>") -> Mission:
    """Parse and validate mission YAML ``text`` (or the file's bytes); raise :class:`MissionError`
    on any problem, one ``source:line: field: why`` line per problem."""
    text = _decode(text, source) if isinstance(text, bytes) else text
    _check_text(text, source)
    data, root = _load_yaml(text, source)
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping of keys, got {type(data).__name__}")
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        raise MissionError("invalid mission\n  " + "\n  ".join(_problem_lines(exc, root, source))) from None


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


def load_mission(path: str | Path) -> Mission:
    """Load a mission file; raise :class:`MissionError` naming file, line and field."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise MissionError(f"{path}: cannot read mission file: {exc.strerror}") from None
    return parse_mission(data, str(path))
