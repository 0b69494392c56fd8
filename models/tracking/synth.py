"""Synthetic walking for the lower-limb predictor: speed changes, stops and turns, as the robot sees it.

A :class:`Walk` is one recording at 10 Hz: a simulated worker (``agribot/sim/worker.py``
WorkerActor playing a random script of ``walk_to`` / ``stand`` / ``turn`` steps, body and gait
of ``agribot/core/body.py`` / ``agribot/sim/locomotion.py``) followed by a virtual robot that trails them at
a few metres (or stands still), seen through the simulated RGB-D camera and pose estimator
(``agribot/sim/camera.py`` RGBDCamera). The camera's raw detections are kept, so that
:func:`perceive` can hide chosen joints afterwards exactly as a leaf in front of them would
(low confidence, a noisier pixel and the depth of the leaf) and deproject them.

Kinds: ``"furrow"`` walks along a furrow with speed changes and short stops (seed 001
§IV-B's walking); ``"turns"`` walks a zig-zag of sharp direction changes, about-turns and
turns on the spot (seed 001 Fig. 10, where the seed's model failed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot import mission as ms
from agribot.core.skeleton import LOWER_LIMB_JOINTS, NUM_JOINTS
from agribot.mission import Camera, Perception
from agribot.perception.geometry import keypoints_to_robot
from agribot.sim.camera import OCCLUDED_CONF, OCCLUDED_PIXEL_SIGMA, RGBDCamera
from agribot.sim.worker import WorkerActor

TICK = 0.1  # [s]
LIMBS = np.asarray(LOWER_LIMB_JOINTS)
KINDS = ("furrow", "turns")


@dataclass(frozen=True)
class Walk:
    """One recording, one row per tick.

    ``truth`` (T, 6, 3) world lower-limb joints [m]; ``robot`` (T, 3) robot pose x, y [m],
    heading [rad]; ``keypoints`` (T, 17, 3) and ``depth`` (T, 17) the camera's raw detection
    (NaN rows where the person was not detected); ``kind`` the script family.
    """

    truth: np.ndarray
    robot: np.ndarray
    keypoints: np.ndarray
    depth: np.ndarray
    kind: str
    camera: Camera

    def __len__(self) -> int:
        return len(self.truth)

    def in_image(self) -> np.ndarray:
        """(T,) bool: both hips and both knees fall inside the image (whatever hides them)."""
        return (np.nan_to_num(self.keypoints[:, [11, 12, 13, 14], 2]) > 0).all(axis=1)


def random_script(kind: str, rng: np.random.Generator,
                  duration: float) -> tuple[tuple[float, float, float], list[dict]]:  # fmt: skip
    """A start pose and a script of walks, stops and turns lasting about ``duration`` [s]."""
    x, y, h = 0.0, 0.0, float(rng.uniform(-math.pi, math.pi)) if kind == "turns" else 0.0
    steps: list[dict] = []
    t = 0.0
    while t < duration:
        if kind == "furrow":
            speed = float(rng.uniform(0.3, 1.3))
            length = float(rng.uniform(1.5, 6.0))
            x, y = x + length * math.cos(h), y + length * math.sin(h) + float(rng.normal(0, 0.05))
        else:
            speed = float(rng.uniform(0.4, 1.2))
            h += float(rng.choice([-1, 1]) * rng.uniform(math.radians(30), math.radians(180)))
            length = float(rng.uniform(1.0, 4.0))
            x, y = x + length * math.cos(h), y + length * math.sin(h)
        steps.append({"walk_to": [x, y], "speed": speed})
        t += length / speed + 0.5
        r = rng.random()
        if r < 0.25:
            dur = float(rng.uniform(0.5, 3.0))
            steps.append({"stand": dur})
            t += dur
        elif kind == "turns" and r < 0.4:
            steps.append({"turn": float(rng.uniform(-180, 180)), "duration": float(rng.uniform(0.5, 1.5))})
            t += 1.0
    return (0.0, 0.0, h if kind == "furrow" else float(math.atan2(steps[0]["walk_to"][1],
                                                                   steps[0]["walk_to"][0]))), steps


def _camera(rng: np.random.Generator) -> Camera:
    return Camera(height=float(rng.uniform(1.5, 1.9)), pitch_deg=float(rng.uniform(15, 25)))


def simulate_walk(kind: str, rng: np.random.Generator, duration: float = 60.0,
                  camera: Camera | None = None, static_robot: bool | None = None,
                  follow: float | None = None) -> Walk:  # fmt: skip
    """Simulate one recording of ``kind`` (see module doc) for ``duration`` [s] at 10 Hz.

    The robot trails the worker at ``follow`` [m] (default: random 1.6-3.0 m) or, with
    ``static_robot``, stands where it started.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown walk kind {kind!r}; known: {KINDS}")
    camera = camera or _camera(rng)
    perception = Perception(joint_dropout=float(rng.uniform(0.0, 0.04)))
    pose, script = random_script(kind, rng, duration)
    spec = ms.Worker.model_validate({"id": "w", "height": float(rng.uniform(1.5, 1.95)),
                                     "build": float(rng.uniform(0.9, 1.15)), "pose": pose,
                                     "script": script})  # fmt: skip
    follow = float(rng.uniform(1.6, 3.0)) if follow is None else follow  # [m] robot centre -> worker
    static = bool(rng.random() < 0.1) if static_robot is None else static_robot
    rx = pose[0] - follow * math.cos(pose[2])
    ry = pose[1] - follow * math.sin(pose[2])
    robot_xy = [rx, ry]
    actor = WorkerActor(spec, np.random.default_rng(rng.integers(1 << 31)), lambda: (robot_xy[0], robot_xy[1]))
    cam = RGBDCamera(camera, perception)
    n = round(duration / TICK)
    truth = np.empty((n, 6, 3))
    robot = np.empty((n, 3))
    kps = np.full((n, NUM_JOINTS, 3), np.nan)
    depth = np.full((n, NUM_JOINTS), np.nan)
    heading = pose[2]
    for k in range(n):
        wt = actor.step(k * TICK)
        joints = wt.joints
        truth[k] = joints[LIMBS]
        pelvis = 0.5 * (joints[11, :2] + joints[12, :2])
        vec = pelvis - np.array(robot_xy)
        dist = float(np.hypot(*vec))
        if not static and dist > 0.3:  # keep ``follow`` m, forwards or backwards, at most 1.5 m/s
            step = float(np.clip(dist - follow, -1.5 * TICK, 1.5 * TICK))
            robot_xy[0] += step * vec[0] / dist
            robot_xy[1] += step * vec[1] / dist
        if dist > 0.3:  # face the worker, turning at most 2.5 rad/s
            target = math.atan2(vec[1], vec[0])
            dh = math.atan2(math.sin(target - heading), math.cos(target - heading))
            heading += float(np.clip(dh, -2.5 * TICK, 2.5 * TICK))
        robot[k] = (robot_xy[0], robot_xy[1], heading)
        dets = cam.observe([joints], (robot_xy[0], robot_xy[1], heading), rng)
        if dets:
            kps[k], depth[k] = dets[0].keypoints, dets[0].depth
    return Walk(truth, robot, kps, depth, kind, camera)


