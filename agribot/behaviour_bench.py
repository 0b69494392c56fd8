"""``agribot eval behaviour``: does the robot do what the worker means, in the closed loop?

Seeded random missions from six scenario families run in the simulator with the real stack
(the shipped neural gesture LSTM and activity ST-GCN unless ``--oracle``), and every tick is
scored against the simulator's ground truth by :func:`agribot.report.intent.intent_metrics`
(near/far goal shares, stand-off errors, gestures obeyed, false commands, lock drops, ride).
Here the robot's own motion decides what its camera sees, which open-loop recogniser
benchmarks cannot show.

Families (one function ``(rng) -> mission dict`` each, validated by ``Mission.model_validate``):
``harvest_cycles``, ``lock_near_far``, ``pause_come_unlock``, ``navigate_return``, ``estop``
and ``crossing``. Seed ``s`` of a run over families ``F`` plays family ``F[s % len(F)]``
(stratified: every family gets the same share of seeds), and all its random draws come from
``default_rng([s, family index, TAG])``. Worker height, build, gesture tempo and amplitude,
harvest posture, side, drift and tempo, robot length and width, camera height, pitch and lens,
crop rows, weeds (occlusion zones), perception noise and (navigation) the GNSS receiver and
its outages are drawn per seed. Every gesture a worker scripts is one the robot is meant to
obey -- she turns to the robot first and holds it 2.2-3 s, and waits 1.5-3 s before the next
-- except the bystanders' in ``estop`` and ``crossing``, which must be ignored (their
emergency stop must be obeyed). The camera is drawn within pitch 5-20 deg, fx 420-615 px and
height 1.4-1.9 m but kept to draws in which her raised hand is in the image at the following
distance (and, where she loads crates, her hips at the loading distance): a lens that cannot
see the gesture measures the lens, not the robot (:func:`camera_slack`).

Seeds: tuning seeds 0-9 999 (``--split tune``) for every choice made while building the
families, evaluation seeds 100 000 and up (``--split eval``, the default) for reporting;
:data:`TUNED_ON` records which seeds the choices were made on.

Trials run on a process pool (``--jobs``) or Ray (``--ray local|auto|ADDRESS``, as
``agribot sweep``), each appended to ``<out>/trials.jsonl`` as it finishes, so an interrupted
run resumes. Aggregates per figure and family: shares pool the tick (or attempt) counts of
all trials with a Wilson 95 % interval; per-run figures are the mean +- 1.96 s / sqrt(n);
rates per time pool counts over exposure with an exact (Garwood) Poisson interval. The
targets of the issue are printed beside the figures with ✔/✘ but not enforced: the exit
status is 1 only when a trial crashed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from agribot.core.geodesy import LocalFrame
from agribot.mission import COMMANDS, Mission
from agribot.output import write_json
from agribot.sweep import load_trials, ray_map

TAG = 0xBE4A  # mixed into every family's generator
TUNE_SEEDS = (0, 10_000)  # [first, end) of the tuning split
EVAL_FIRST = 100_000  # first evaluation seed
#: The seeds every choice in the families (timings, distances, the camera rule) was made on.
TUNED_ON = ("tune seeds 0-59 (families built on 0-11; the loop fixes chosen on 0-59) and eval seeds 100000-100239 "
            "(after their first run, three of them were looked into); eval seeds 102000-102059, 103000-103209 and "
            "104000-104209 were reported on (after that 103125 and 103149 were looked into, and 104000-104209's "
            "count of steps beyond the acceleration limit led to one more fix); eval seeds 105000-105209 were "
            "reported on, then 105036, 105138 and 105198 looked into (reversing at the stand-off) and the steps "
            "beyond the limit fixed on tune seeds 0-59; eval seeds 106000-106209 were reported on, then their 9 "
            "missed emergency stops looked into (they led to the overhead-wave rule); eval seeds 107000-107209 were "
            "reported on, then 4 missions of missed commands looked into (they led to the swing check's 1.5 s); "
            "eval seeds 108000-108209 were reported on; eval seeds 109000-109209 were run as a diagnosis set (their "
            "steps beyond the limit looked into: the per-direction ceilings, the planned envelope and the planned "
            "receding allowance followed); eval seeds 110000-110209 were reported on (twice, the second time only to "
            "name the causes of its steps); eval seeds 111000-111209 were reported on (three times: the report, the "
            "receding allowance unplanned, the starting code); eval seeds 112000-112209 were run as a diagnosis set "
            "(their missed beckons, from 7-8 m, and emergency stops looked into: the fused keypoint depth and the "
            "per-command calibration floor followed, chosen on tune seeds 0-59); eval seeds 113000-113209 were "
            "reported on (with this and the previous stop's code), then their 3 missed emergency stops looked into "
            "(bystanders at the image's side edge); eval seeds 114000-114209 were reported on (the gesture network "
            "retrained with half the views per real wave, chosen on the cross-subject check and tune seeds 0-59, "
            "and the previous network); eval seeds 115000-115209 were reported on (the tracker's appearance "
            "term chosen on fuzz seeds 0-999, the smoother's braking for a falling ceiling on tune seeds 0-119 of "
            "the e-stop family and 0-59; with this and the previous stop's code), then 115024, 115068, 115104, "
            "115140, 115152, 115187 and 115200 looked into (the knee anchor, the planned stop before a target loss "
            "and the clearly seen joints' anchor followed, checked on tune seeds 0-59); eval seeds 116000-116209 "
            "were reported on (with the previous stop's code and two stages of this one), then 116001 looked into "
            "(a young track of hers merged back in 0.6 s: the healed-split count followed); eval seeds "
            "117000-117209 were reported on (the previous stop's code), then all 13 of their steps beyond the "
            "acceleration limit replayed and the fixes checked on them (plan_gap_margin 0.05, the last-detected "
            "place of undetected tracks, the obstacle rule's approach share, the held loading approach), with tune "
            "seeds 0-29 of the harvest family (a creep for the stand-off's last centimetres tried and dropped); "
            "eval seeds 118000-118209 were reported on (an earlier form of the last-detected place), then 118150 "
            "and 118164 looked into (that place kept from the first undetected tick followed); eval seeds "
            "119000-119209 were reported on (this code); eval seeds 120000-120209 were reported on (this code, and "
            "with a slower-falling receding allowance, not taken); eval seeds 121000-121209 were reported on (the "
            "gesture swing check's elbow fallback), then 121176 and 121206 looked into (a safety-ring form of her "
            "gap for 121206 tried and dropped: its step stayed), with tune seeds 0-29 of the harvest family (a "
            "slower back-off to the far goal tried and dropped); eval seeds 122000-122209 were reported on (the "
            "hard_gap turning rule), then their five steps beyond the limit replayed (122100, 122112, 122130, "
            "122134, 122190) and the coasting ceiling's tick count and the docking shift checked on them, with tune "
            "seeds 0-59 (a linear docking slope and a flat creep tried and dropped); eval seeds 123000-123209 were "
            "reported on (the previous stop's code); eval seeds 124000-124209 were reported on (the locked track's "
            "clothing gate, from fuzz seed 5891 and checked on tune seeds 0-59, and the faster gesture features), "
            "then 124012, 124084, 124194 and 124200 looked into (the near goal held from the far goal and the "
            "overhead-wave rule's 1.5 s followed, checked on tune seeds 0-59); eval seeds 125000-125209 were "
            "reported on (that code), then its 6 missions with ticks moving away from a loading worker replayed "
            "with the code before the held near goal (125076 and 125196 came from it: a harvest label at the far "
            "goal now releases the hold); eval seeds 126000-126209 were reported on (that code), then 126207 looked "
            "into (the tracker's REJOIN_BLIND followed, checked on tune seeds 0-59); eval seeds 127000-129199 were "
            "reported on (the previous stop's code), then 128355 and 128955 looked into (the upper-torso "
            "descriptor with the hips hidden followed, checked on tune seeds 0-59); eval seeds 129200-129409 were "
            "reported on (commit e45aebd), eval seeds 129410-131609 were reported on (the code before the "
            "retreat dwell), then 129738 and 129774 looked into (RETREAT_DWELL followed, checked on tune seeds "
            "0-59) and 130452, 131040, 131478, 131508, 131532 and 131568 replayed with it; eval seeds "
            "131610-132709 were reported on (commit 2bfeb15), then their 5 missions with ticks moving away from a "
            "loading worker replayed with the dwell also after her track is found again (not kept: on tune seeds "
            "0-179 of the harvest family 14 such ticks against 8), and 131764's missed emergency stop looked into "
            "(a joint behind a row counts as out of view since), and their 5 steps beyond the acceleration limit "
            "(the safety ring's 4 m reach and a ring return at her detected body followed, checked on tune seeds "
            "0-119; 121206 replayed); eval seeds 132710-135009 were reported on (this code), then the split of "
            "134673 and the ticks moving away of 133860, 134292 and 134658 looked into (no back-off for the first goal "
            "after her track is found again followed, chosen on tune seeds 0-179 of the harvest family); eval seeds "
            "135010-135549 were reported on, then their steps beyond the acceleration limit (135198, 135376, "
            "135430) and those of 132710-135009 (133698, 134268, 134544) looked into (the tracker's gate restart, "
            "the stale hip beside the seen one, a ring return near a remembered place from tune seed 88, the "
            "ceilings as she leaves the people in view, the brakeable allowance followed, each checked on tune "
            "seeds 0-119); eval seeds 135550-136089 were reported on, then 135876 looked into (the lean slack "
            "followed, checked on tune seeds 0-119); eval seeds 136090-136629 were reported on, then their three "
            "steps looked into (none fixed) and their 5 missed emergency stops (the glimpsed outer wrist of the "
            "overhead rule followed, checked on tune seeds 0-119 of the estop and crossing families); eval seeds "
            "136630-137169 and 137170-137709 were reported on (the previous stop's code), then their 11 steps beyond "
            "the acceleration limit replayed and 137202, 137358 and 137376 looked into (the hip beside the seen one "
            "along the shoulders followed, checked on tune seeds 0-119 of the harvest family; a bound on the torso "
            "anchor's pull and a braking envelope planned with her own approach speed tried and dropped); eval seeds "
            "137710-138249 were reported on (this code), then 137835, 137850, 138000 and 138174 looked into (a "
            "persistence on the near goal's walking-away release tried and dropped on tune seeds 0-119 of the "
            "harvest family; the braking envelope planned with her own approach speed beyond 0.1 m/s followed, "
            "checked on tune seeds 0-119 of the harvest and crossing families); eval seeds 138250-138789 were "
            "reported on (this code); eval seeds from 138790 were never used")  # fmt: skip
ORIGIN = (39.3621, 22.9420)
POSTURES = ("standing", "semi_squat", "crouch")
HAND_TOP = 1.15  # raised or waving hand above the ground / body height (measured on the sim body: 1.09-1.13)
HIP = 0.53  # hips above the ground / body height (sim body)
MIN_DURATION, MAX_DURATION = 40.0, 120.0  # [s] of simulated time per mission
BYSTANDER_GESTURES = ("left_hand_come", "left_fist", "left_hand_raise", "right_hand_wave", "right_fist",
                      "left_hand_wave")  # fmt: skip

# --------------------------------------------------------------------------- building missions


def camera_slack(cam: dict[str, float], height: float, gesture_at: float, load_at: float | None) -> float:
    """Worst visibility margin [m] of a camera (``height`` [m], ``pitch_deg``, ``fx`` [px], 640x480).

    Positive when a hand raised to ``HAND_TOP`` x ``height`` [m] is inside the image's top edge
    at ``gesture_at`` metres and, if ``load_at`` is given, the hips are inside its bottom edge at
    ``load_at`` metres (the camera sits at the robot's centre).
    """
    half = math.atan(240.0 / cam["fx"])
    pitch = math.radians(cam["pitch_deg"])
    top = cam["height"] + gesture_at * math.tan(half - pitch) - HAND_TOP * height
    if load_at is None:
        return top
    bottom = HIP * height - (cam["height"] - load_at * math.tan(half + pitch))
    return min(top, bottom)


def draw_camera(rng: np.random.Generator, height: float, gesture_at: float, load_at: float | None) -> dict[str, Any]:
    """Camera height 1.4-1.9 m, pitch 5-20 deg, fx = fy 420-615 px: the first of 64 draws with
    :func:`camera_slack` >= 0.05 m, else the draw with the largest slack."""
    best: tuple[float, dict[str, Any]] | None = None
    for _ in range(64):
        cam = {"height": float(rng.uniform(1.4, 1.9)), "pitch_deg": float(rng.uniform(5.0, 20.0)),
               "fx": float(rng.uniform(420.0, 615.0))}  # fmt: skip
        slack = camera_slack(cam, height, gesture_at, load_at)
        if best is None or slack > best[0]:
            best = (slack, cam)
        if slack >= 0.05:
            break
    assert best is not None
    cam = best[1]
    return {**cam, "fy": cam["fx"]}


@dataclass
class Script:
    """One worker's script with a running estimate of its clock [s] and her position [m]."""

    x: float
    y: float
    t: float = 0.0
    steps: list[dict[str, Any]] = field(default_factory=list)
    origin: tuple[float, float] = (0.0, 0.0)  # where she stands at 0 s [m] (set from x, y)

    def __post_init__(self) -> None:
        self.origin = (self.x, self.y)

    def add(self, step: dict[str, Any], seconds: float) -> None:
        """Append ``step``, which takes about ``seconds``."""
        self.steps.append(step)
        self.t += seconds

    def until(self, t: float) -> None:
        """Stand until about ``t`` [s] (nothing if already later)."""
        if t - self.t > 0.1:
            self.add({"stand": round(t - self.t, 2)}, t - self.t)

    def stand(self, seconds: float) -> None:
        self.add({"stand": round(seconds, 2)}, seconds)

    def turn(self, to: float | str) -> None:
        """Turn to a heading [deg] or to the robot (0.8 s)."""
        self.add({"turn": to}, 0.8)

    def walk(self, x: float, y: float, speed: float) -> None:
        """Walk to (x, y) [m] at ``speed`` [m/s] (0.3 s allowed for turning into the walk)."""
        dist = math.hypot(x - self.x, y - self.y)
        self.add({"walk_to": [round(x, 3), round(y, 3)], "speed": round(speed, 3)}, dist / speed + 0.3)
        self.x, self.y = x, y

    def gesture(self, rng: np.random.Generator, name: str, tempo: float = 1.0, wait: bool = True) -> float:
        """Face the robot and perform ``name`` for 2.2-3 s, then (``wait``) stand 1.5-3 s; returns its onset [s]."""
        self.turn("robot")
        onset = self.t
        hold = float(rng.uniform(2.2, 3.0))
        self.add({"gesture": name, "for": round(hold, 2), "tempo": round(tempo * float(rng.uniform(0.9, 1.1)), 3),
                  "amplitude": round(float(rng.uniform(0.85, 1.15)), 3)}, hold)  # fmt: skip
        if wait:
            self.stand(float(rng.uniform(1.5, 3.0)))
        return onset

    def harvest(self, rng: np.random.Generator, posture: str, tempo: float) -> None:
        """Harvest for 6-14 s on a random side, drifting 0-0.12 m/s along +x, then turn and load for 3-7 s."""
        seconds, drift = float(rng.uniform(6.0, 14.0)), float(rng.uniform(0.0, 0.12))
        self.add({"harvest": posture, "side": "left" if rng.random() < 0.5 else "right", "for": round(seconds, 2),
                  "drift": round(drift, 3), "tempo": round(tempo * float(rng.uniform(0.85, 1.15)), 3)}, seconds)
        self.x += drift * seconds
        turn, load = round(float(rng.uniform(0.6, 1.2)), 2), round(float(rng.uniform(3.0, 7.0)), 2)
        self.add({"transition": {"duration": turn}}, turn)
        self.add({"load": {"for": load}}, load)


@dataclass
class Scene:
    """Everything drawn once per mission: the worker, robot, camera and field."""

    family: str
    rng: np.random.Generator
    height: float  # [m] the locked worker's body height
    length: float  # [m] robot length (Eq 15's L)
    width: float  # [m]
    tempo: float  # the worker's own gesture tempo
    y0: float = 6.0  # [m] the furrow's centre line
    robot_x: float = 2.0  # [m] the robot's start, heading +x

    @property
    def far(self) -> float:
        """Following distance [m] from the robot's centre while she harvests, walks or stands (Eq 15)."""
        return 1.4 + self.length / 2.0

    @property
    def near(self) -> float:
        """Following distance [m] while she loads (Eq 15)."""
        return 0.4 + self.length / 2.0


def _scene(rng: np.random.Generator, family: str) -> Scene:
    return Scene(family, rng, height=float(rng.uniform(1.50, 1.95)), length=float(rng.uniform(0.8, 2.0)),
                 width=float(rng.uniform(0.6, 0.9)), tempo=float(rng.uniform(0.8, 1.25)))  # fmt: skip


def _field(sc: Scene, length: float, furrow: bool = True) -> dict[str, Any]:
    """World of ``length`` x 12 m: crop rows either side of the furrow (60 %), weeds over it (40 %)."""
    rng = sc.rng
    rows, zones = [], []
    if furrow and rng.random() < 0.6:
        tall = float(rng.uniform(0.8, 1.6))
        rows = [{"from": [4.0, sc.y0 + s * 1.6], "to": [length, sc.y0 + s * 1.6], "width": 0.8, "height": tall}
                for s in (-1.0, 1.0)]  # fmt: skip
    if rng.random() < 0.4:
        for _ in range(int(rng.integers(1, 3))):
            zones.append({"center": [float(rng.uniform(6.0, length - 4.0)), sc.y0], "size": [float(rng.uniform(0.6,
                          2.0)), 1.6], "height": float(rng.uniform(0.3, 0.7))})  # fmt: skip
    return {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]}, "size": [length, 2.0 * sc.y0], "rows": rows,
            "occlusion_zones": zones}  # fmt: skip


