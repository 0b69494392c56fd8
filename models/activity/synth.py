"""Synthetic labelled worker sequences for the activity recogniser (seed 000 §III-A classes).

Each sequence is one continuous recording, sampled at the runtime's 10 Hz, of a scripted
worker played by the simulator's own :class:`~agribot.sim.worker.WorkerActor` (the postures
of ``agribot/sim/activities.py`` and ``agribot/sim/locomotion.py``) with a following robot,
seen through the simulated RGB-D camera and pose estimator
(:func:`agribot.sim.camera.view_through_camera`): pixel and depth noise, dropouts, joints
out of frame and joints hidden by the crop rows on both sides of the furrow.

Scripts cycle harvest -> transition -> load -> harvest (the worker turns back to the crop
at the start of the next harvest), with walks along the row and idle standing in between,
so every transition onset can be timed (recognition delay, seed 000 Table I).
Subjects vary in height, build, tempo (picking and transition speed) and in the robot's
viewpoint; each has an integer id, so cross-subject splits are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot import mission as ms
from agribot.core.vocabulary import ACTIVITY_CLASSES, HARVEST_POSTURES, NEAR_ACTIVITIES
from agribot.core.world import Box, Occluders
from agribot.sim.camera import view_through_camera
from agribot.sim.worker import WorkerActor

#: The recogniser's classes: seed 000's five plus the simulator's "standing" and "walking".
CLASSES: tuple[str, ...] = ACTIVITY_CLASSES  # the vocabulary owns the class list
CLASS_INDEX: dict[str, int] = {c: i for i, c in enumerate(CLASSES)}
RATE_HZ = 10.0  # the runtime's recogniser rate
FAR_GOAL = 1.4 + 0.6  # seed 000 Eq 15, camera to worker [m]
NEAR_GOAL = 0.4 + 0.6
ROBOT_SPEED = 0.5  # [m/s] the robot's approach / retreat speed while following


@dataclass(frozen=True)
class Subject:
    """One synthetic worker: body and habits, plus how the robot tends to see them."""

    id: int
    height: float  # [m]
    build: float  # width scale
    tempo: float  # picking / loading tempo scale
    transition_time: float  # mean harvest -> loading transition [s]
    view_angle: float  # mean bearing of the robot behind the worker [rad]


def make_subjects(ids: range | list[int], seed: int = 0) -> list[Subject]:
    """Subjects with reproducible random traits; subject ``i`` is the same for every call."""
    out = []
    for i in ids:
        rng = np.random.default_rng([seed, 1000 + int(i)])
        out.append(
            Subject(
                id=int(i),
                height=float(rng.uniform(1.50, 1.95)),
                build=float(rng.uniform(0.85, 1.2)),
                tempo=float(rng.uniform(0.7, 1.35)),
                transition_time=float(rng.uniform(0.5, 1.1)),
                view_angle=float(rng.uniform(-0.35, 0.35)),
            )
        )
    return out


@dataclass(frozen=True)
class Sequence:
    """One continuous labelled recording at 10 Hz.

    ``frames`` (T, 17, 4) robot-frame skeletons as perceived; ``labels`` (T,) class indices
    into :data:`CLASSES`; ``times`` (T,) [s]; ``distance`` (T,) true camera-to-hip distance
    [m]; ``posture`` the harvest posture of each frame's harvest cycle (T,) index into
    ``HARVEST_POSTURES``.
    """

    subject: int
    frames: np.ndarray
    labels: np.ndarray
    times: np.ndarray
    distance: np.ndarray
    posture: np.ndarray


def random_script(rng: np.random.Generator, subject: Subject, cycles: int) -> list[dict]:
    """A worker script: stand, then ``cycles`` x (walk?, harvest, transition, load), harvest."""
    script: list[dict] = [{"stand": float(rng.uniform(0.5, 2.0))}]
    x = 0.0
    for _ in range(cycles):
        if rng.random() < 0.4:
            x += float(rng.uniform(1.5, 4.0))
            script.append({"walk_to": [x, 0.0], "speed": float(rng.uniform(0.4, 1.2))})
        script.append(_harvest_step(rng, subject))
        dur = subject.transition_time * float(rng.uniform(0.8, 1.25))
        script.append({"transition": {"duration": min(max(dur, 0.35), 1.6)}})
        script.append({"load": {"for": float(rng.uniform(1.5, 5.0))}})
        if rng.random() < 0.35:
            script.extend(_facing_robot(rng, x))
    script.append(_harvest_step(rng, subject))
    if rng.random() < 0.5:
        script.append({"stand": float(rng.uniform(0.5, 2.0))})
    return script


def _facing_robot(rng: np.random.Generator, x: float) -> list[dict]:
    """Far-distance moments that face the robot without loading: walking back towards it,
    standing or signalling a gesture (activity label walking/standing), then turning back."""
    steps: list[dict] = [{"turn": "robot"}]
    kind = rng.random()
    if kind < 0.4:
        steps.append({"walk_to": [x - float(rng.uniform(0.5, 1.5)), 0.0], "speed": float(rng.uniform(0.3, 0.9))})
    elif kind < 0.7:
        gestures = ("left_hand_wave", "left_hand_come", "left_fist", "right_hand_wave", "right_fist",
                    "left_hand_raise", "both_hands_wave")  # fmt: skip
        steps.append({"gesture": gestures[int(rng.integers(len(gestures)))], "for": float(rng.uniform(1.5, 3.0))})
    else:
        steps.append({"stand": float(rng.uniform(0.8, 2.5))})
    steps.append({"turn": 0.0})
    return steps


def _harvest_step(rng: np.random.Generator, subject: Subject) -> dict:
    return {
        "harvest": HARVEST_POSTURES[int(rng.integers(len(HARVEST_POSTURES)))],
        "side": "left" if rng.random() < 0.5 else "right",
        "for": float(rng.uniform(3.0, 10.0)),
        "tempo": 0.8 * subject.tempo * float(rng.uniform(0.8, 1.2)),
        "drift": float(rng.choice([0.0, 0.0, rng.uniform(0.02, 0.1)])),
    }


def _script_duration(script: list[dict]) -> float:
    """Upper bound of a script's length [s] (walks at their speed plus turning)."""
    total, x = 0.0, 0.0
    for step in script:
        if "stand" in step:
            total += step["stand"]
        elif "walk_to" in step:
            total += abs(step["walk_to"][0] - x) / step["speed"] + 1.5
            x = step["walk_to"][0]
        elif "harvest" in step:
            total += step["for"]
        elif "transition" in step:
            total += step["transition"]["duration"]
        elif "load" in step:
            total += step["load"]["for"]
        elif "turn" in step:
            total += 0.8
        elif "gesture" in step:
            total += step["for"]
    return total


