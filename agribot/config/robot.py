"""The robot/stack configuration sections of a mission: map, robot and camera, perception,
recognisers, the command gate, authority, safety, following, smoothing, navigation, a recording.

This is all a recording or a live robot needs (:class:`agribot.stack.StackConfig` gathers it);
the scenario (:mod:`agribot.config.scenario`) and the expectations
(:mod:`agribot.config.expectations`) are the simulator's. Units: metres, seconds, radians unless
a key says ``_deg``; coordinates are the local east-north frame anchored at ``world.origin``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    field_validator,
    model_validator,
)

from agribot.config.schema import (
    MAX_IMAGE_SIDE,
    MAX_STEP,
    MAX_WORLD,
    Bool,
    Finite,
    Fraction,
    Int,
    Name,
    Pos,
    Pose,
    Strict,
    Time,
    _problems,
)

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
        from agribot.core.geodesy import LocalFrame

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
    # the depth sensor's noise k [1/m], σ(z) = k z², assumed conservatively (twice the simulator's
    # default perception.depth_sigma): keypoint depths are fused with the body's by it
    # (agribot.perception.depth); 0 trusts each keypoint's own depth
    depth_noise: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.01

    @model_validator(mode="after")
    def _principal_point_inside(self) -> Camera:
        w, h = self.size
        if not (0 < self.cx < w and 0 < self.cy < h):
            raise ValueError(f"principal point ({self.cx}, {self.cy}) lies outside the {w}x{h} image")
        if self.min_range >= self.max_range:
            raise _problems([("min_range", f"min_range {self.min_range} m must be below max_range {self.max_range} m")])
        return self


class OperatorEvent(Strict):
    """Something a person does at the robot itself, e.g. the deliberate e-stop reset."""

    at: Time
    reset_estop: Bool = True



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
    proximity_range: Annotated[Finite, Field(ge=0.0, le=20.0)] = 4.0  # [m] 360° leg ring; 0: none (README: its reach)
    operator: list[OperatorEvent] = []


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
    back_off_after_loading: Bool = True  # once she is surely picking again beside it, back off slowly to Eq 15's
    #   far goal; off: the robot waits where it is and the far distance opens only as she works on along the row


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
    input_tau: Annotated[Finite, Field(ge=0.0, le=2.0)] = 0.3  # [s] low-pass of small changes in the wanted speed
    jump_band: Annotated[Finite, Field(gt=0.0, le=2.0)] = 0.15  # [m/s] a change this large passes unfiltered
    reverse_dwell: Annotated[Finite, Field(ge=0.0, le=5.0)] = 1.0  # [s] after easing off, a small speed-up waits
    #   this long (and after speeding up, a small easing): no surge-and-ease round a noisy wanted speed
    ceiling_lookahead: Annotated[Finite, Field(ge=0.0, le=2.0)] = 0.3  # [s] a falling governor ceiling is cut
    #   to where it will be this much later: the ramp starts braking in time instead of being cut past its limit
    ceiling_tau: Annotated[Finite, Field(ge=0.0, le=2.0)] = 0.2  # [s] low-pass of the ceiling's falling rate
    plan_decel_share: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.9  # the governor's braking profiles as
    #   ceilings at this share of their deceleration: a plan with margin, enforced at the full limit
    plan_gap_margin: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.05  # [m] the near-people cap's profile as a
    #   ceiling for each person this much nearer: a tick's jump of a perceived gap (several cm at 3 m) on the
    #   profile's steep end by the near radius then finds the robot below the governor's own cap. It slows
    #   the robot beside people: tune seeds 0-119 of the e-stop family, governor cuts past the limit 19 / 8 /
    #   5 with 0 / 0.05 / 0.1 m; missions/gps_navigate.yaml arrives 44.9 / 45.9 / 47.7 s. 0.05 since eval seeds
    #   117000-117209: the governor's near-people cap cut 8 steps past the limit with 0, none with 0.05
    plan_dock_noise: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.04  # [m] the braking envelope's ceiling
    #   at most one tick of braking (max_accel·tick) above its value for the person this much nearer: a
    #   perceived gap jumping that much at the loading stand-off stops a creep, not a drive (0: no shift)
    plan_target_loss: Bool = True  # while the followed worker's point is carried by prediction, a ceiling
    #   falling at the deceleration limit to a standstill by when the tracker would declare her lost (the
    #   governor then stops the robot within one tick: lost_target_moving), so that stop is not a step

    def decel_limit(self, max_accel: float) -> float:
        """The deceleration limit [m/s²]: ``max_decel``, or the robot's ``max_accel`` when unset."""
        return self.max_decel if self.max_decel is not None else max_accel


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