def perceive(walk: Walk, hidden: np.ndarray | None, rng: np.random.Generator,
             perception: Perception | None = None) -> np.ndarray:  # fmt: skip
    """Robot-frame skeletons (T, 17, 4) of ``walk`` with the lower-limb joints in ``hidden``
    (T, 6) bool hidden as foliage in front of them would hide them (``agribot/sim/camera.py``:
    confidence uniform in OCCLUDED_CONF, pixel noise OCCLUDED_PIXEL_SIGMA, the leaf's depth).

    A frame whose detection no longer has enough confident joints is not detected at all
    (every joint NaN, confidence 0).
    """
    perception = perception or Perception()
    out = np.full((len(walk), NUM_JOINTS, 4), np.nan)
    out[..., 3] = 0.0
    for k in range(len(walk)):
        kp, d = walk.keypoints[k].copy(), walk.depth[k].copy()
        if not np.isfinite(kp[:, 2]).any() or not (kp[:, 2] > 0).any():
            continue
        if hidden is not None and hidden[k].any():
            j = LIMBS[hidden[k]]
            present = kp[j, 2] > 0
            j = j[present]
            kp[j, 2] = rng.uniform(*OCCLUDED_CONF, len(j))
            kp[j, :2] += rng.normal(0.0, OCCLUDED_PIXEL_SIGMA, (len(j), 2))
            d[j] = d[j] * rng.uniform(0.55, 0.95, len(j))
        if int((kp[:, 2] >= 0.5).sum()) < perception.detection_min_joints:
            continue
        out[k] = keypoints_to_robot(kp, d, walk.camera)
    return out


def truth_in_robot_frame(walk: Walk) -> np.ndarray:
    """True lower-limb joints (T, 6, 3) in the robot frame of each tick [m]."""
    c, s = np.cos(walk.robot[:, 2]), np.sin(walk.robot[:, 2])
    dx = walk.truth[..., 0] - walk.robot[:, None, 0]
    dy = walk.truth[..., 1] - walk.robot[:, None, 1]
    out = walk.truth.copy()
    out[..., 0] = c[:, None] * dx + s[:, None] * dy
    out[..., 1] = -s[:, None] * dx + c[:, None] * dy
    return out


def robot_to_world_frames(frames: np.ndarray, robot: np.ndarray) -> np.ndarray:
    """Robot-frame points (T, J, C>=3) -> world frame, per tick pose ``robot`` (T, 3)."""
    c, s = np.cos(robot[:, 2])[:, None], np.sin(robot[:, 2])[:, None]
    out = frames.copy()
    out[..., 0] = robot[:, None, 0] + c * frames[..., 0] - s * frames[..., 1]
    out[..., 1] = robot[:, None, 1] + s * frames[..., 0] + c * frames[..., 1]
    return out


def random_bursts(n: int, rng: np.random.Generator, rate: float = 0.04,
                  max_len: int = 8) -> np.ndarray:  # fmt: skip
    """Occlusion mask (n, 6) bool: bursts starting with probability ``rate`` per tick, up to
    ``max_len`` ticks long, each hiding a random subset of the lower limbs (or all of them)."""
    mask = np.zeros((n, 6), dtype=bool)
    k = 0
    while k < n:
        if rng.random() < rate:
            length = int(rng.integers(1, max_len + 1))
            joints = np.ones(6, dtype=bool) if rng.random() < 0.3 else rng.random(6) < 0.5
            mask[k:k + length] |= joints
            k += length
        k += 1
    return mask
