"""What a live robot needs beyond the mission: topics, namespace, stale limits, command type, camera mounting.

The ``live:`` section of a mission/robot YAML (every key optional; ROS defaults shown):

```yaml
live:
  namespace: /                                   # ROS namespace for relative topic names
  bridge_namespace: /                            # zenoh-bridge-ros2dds' -n/--namespace: prefixes every key
  topics:
    color: /camera/color/image_raw               # sensor_msgs/Image (bgr8, rgb8, ...)
    depth: /camera/aligned_depth_to_color/image_raw   # 16UC1 [mm] or 32FC1 [m], aligned to colour; null: none
    camera_info: /camera/color/camera_info       # sensor_msgs/CameraInfo
    odom: /odom                                  # nav_msgs/Odometry
    gnss: /fix                                   # sensor_msgs/NavSatFix; null: none
    cmd_vel: /cmd_vel                            # geometry_msgs/Twist (or TwistStamped)
    estop_reset: /agribot/estop_reset            # std_msgs/Bool (true) or std_msgs/Empty: the operator's reset
    state: /agribot/state                        # std_msgs/String, JSON
    diagnostics: /diagnostics                    # diagnostic_msgs/DiagnosticArray
  cmd_type: twist                                # twist | twist_stamped
  cmd_frame_id: base_link                        # TwistStamped header.frame_id
  reset_type: bool                               # bool | empty
  stale: {camera: 0.5, odom: 0.5, gnss: 2.0}     # [s] older than this: the robot is stopped (gnss: only reported)
  tick_overrun: 0.5                              # [s] a tick or a pose frame still running this long: stopped
  watchdog_period: 0.02                          # [s] how often the watchdog looks
  depth_tolerance: 0.02                          # [s] colour/depth stamps paired within this
  localisation: odometry                         # odometry | odometry_gnss (the stack's Kalman filter fuses /fix)
  odom_heading_deg: 0.0                          # odometry_gnss: the odom frame's x axis, degrees CCW from east
  camera: {height: 1.7, pitch_deg: 20, offset: [0.0, 0.0]}   # mounting; offset x forward, y left [m] (0 for now)
  latch_file: null                               # where the e-stop latch survives a restart (default: OUT/estop.latch)
```

Units: metres, seconds, degrees where the key says ``_deg``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

_TOPIC = re.compile(r"^~?/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")

Seconds = Annotated[float, Field(gt=0.0, le=60.0, allow_inf_nan=False)]


class LiveConfigError(ValueError):
    """A ``live:`` section or robot YAML that cannot be used; the message names the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _topic(v: str | None) -> str | None:
    if v is None:
        return None
    if not isinstance(v, str) or not _TOPIC.match(v):
        raise ValueError(f"{v!r} is not a ROS 2 topic name (letters, digits, _, separated by /)")
    return v


class Topics(_Strict):
    """ROS 2 topic names; relative names are resolved in ``LiveConfig.namespace``."""

    color: str = "/camera/color/image_raw"
    depth: str | None = "/camera/aligned_depth_to_color/image_raw"
    camera_info: str | None = "/camera/color/camera_info"
    odom: str = "/odom"
    gnss: str | None = "/fix"
    cmd_vel: str = "/cmd_vel"
    estop_reset: str = "/agribot/estop_reset"
    state: str = "/agribot/state"
    diagnostics: str = "/diagnostics"

    @field_validator("*")
    @classmethod
    def _valid(cls, v: str | None) -> str | None:
        return _topic(v)


class StaleLimits(_Strict):
    """Ages [s] beyond which a stream counts as stale. Camera or odometry stale: zero velocity."""

    camera: Seconds = 0.5
    odom: Seconds = 0.5
    gnss: Seconds = 2.0  # reported in the state and diagnostics; the stack does not navigate on it


class Mounting(_Strict):
    """Where the camera sits on the robot: ``height`` [m] above ground, ``pitch_deg`` down,
    ``offset`` (x forward, y left) [m] from the robot's centre (base_link)."""

    height: Annotated[float, Field(ge=0.2, le=3.0, allow_inf_nan=False)] = 1.7
    pitch_deg: Annotated[float, Field(ge=-10.0, le=80.0, allow_inf_nan=False)] = 20.0
    offset: tuple[Annotated[float, Field(ge=-3.0, le=3.0, allow_inf_nan=False)],
                  Annotated[float, Field(ge=-3.0, le=3.0, allow_inf_nan=False)]] = (0.0, 0.0)  # fmt: skip


class LiveConfig(_Strict):
    """The live runner's configuration (see the module docstring for the YAML)."""

    namespace: str = "/"
    bridge_namespace: str = "/"
    topics: Topics = Topics()
    cmd_type: Literal["twist", "twist_stamped"] = "twist"
    cmd_frame_id: str = "base_link"
    reset_type: Literal["bool", "empty"] = "bool"
    stale: StaleLimits = StaleLimits()
    tick_overrun: Seconds = 0.5
    watchdog_period: Annotated[float, Field(ge=0.005, le=0.1, allow_inf_nan=False)] = 0.02
    depth_tolerance: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)] = 0.02
    localisation: Literal["odometry", "odometry_gnss"] = "odometry"
    odom_heading_deg: Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)] = 0.0
    camera: Mounting = Mounting()
    latch_file: str | None = None

    @field_validator("namespace", "bridge_namespace")
    @classmethod
    def _namespace(cls, v: str) -> str:
        if v != "/" and (_topic(v) is None or not v.startswith("/")):
            raise ValueError(f"namespace {v!r} must be '/' or an absolute name like /bot1")
        return v.rstrip("/") or "/"

    def resolve(self, topic: str) -> str:
        """The absolute ROS name of ``topic``: absolute names are kept, relative ones (and ``~/``)
        go under ``namespace`` (ROS 2 name resolution, without remapping)."""
        if topic.startswith("/"):
            return topic
        rel = topic[2:] if topic.startswith("~/") else topic
        return ("" if self.namespace == "/" else self.namespace) + "/" + rel

    @property
    def stop_limit(self) -> float:
        """The tightest stale limit that stops the robot [s]."""
        return min(self.stale.camera, self.stale.odom)


def _problems(exc: ValidationError, where: str) -> str:
    lines = []
    for e in exc.errors():
        path = ".".join(str(p) for p in e["loc"]) or "live"
        lines.append(f"{where}: live.{path}: {e['msg']}")
    return "\n".join(lines)


def parse_live(data: Any, where: str = "<live>") -> LiveConfig:
    """A ``live:`` mapping (None: all defaults) -> :class:`LiveConfig`; raise :class:`LiveConfigError`."""
    if data is None:
        return LiveConfig()
    if not isinstance(data, dict):
        raise LiveConfigError(f"{where}: live: must be a mapping, got {type(data).__name__}")
    try:
        cfg = LiveConfig.model_validate(data)
    except ValidationError as exc:
        raise LiveConfigError(_problems(exc, where)) from None
    if not math.isfinite(cfg.stop_limit):
        raise LiveConfigError(f"{where}: live.stale: limits must be finite")
    return cfg


def split_robot_yaml(path: str | Path) -> tuple[dict[str, Any], LiveConfig]:
    """Read a mission/robot YAML: (the mission mapping without ``live:``, its :class:`LiveConfig`)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise LiveConfigError(f"{p}: cannot read: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise LiveConfigError(f"{p}: a robot file must be a mapping of keys")
    live = parse_live(data.pop("live", None), str(p))
    return data, live