def _rows(rng: np.random.Generator) -> Occluders | None:
    """Crop rows either side of the furrow, in the robot frame (rows run along +x)."""
    if rng.random() < 0.25:
        return None
    half_furrow = float(rng.uniform(0.35, 0.6))
    width, height = float(rng.uniform(0.5, 0.9)), float(rng.uniform(0.6, 1.5))
    off = half_furrow + width / 2.0
    return Occluders([Box(20.0, side * off, 40.0, width, height) for side in (1.0, -1.0)])


def simulate_sequence(subject: Subject, rng: np.random.Generator, cycles: int = 3) -> Sequence:
    """Play one random script for ``subject`` and perceive it from a following robot."""
    script = random_script(rng, subject, cycles)
    spec = ms.Worker(id=f"s{subject.id}", height=min(max(subject.height, 1.3), 2.1),
                     build=min(max(subject.build, 0.8), 1.3), pose=(0.0, 0.0, 0.0),
                     script=script)  # fmt: skip
    view = subject.view_angle + float(rng.normal(0.0, 0.15))
    dist = FAR_GOAL + float(rng.normal(0.0, 0.15))
    robot = np.array([-dist * math.cos(view), -dist * math.sin(view)])
    actor = WorkerActor(spec, rng, lambda: (float(robot[0]), float(robot[1])))
    lag = float(rng.uniform(0.1, 0.6))  # how late the following robot reacts [s]
    n = int(_script_duration(script) * RATE_HZ)
    dt = 1.0 / RATE_HZ
    joints = np.empty((n, 17, 3))
    labels = np.empty(n, dtype=np.int64)
    distance = np.empty(n)
    posture = np.zeros(n, dtype=np.int64)
    history: list[str] = []
    current_posture = 0
    for k in range(n):
        t = k * dt
        truth = actor.step(t)
        history.append(truth.activity)
        if truth.activity.startswith("harvest_"):
            current_posture = HARVEST_POSTURES.index(truth.activity.removeprefix("harvest_"))
        hip = 0.5 * (truth.joints[11, :2] + truth.joints[12, :2])
        lagged = history[max(0, k - int(lag * RATE_HZ))]
        goal = (NEAR_GOAL if lagged in NEAR_ACTIVITIES else FAR_GOAL) + float(rng.normal(0, 0.02))
        # The robot keeps station behind the worker at the goal distance, moving <= 0.5 m/s.
        rel = hip - robot
        d = float(np.linalg.norm(rel))
        step = float(np.clip(d - goal, -ROBOT_SPEED * dt, ROBOT_SPEED * dt))
        drift_dir = np.array([math.cos(view), math.sin(view)])
        robot = robot + step * rel / max(d, 1e-6) + 0.02 * (hip - d * drift_dir - robot) * dt
        rel = hip - robot
        yaw = math.atan2(rel[1], rel[0]) + float(rng.normal(0.0, 0.03))
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = truth.joints[:, 0] - robot[0], truth.joints[:, 1] - robot[1]
        joints[k] = np.stack([c * dx + s * dy, -s * dx + c * dy, truth.joints[:, 2]], axis=-1)
        labels[k] = CLASS_INDEX[truth.activity]
        distance[k] = float(np.linalg.norm(rel))
        posture[k] = current_posture
    camera = ms.Camera(height=float(rng.uniform(1.6, 1.8)), pitch_deg=float(rng.uniform(15, 25)))
    perception = ms.Perception(pixel_sigma=float(rng.uniform(0.5, 3.0)),
                               depth_sigma=float(rng.uniform(0.004, 0.02)),
                               joint_dropout=float(rng.uniform(0.0, 0.08)))  # fmt: skip
    frames = view_through_camera(joints, camera, perception, rng, _rows(rng))
    return Sequence(subject.id, frames, labels, np.arange(n) * dt, distance, posture)


def make_dataset(subjects: list[Subject], sequences_per_subject: int, seed: int, cycles: int = 3) -> list[Sequence]:
    """``sequences_per_subject`` sequences for every subject, reproducible from ``seed``."""
    out = []
    for subject in subjects:
        for j in range(sequences_per_subject):
            rng = np.random.default_rng([seed, subject.id, j])
            out.append(simulate_sequence(subject, rng, cycles))
    return out