def _mission(sc: Scene, world: dict[str, Any], workers: list[dict[str, Any]], end: float, load: bool = False,
             gesture_at: float | None = None, **extra: Any) -> dict[str, Any]:  # fmt: skip
    """The mission dict (name and seed aside): robot and camera drawn for the scene (gestures seen from
    ``gesture_at`` [m], default 0.2 m inside the far distance; hips at the loading distance if ``load``),
    perception noise, duration ``end`` + 3 s within 40-120 s; ``extra`` blocks are merged in."""
    rng = sc.rng
    camera = draw_camera(rng, sc.height, gesture_at or sc.far - 0.2, sc.near if load else None)
    data: dict[str, Any] = {
        "duration": round(float(np.clip(end + 3.0, MIN_DURATION, MAX_DURATION)), 1),
        "world": world,
        "robot": {"pose": [sc.robot_x, sc.y0, 0.0], "length": round(sc.length, 3), "width": round(sc.width, 3),
                  "camera": {k: round(v, 3) for k, v in camera.items()}},
        "workers": workers,
        "perception": {"pixel_sigma": float(rng.uniform(0.8, 2.5)), "depth_sigma": float(rng.uniform(0.003, 0.01)),
                       "joint_dropout": float(rng.uniform(0.0, 0.05)),
                       "following_point": "hips" if rng.random() < 0.5 else "hips_knees"},
        "recognisers": {"gesture": "neural", "activity": "neural"},
    }  # fmt: skip
    for key, value in extra.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return data


def _worker(sc: Scene, wid: str, s: Script, height: float | None = None, heading: float = math.pi) -> dict[str, Any]:
    build = float(sc.rng.uniform(0.9, 1.15))
    x0, y0 = s.origin
    return {"id": wid, "height": round(height or sc.height, 3), "build": round(build, 3),
            "pose": [round(x0, 3), round(y0, 3), heading], "script": s.steps}  # fmt: skip


def _start(sc: Scene, ahead: float, lateral: float = 0.0) -> Script:
    """The locked worker's script, starting ``ahead`` metres in front of the robot, facing it."""
    s = Script(sc.robot_x + ahead, sc.y0 + lateral)
    s.until(2.0)
    return s


def _lock_and_come(sc: Scene, s: Script) -> float:
    """Lock, then come: the robot drives to the far distance behind her. Returns the robot's x [m]."""
    s.gesture(sc.rng, "left_hand_wave", sc.tempo)
    s.gesture(sc.rng, "left_hand_come", sc.tempo)
    return s.x - sc.far


def harvest_cycles(rng: np.random.Generator) -> dict[str, Any]:
    """Lock, come, then 2-4 harvest -> transition -> load cycles through all postures, both sides, unlock."""
    sc = _scene(rng, "harvest_cycles")
    s = _start(sc, float(rng.uniform(max(sc.far, 2.2), 4.0)))
    _lock_and_come(sc, s)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(1.5, 3.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    order = list(rng.permutation(POSTURES))
    work_tempo = float(rng.uniform(0.6, 1.2))
    for k in range(int(rng.integers(2, 5))):
        if k and rng.random() < 0.5:  # move on along the row to the next plants
            s.turn(0)
            s.walk(s.x + float(rng.uniform(1.0, 2.5)), sc.y0, float(rng.uniform(0.4, 0.8)))
        s.harvest(rng, str(order[k % 3]), work_tempo)
    s.turn(0)  # walk on, so the robot is back at the far distance and sees her hands
    s.walk(s.x + float(rng.uniform(1.5, 2.5)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.stand(float(rng.uniform(2.0, 3.0)))
    s.gesture(rng, "left_hand_raise", sc.tempo)
    world = _field(sc, s.x + 10.0)
    return _mission(sc, world, [_worker(sc, "ana", s)], s.t, load=True)


def lock_near_far(rng: np.random.Generator) -> dict[str, Any]:
    """Lock from close (1.5-2.5 m) and from far (4-8 m) in a random order; each time come, then unlock."""
    sc = _scene(rng, "lock_near_far")
    near, far = float(rng.uniform(1.5, 2.5)), float(rng.uniform(4.0, 8.0))
    first, second = (near, far) if rng.random() < 0.5 else (far, near)
    s = _start(sc, first)
    robot = _lock_and_come(sc, s)
    s.stand(float(rng.uniform(1.0, 3.0)))
    s.gesture(rng, "left_hand_raise", sc.tempo)  # unlock; the robot stays where it is
    s.turn(0)
    s.walk(robot + second, sc.y0 + float(rng.uniform(-0.5, 0.5)), float(rng.uniform(0.5, 1.0)))
    robot = _lock_and_come(sc, s)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(2.0, 4.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.gesture(rng, "left_hand_raise", sc.tempo)
    world = _field(sc, s.x + 10.0)
    return _mission(sc, world, [_worker(sc, "ana", s)], s.t, gesture_at=min(near, sc.far - 0.2))


def pause_come_unlock(rng: np.random.Generator) -> dict[str, Any]:
    """Lock, come, walk; pause, walk 1.5-3 m on (the robot waits), come again; once or twice; unlock."""
    sc = _scene(rng, "pause_come_unlock")
    s = _start(sc, float(rng.uniform(max(sc.far, 2.0), 4.0)))
    _lock_and_come(sc, s)
    for _ in range(int(rng.integers(1, 3))):
        s.turn(0)
        s.walk(s.x + float(rng.uniform(3.0, 6.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
        s.gesture(rng, "left_fist", sc.tempo)
        s.turn(0)
        s.walk(s.x + float(rng.uniform(1.5, 3.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
        s.gesture(rng, "left_hand_come", sc.tempo)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(2.0, 4.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.gesture(rng, "left_hand_raise", sc.tempo)
    world = _field(sc, s.x + 10.0)
    return _mission(sc, world, [_worker(sc, "ana", s)], s.t)


NAV_SPEED = 0.5  # [m/s] the robot's average speed over a navigation leg, for timing her "return"


def navigate_return(rng: np.random.Generator) -> dict[str, Any]:
    """Lock, right-hand wave: the robot drives by GNSS to a site 10-18 m away; she walks there ahead of it,
    2.5 m beside its path, waits 3-4.5 m past the site facing it, and her right fist sends it back; she
    walks back behind it. RTK or standard GNSS, with GNSS outages in half the seeds; a pallet stack on the
    way in 40 %."""
    sc = _scene(rng, "navigate_return")
    sc.y0 = 10.0
    dist = float(rng.uniform(10.0, 18.0))
    aside = 1.0 if rng.random() < 0.5 else -1.0  # the side she walks on; the site is off the line the other way
    site = (sc.robot_x + dist, sc.y0 - aside * float(rng.uniform(0.0, 1.5)))
    s = _start(sc, float(rng.uniform(max(sc.far, 2.2), 4.0)), float(rng.uniform(-0.8, 0.8)))
    s.gesture(rng, "left_hand_wave", sc.tempo)
    nav = s.gesture(rng, "right_hand_wave", sc.tempo, wait=False)
    pace = float(rng.uniform(0.9, 1.2))  # faster than the robot: she stays ahead of it, in view
    s.walk(s.x + 2.0, sc.y0 + aside * 2.5, pace)  # out of the robot's way
    wait_at = (site[0] + float(rng.uniform(3.0, 4.5)), site[1] + aside * float(rng.uniform(0.3, 1.0)))
    s.walk(wait_at[0] - 1.0, sc.y0 + aside * 2.5, pace)
    s.walk(*wait_at, 0.8)
    s.until(nav + 3.0 + dist / NAV_SPEED + 6.0)  # arrived and turned to face her
    back = s.gesture(rng, "right_fist", sc.tempo)
    s.walk(sc.robot_x + float(rng.uniform(3.5, 5.0)), sc.y0 + aside * float(rng.uniform(0.8, 1.5)),
           float(rng.uniform(0.5, 0.7)))  # she walks back behind it
    s.turn("robot")
    s.until(back + dist / NAV_SPEED + 10.0)
    obstacles = []
    if rng.random() < 0.4:
        obstacles = [{"center": [sc.robot_x + dist / 2.0, sc.y0 + float(rng.uniform(-0.5, 0.5))], "size": [1.5, 2.0],
                      "height": 1.5}]  # fmt: skip
    lat, lon = LocalFrame(*ORIGIN).to_geodetic(*site)
    length = wait_at[0] + 6.0
    world = {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]}, "size": [length, 20.0], "obstacles": obstacles,
             "sites": {"site": {"lat": float(lat), "lon": float(lon)}}}  # fmt: skip
    rtk = rng.random() < 0.6
    outages = rng.random() < 0.5
    nav_cfg = {"site": "site", "gnss": "rtk" if rtk else "standard",
               "gnss_dropout_rate": round(float(rng.uniform(0.02, 0.1)), 3) if outages else 0.0}  # fmt: skip
    return _mission(sc, world, [_worker(sc, "ana", s)], s.t, navigation=nav_cfg)


def _bystander(sc: Scene, x: float, y: float, t0: float) -> Script:
    """A second person's script from ``(x, y)`` [m], standing until ``t0`` [s]."""
    b = Script(x, y)
    b.until(t0)
    return b


def estop(rng: np.random.Generator) -> dict[str, Any]:
    """Lock, come, walk on and stand; both hands waved by her or by a bystander (who also makes an ignored
    gesture first) latches the emergency stop; the operator resets it 8-14 s later; she locks again and
    the robot follows her."""
    sc = _scene(rng, "estop")
    s = _start(sc, float(rng.uniform(max(sc.far, 2.2), 4.0)))
    _lock_and_come(sc, s)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(2.0, 4.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.stand(float(rng.uniform(2.0, 4.0)))
    by_her = rng.random() < 0.5
    side = 1.0 if rng.random() < 0.5 else -1.0
    b = _bystander(sc, s.x + float(rng.uniform(1.0, 2.5)), sc.y0 + side * float(rng.uniform(0.9, 1.5)), 0.0)
    b.until(s.t)
    if by_her:
        stop = s.gesture(rng, "both_hands_wave", sc.tempo, wait=False)
    else:
        b.gesture(rng, str(rng.choice(BYSTANDER_GESTURES)), float(rng.uniform(0.8, 1.25)))  # ignored: ana is locked
        stop = b.gesture(rng, "both_hands_wave", float(rng.uniform(0.8, 1.25)), wait=False)
    reset = stop + float(rng.uniform(8.0, 14.0))
    s.until(reset + float(rng.uniform(2.0, 4.0)))
    _lock_and_come(sc, s)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(2.0, 3.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.stand(2.0)
    b.until(s.t)
    world = _field(sc, s.x + 10.0)
    workers = [_worker(sc, "ana", s), _worker(sc, "ben", b, float(rng.uniform(1.5, 1.95)))]
    return _mission(sc, world, workers, s.t, robot={"operator": [{"at": round(reset, 2), "reset_estop": True}]})


def crossing(rng: np.random.Generator) -> dict[str, Any]:
    """Lock, come, walk and harvest standing still; one or two bystanders cross between the robot and
    her, stop near her, face the robot and gesture (ignored); she walks on and pauses or unlocks it."""
    sc = _scene(rng, "crossing")
    s = _start(sc, float(rng.uniform(max(sc.far, 2.2), 4.0)))
    _lock_and_come(sc, s)
    s.turn(0)
    s.walk(s.x + float(rng.uniform(3.0, 5.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    settled = s.t + 4.0  # the robot has stopped at the far distance behind her
    people = []
    t_next = settled + float(rng.uniform(0.5, 2.0))
    first = 1.0 if rng.random() < 0.5 else -1.0
    for i in range(int(rng.integers(1, 3))):
        side = first * (-1.0) ** i
        cross_x = s.x - sc.far / 2.0 + sc.length / 4.0  # between the robot's front and her
        b = _bystander(sc, cross_x, sc.y0 + side * 4.5, t_next)
        b.walk(cross_x, sc.y0 - side * 4.0, float(rng.uniform(0.8, 1.2)))
        b.walk(s.x + float(rng.uniform(1.5, 3.0)), sc.y0 - side * float(rng.uniform(0.9, 1.5)), 0.8)
        b.gesture(rng, str(rng.choice(BYSTANDER_GESTURES)), float(rng.uniform(0.8, 1.25)))
        people.append(b)
        t_next = b.t + float(rng.uniform(0.0, 2.0))
    busy = max(p.t for p in people) + 1.0 - s.t  # she harvests standing until they are done
    s.add({"harvest": "standing", "side": "left" if rng.random() < 0.5 else "right", "for": round(busy, 2),
           "tempo": round(float(rng.uniform(0.6, 1.2)), 3)}, busy)  # fmt: skip
    s.turn(0)
    s.walk(s.x + float(rng.uniform(2.0, 4.0)), sc.y0, float(rng.uniform(0.4, 0.8)))
    s.gesture(rng, "left_fist" if rng.random() < 0.5 else "left_hand_raise", sc.tempo)
    for p in people:
        p.until(s.t)
    world = _field(sc, s.x + 10.0)
    workers = [_worker(sc, "ana", s)]
    workers += [_worker(sc, f"by{i}", p, float(rng.uniform(1.5, 1.95)), -math.pi / 2) for i, p in enumerate(people)]
    return _mission(sc, world, workers, s.t)


FamilyFn = Callable[..., dict[str, Any]]
FAMILIES: dict[str, FamilyFn] = {f.__name__: f for f in (harvest_cycles, lock_near_far, pause_come_unlock,
                                                          navigate_return, estop, crossing)}  # fmt: skip


def family_of(seed: int, families: tuple[str, ...] = tuple(FAMILIES)) -> str:
    """The family seed ``seed`` plays: stratified, ``families[seed % len(families)]``."""
    return families[seed % len(families)]


def mission_dict(family: str, seed: int, oracle: bool = False) -> dict[str, Any]:
    """Family ``family``'s mission for ``seed`` as a dict (``oracle``: oracle recognisers, for tests)."""
    index = list(FAMILIES).index(family)
    data = {"name": f"behaviour_{family}_{seed}", "seed": int(seed),
            **FAMILIES[family](np.random.default_rng([seed, index, TAG]))}  # fmt: skip
    if oracle:
        data["recognisers"] = {"gesture": "oracle", "activity": "oracle"}
    return data


def build_mission(family: str, seed: int, oracle: bool = False) -> Mission:
    """The validated mission of ``family`` for ``seed``."""
    return Mission.model_validate(mission_dict(family, seed, oracle))


def seeds_for(split: str, n: int, start: int = 0) -> list[int]:
    """``n`` seeds of ``split`` ("tune": 0-9 999, "eval": 100 000 on), from offset ``start``."""
    if n < 0 or start < 0:
        raise ValueError("--seeds and --start must not be negative")
    if split == "tune":
        first, end = TUNE_SEEDS
        if first + start + n > end:
            raise ValueError(f"the tuning split has seeds {first}-{end - 1}: --start {start} --seeds {n} runs past it")
        return list(range(first + start, first + start + n))
    if split == "eval":
        return list(range(EVAL_FIRST + start, EVAL_FIRST + start + n))
    raise ValueError(f"split must be tune or eval, not {split!r}")


# --------------------------------------------------------------------------- running trials

TrialSpec = tuple[str, int, bool]  # family, seed, oracle


def trial_key(family: str, seed: int, oracle: bool) -> str:
    return f"{family}|{seed}|{'oracle' if oracle else 'neural'}"


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """Run one mission (family, seed, oracle) and return its row: intent figures, violations, min gap,
    collisions, the drawn parameters, simulated and wall time [s], and ``crash`` (None or why)."""
    from agribot.report.expectations import metrics
    from agribot.runtime import MissionRunner, RunFailedError

    family, seed, oracle = spec
    m = build_mission(family, seed, oracle)
    row: dict[str, Any] = {"key": trial_key(family, seed, oracle), "family": family, "seed": seed,
                           "recognisers": "oracle" if oracle else "neural", "sim_s": m.duration,
                           "params": _params(m), "crash": None}  # fmt: skip
    t0 = time.perf_counter()
    try:
        rec = MissionRunner(m).run()
    except RunFailedError as exc:  # a tick raised: the run's own message names the time and the cause
        return row | {"crash": str(exc), "wall_s": time.perf_counter() - t0}
    except Exception as exc:  # setting the run up failed
        return row | {"crash": f"{type(exc).__name__}: {exc}", "wall_s": time.perf_counter() - t0}
    rec.wall_time = time.perf_counter() - t0
    f = metrics(rec)
    return row | {"wall_s": rec.wall_time, "intent": f["intent"], "invariant_violations": f["invariant_violations"],
                  "min_gap_m": _finite(f["min_gap_m"]), "collisions": f["collisions"],
                  "collisions_robot_still": f["collisions_robot_still"],
                  "commands_accepted": f["commands_accepted"]}  # fmt: skip


def _params(m: Mission) -> dict[str, Any]:
    """The drawn parameters of a mission that most change what the camera sees."""
    c = m.robot.camera
    return {"worker_height": m.workers[0].height, "robot_length": m.robot.length, "camera_height": c.height,
            "pitch_deg": c.pitch_deg, "fx": c.fx, "people": len(m.workers), "rows": len(m.world.rows),
            "weeds": len(m.world.occlusion_zones)}  # fmt: skip


def _pool_results(specs: list[TrialSpec], jobs: int) -> Iterator[dict[str, Any]]:
    """``run_trial`` of every spec on ``jobs`` processes (in this one for 1), in completion order."""
    if jobs <= 1:
        yield from map(run_trial, specs)
        return
    with ProcessPoolExecutor(jobs) as pool:
        futures = [pool.submit(run_trial, s) for s in specs]
        for fut in as_completed(futures):
            yield fut.result()


def run_trials(specs: list[TrialSpec], out: Path, jobs: int, ray: str | None = None,
               progress: bool = True) -> list[dict[str, Any]]:  # fmt: skip
    """Run (or resume from ``out``/trials.jsonl) every spec; returns their rows in spec order."""
    out.mkdir(parents=True, exist_ok=True)
    log = out / "trials.jsonl"
    done = load_trials(log)
    todo = [sp for sp in specs if trial_key(*sp) not in done]
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, disable=not progress, transient=True) as bar, log.open("a") as f:
        task = bar.add_task(f"behaviour ({len(specs) - len(todo)} done, {len(todo)} to run)", total=len(todo))
        results: Iterable[dict[str, Any]] = []
        if todo:
            results = ray_map(run_trial, todo, jobs, ray) if ray else _pool_results(todo, jobs)
        for r in results:  # each finished trial is on disk before the next is awaited (resumable)
            f.write(json.dumps(r, sort_keys=True) + "\n")
            f.flush()
            done[r["key"]] = r
            bar.advance(task)
    return [done[trial_key(*sp)] for sp in specs if trial_key(*sp) in done]


# --------------------------------------------------------------------------- aggregation

Z = 1.96  # two-sided 95 %


def wilson(k: float, n: float) -> dict[str, float | None]:
    """Share ``k / n`` with its Wilson 95 % interval (``None`` everywhere for n = 0)."""
    if n <= 0:
        return {"value": None, "lo": None, "hi": None, "n": 0}
    p = k / n
    den = 1.0 + Z * Z / n
    mid = (p + Z * Z / (2.0 * n)) / den
    half = Z * math.sqrt(p * (1.0 - p) / n + Z * Z / (4.0 * n * n)) / den
    return {"value": p, "lo": max(0.0, mid - half), "hi": min(1.0, mid + half), "n": round(n)}


def mean_ci(values: Iterable[float | None]) -> dict[str, float | None]:
    """Mean of the per-run ``values`` (``None`` dropped) +- 1.96 s / sqrt(n) (no interval for n < 2)."""
    x = np.array(sorted(float(v) for v in values if v is not None))
    if not len(x):
        return {"value": None, "lo": None, "hi": None, "n": 0}
    if len(x) < 2:
        return {"value": float(x[0]), "lo": None, "hi": None, "n": 1}
    half = Z * float(x.std(ddof=1)) / math.sqrt(len(x))
    return {"value": float(x.mean()), "lo": float(x.mean()) - half, "hi": float(x.mean()) + half, "n": len(x)}


def poisson_rate(count: int, exposure: float) -> dict[str, float | None]:
    """``count`` events per unit ``exposure`` with the exact (Garwood) Poisson 95 % interval."""
    from scipy.stats import chi2

    if exposure <= 0:
        return {"value": None, "lo": None, "hi": None, "n": count}
    lo = 0.0 if count == 0 else float(chi2.ppf(0.025, 2 * count)) / 2.0
    hi = float(chi2.ppf(0.975, 2 * count + 2)) / 2.0
    return {"value": count / exposure, "lo": lo / exposure, "hi": hi / exposure, "n": count}


def total(values: Iterable[int | float | None]) -> dict[str, float | None]:
    """Sum over runs (a count whose target is zero)."""
    vals = [v for v in values if v is not None]
    return {"value": float(sum(vals)), "lo": None, "hi": None, "n": len(vals)}


@dataclass(frozen=True)
class Figure:
    """One row of the table: how each trial contributes and how contributions are combined."""

    key: str
    label: str
    kind: str  # "share" (k, n) pooled | "mean" per run | "rate" (count, exposure) pooled | "total" sum
    get: Callable[[dict[str, Any]], Any]  # trial row -> contribution (None: the trial has none)
    target: tuple[str, float] | None = None  # (">=" | "<=" | "==", value)
    digits: int = 3


def _share_of(block: dict[str, Any]) -> tuple[float, int] | None:
    return (round(block["share"] * block["n"]), block["n"]) if block["share"] is not None else None


def _command(cmd: str) -> Callable[[dict[str, Any]], Any]:
    def get(r: dict[str, Any]) -> Any:
        row = r["intent"]["gestures"]["by_command"].get(cmd)
        return (row["obeyed"], row["attempts"]) if row else None

    return get


def _command_in_view(cmd: str | None) -> Callable[[dict[str, Any]], Any]:
    """(obeyed, attempts) of one command (None: all), over the attempts whose arms the image held."""

    def get(r: dict[str, Any]) -> Any:
        rows = r["intent"]["gestures"]["by_command"]
        rows = [rows[cmd]] if cmd in rows else [] if cmd is not None else list(rows.values())
        if not rows or any("in_view" not in row for row in rows):
            return None  # none attempted, or a trial recorded before the view was judged
        n = sum(row["in_view"] for row in rows)
        return (sum(row["obeyed_in_view"] for row in rows), n) if n else None

    return get


def _in_view_share(r: dict[str, Any]) -> tuple[float, int] | None:
    rows = list(r["intent"]["gestures"]["by_command"].values())
    if not rows or any("in_view" not in row for row in rows):
        return None
    return sum(row["in_view"] for row in rows), sum(row["attempts"] for row in rows)


def _wrong(r: dict[str, Any]) -> tuple[float, int] | None:
    g = r["intent"]["gestures"]
    return (round(g["wrong_commands"] * g["attempts"]), g["attempts"]) if g["attempts"] else None


def _obeyed(r: dict[str, Any]) -> tuple[float, int] | None:
    g = r["intent"]["gestures"]
    return (round(g["obeyed_3s"] * g["attempts"]), g["attempts"]) if g["attempts"] else None


def figures(commands: Iterable[str]) -> list[Figure]:
    """Every figure of the table, with the issue's targets; one obeyed-share row per command seen."""
    goal = lambda r: r["intent"]["goal"]  # noqa: E731
    ride = lambda r: r["intent"]["ride"]  # noqa: E731
    gest = lambda r: r["intent"]["gestures"]  # noqa: E731
    lock = lambda r: r["intent"]["lock"]  # noqa: E731
    so = lambda act, q: lambda r: goal(r)["standoff_error_m"][act][q]  # noqa: E731
    rows = [
        Figure("near_goal_loading", "near goal while loading", "share",
               lambda r: _share_of(goal(r)["near_goal_loading"]), (">=", 0.98)),
        Figure("far_goal_harvest", "far goal while harvesting", "share",
               lambda r: _share_of(goal(r)["far_goal_harvest"]), (">=", 0.99)),
        Figure("wrong_near", "wrong near goal (standing/walking)", "share",
               lambda r: _share_of(goal(r)["wrong_near"]), ("<=", 0.005), 4),
        Figure("away_from_still", "ticks moving away from a still, loading worker", "total",
               lambda r: goal(r)["away_from_still"]["loading"], ("==", 0), 0),
        Figure("away_from_still_harvest", "ticks backing off to the far goal from a still, harvesting worker",
               "total", lambda r: goal(r)["away_from_still"]["harvest"], None, 0),
        Figure("standoff_loading_median", "stand-off error loading: median [m]", "mean",
               so("loading", "median"), ("<=", 0.05)),
        Figure("standoff_loading_p95", "stand-off error loading: p95 [m]", "mean", so("loading", "p95")),
        Figure("standoff_harvest_median", "stand-off error harvesting: median [m]", "mean", so("harvest", "median")),
        Figure("standoff_harvest_p95", "stand-off error harvesting: p95 [m]", "mean", so("harvest", "p95")),
        Figure("obeyed_3s", "gestures obeyed within 3 s: all commands", "share", _obeyed),
    ]  # fmt: skip
    rows += [Figure(f"obeyed_{c}", f"  obeyed within 3 s: {c}", "share", _command(c), (">=", 0.95))
             for c in COMMANDS if c in set(commands)]  # fmt: skip
    rows += [Figure("attempts_in_view", "attempts whose arms the image held", "share", _in_view_share),
             Figure("obeyed_in_view", "  of them obeyed within 3 s: all commands", "share", _command_in_view(None))]
    rows += [Figure(f"obeyed_in_view_{c}", f"    {c}", "share", _command_in_view(c))
             for c in COMMANDS if c in set(commands)]  # fmt: skip
    rows += [
        Figure("wrong_commands", "wrong commands per attempt", "share", _wrong, ("<=", 0.01)),
        Figure("false_commands_per_10min", "false commands per 10 min", "rate",
               lambda r: (gest(r)["false_commands"], r["sim_s"] / 600.0), ("<=", 0.5), 2),
        Figure("lock_drops_per_10h", "lock drops in range per 10 h locked", "rate",
               lambda r: (lock(r)["lock_drops"], lock(r)["locked_s"] / 36000.0), ("<=", 1.0), 1),
        Figure("locked_splits", "locked-track splits", "total", lambda r: lock(r)["locked_splits"], ("==", 0), 0),
        Figure("locked_splits_healed", "  her young track merged back into the locked one (not splits)", "total",
               lambda r: lock(r).get("locked_splits_healed"), None, 0),
        Figure("identity_switches", "track identity switches", "total", lambda r: lock(r)["identity_switches"],
               None, 0),
        Figure("accel_reversals_per_s", "accel reversals per s (following)", "mean",
               lambda r: ride(r)["accel_reversals_per_s"], ("<=", 0.5), 2),
        Figure("accel_steps", "steps beyond the acceleration limit (following)", "total",
               lambda r: ride(r).get("accel_steps"), ("==", 0), 0),
        Figure("accel_steps_smoothed", "  of them the smoother's own ramp (no governor cut or ceiling)", "total",
               lambda r: ride(r).get("accel_steps_by", {}).get("smoothed", 0) if "accel_steps" in ride(r) else None,
               None, 0),
        Figure("rms_jerk", "RMS jerk [m/s³]", "mean", lambda r: ride(r)["rms_jerk"], None, 2),
        Figure("mean_dv", "mean |dv| per tick [m/s]", "mean", lambda r: ride(r)["mean_dv"]),
        Figure("reversing_still", "reversing ticks with a still worker", "total",
               lambda r: ride(r)["reversing_still"], None, 0),
        Figure("min_gap_m", "min gap to people [m]", "mean", lambda r: r["min_gap_m"], None, 2),
        Figure("collisions", "collisions", "total", lambda r: r["collisions"], ("==", 0), 0),
        Figure("collisions_robot_still", "  of them a person walking into the standing robot", "total",
               lambda r: r.get("collisions_robot_still"), None, 0),
        Figure("invariant_violations", "safety invariant violations (ticks)", "total",
               lambda r: sum(r["invariant_violations"].values()), ("==", 0), 0),
    ]  # fmt: skip
    return rows


def combine(fig: Figure, trials: list[dict[str, Any]]) -> dict[str, float | None]:
    """``fig`` over ``trials`` (finished, not crashed): see :class:`Figure` ``kind``."""
    parts = [p for p in (fig.get(t) for t in trials) if p is not None]
    if fig.kind == "share":
        return wilson(sum(k for k, _ in parts), sum(n for _, n in parts))
    if fig.kind == "rate":
        return poisson_rate(int(sum(c for c, _ in parts)), float(sum(e for _, e in parts)))
    if fig.kind == "total":
        return total(parts)
    return mean_ci(parts)


def meets(target: tuple[str, float] | None, cell: dict[str, float | None]) -> bool | None:
    """Whether the estimate meets the target (``None``: no target or no data)."""
    if target is None or cell["value"] is None:
        return None
    op, bound = target
    v = cell["value"]
    return v >= bound if op == ">=" else v <= bound if op == "<=" else v == bound


def aggregate(trials: list[dict[str, Any]], families: Iterable[str]) -> list[dict[str, Any]]:
    """Every figure over all finished trials and per family, with target and verdict."""
    ok = [t for t in trials if not t["crash"]]
    commands = {c for t in ok for c in t["intent"]["gestures"]["by_command"]}
    out = []
    for fig in figures(commands):
        cells = {"all": combine(fig, ok)}
        cells |= {fam: combine(fig, [t for t in ok if t["family"] == fam]) for fam in families}
        out.append({"key": fig.key, "label": fig.label, "kind": fig.kind, "digits": fig.digits,
                    "target": list(fig.target) if fig.target else None, "meets": meets(fig.target, cells["all"]),
                    "cells": cells})  # fmt: skip
    return out


def step_causes(trials: list[dict[str, Any]]) -> dict[str, int]:
    """Steps beyond the acceleration limit over ``trials``, by cause, most frequent first."""
    total: Counter[str] = Counter()
    for t in trials:
        total.update(t["intent"]["ride"].get("accel_steps_by", {}))
    return dict(total.most_common())


# --------------------------------------------------------------------------- output

SHORT = {"harvest_cycles": "harvest", "lock_near_far": "lock near/far", "pause_come_unlock": "pause/come",
         "navigate_return": "navigate", "estop": "e-stop", "crossing": "crossing"}  # fmt: skip


SYMBOL = {">=": "≥", "<=": "≤", "==": "="}


def _cell(row: dict[str, Any], cell: dict[str, float | None]) -> str:
    v, d = cell["value"], row["digits"]
    if v is None:
        return "-"
    if row["kind"] == "total":
        return f"{v:.0f}"
    text = f"{v:.{d}f}"
    if cell["lo"] is not None:
        text += f"\n[{cell['lo']:.{d}f}, {cell['hi']:.{d}f}]"
    if row["kind"] == "share":
        text += f" n={cell['n']}"
    elif row["kind"] == "rate":
        text += f" events={cell['n']}"
    return text


def _target(row: dict[str, Any]) -> str:
    if row["target"] is None:
        return ""
    op, bound = row["target"]
    mark = {True: " [green]✔[/]", False: " [red]✘[/]", None: " ?"}[row["meets"]]
    return f"{SYMBOL[op]} {bound:g}{mark}"


def render(rows: list[dict[str, Any]], families: list[str], title: str, console: Console) -> None:
    """The rich table: figures x (target, all, each family)."""
    table = Table(title=title, show_lines=True)
    table.add_column("figure")
    table.add_column("target", justify="right")
    for col in ("all", *families):
        table.add_column(SHORT.get(col, col), justify="right")
    for r in rows:
        table.add_row(r["label"], _target(r), *(_cell(r, r["cells"][c]) for c in ("all", *families)))
    console.print(table)


def main(argv: list[str]) -> int:
    """``agribot eval behaviour``: seeded closed-loop missions scored against the simulator's truth."""
    ap = argparse.ArgumentParser(prog="agribot eval behaviour", description=main.__doc__)
    ap.add_argument("--seeds", type=int, default=60, help="number of seeds (missions)")
    ap.add_argument("--start", type=int, default=0, help="offset of the first seed within the split")
    ap.add_argument("--split", choices=("tune", "eval"), default="eval",
                    help="tune: seeds 0-9999, for choices; eval: seeds 100000+, for reporting (default)")
    ap.add_argument("--families", default=",".join(FAMILIES), help="comma-separated scenario families")
    ap.add_argument("--oracle", action="store_true", help="oracle recognisers instead of the shipped networks")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="local worker processes")
    ap.add_argument("--ray", metavar="ADDRESS", help="run on Ray: 'local', 'auto' or a cluster address")
    ap.add_argument("--out", default="runs/behaviour", help="folder for trials.jsonl (resumed)")
    ap.add_argument("--json", help="write every figure and per-trial row to this JSON file")
    args = ap.parse_args(argv)
    families = [f for f in args.families.split(",") if f]
    unknown = [f for f in families if f not in FAMILIES]
    if unknown or not families:
        ap.error(f"unknown families {unknown}; known: {', '.join(FAMILIES)}")
    try:
        seeds = seeds_for(args.split, args.seeds, args.start)
    except ValueError as exc:
        ap.error(str(exc))
    specs = [(family_of(s, tuple(families)), s, args.oracle) for s in seeds]
    t0 = time.perf_counter()
    trials = run_trials(specs, Path(args.out), args.jobs, args.ray)
    rows = aggregate(trials, families)
    ok = [t for t in trials if not t["crash"]]
    crashes = [{"key": t["key"], "error": t["crash"]} for t in trials if t["crash"]]
    wall = [t["wall_s"] for t in ok]
    seed_text = f"{seeds[0]}-{seeds[-1]}" if seeds else "none"
    console = Console()
    if not console.is_terminal:  # a log or a pipe: wide enough for every column rather than 80 characters
        console = Console(width=210)
    recog = "oracle" if args.oracle else "neural"
    render(rows, families, f"closed-loop behaviour: {len(ok)} missions, {args.split} seeds {seed_text}, "
                           f"{recog} recognisers (95 % intervals)", console)  # fmt: skip
    counts = ", ".join(f"{SHORT[f]} {sum(t['family'] == f for t in ok)}" for f in families)
    console.print(f"split: {args.split} (seeds {seed_text}); design choices made on {TUNED_ON}")
    console.print(f"missions per family: {counts}; {sum(t['sim_s'] for t in ok) / 60:.1f} simulated min; "
                  f"wall per mission {np.mean(wall) if wall else float('nan'):.1f} s mean, "
                  f"{max(wall, default=float('nan')):.1f} s max; this call {time.perf_counter() - t0:.0f} s")
    console.print("targets are the issue's, judged on the 'all' estimate; shares: pooled ticks/attempts with "
                  "Wilson interval; per-run figures: mean ± 1.96 s/√n; rates: Garwood Poisson interval")
    causes = step_causes(ok)
    if causes:
        console.print("steps beyond the acceleration limit by cause (the governor's rule that tick, else the "
                      "ceiling that cut the smoothed command, else the smoother's own ramp): "
                      + "; ".join(f"{k} {n}" for k, n in causes.items()))
    for c in crashes:
        console.print(f"[bold red]crashed[/] {c['key']}: {c['error']}")
    if args.json:
        write_json(Path(args.json), {
            "split": args.split, "seeds": seeds, "tuned_on": TUNED_ON, "recognisers": recog,
            "families": families, "missions": len(ok), "crashes": crashes,
            "wall_s_per_mission": {"mean": float(np.mean(wall)) if wall else None, "max": max(wall, default=None)},
            "accel_steps_by": causes, "figures": rows, "trials": trials})  # fmt: skip
    return 1 if crashes else 0
