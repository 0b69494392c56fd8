"""Fuzzed missions: random worlds, scripts, noise and faults; ``agribot fuzz`` counts violations.

``random_mission(seed)`` builds a valid mission from one integer: 1-3 workers whose scripts
mix walks, harvesting and gestures by the locked worker and by others at random times,
pixel/depth noise, joint dropouts, foliage occlusion, camera stalls and tick-time jitter.
Gestures go through the shipped neural LSTM (``gesture="neural"``, the default: its own
misses and false commands are the noise) or an oracle with a delay, flicker and false
positives (``"oracle"``); activity is always an oracle with delay and flicker. With neural
gestures the workers' positions are mapped into the recogniser's working range (1.5-6 m
ahead, +-2 m to the side; :func:`_bring_near`); otherwise the mission drawn for a seed is the
same either way, and with ``"oracle"`` it is the one drawn before the option existed. The safety
monitor (:mod:`agribot.control.monitor`) checks every tick; a run that raises counts as
``crash``.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from agribot.control.monitor import INVARIANTS
from agribot.core.geodesy import LocalFrame
from agribot.gestures import GESTURES
from agribot.mission import Mission
from agribot.output import write_json

ORIGIN = (39.3621, 22.9420)
SIZE = (30.0, 16.0)
GESTURE_FAMILIES = ("neural", "oracle")


def _point(rng: np.random.Generator, lo_x: float = 3.0) -> list[float]:
    return [float(rng.uniform(lo_x, SIZE[0] - 2.0)), float(rng.uniform(2.5, SIZE[1] - 2.5))]


def _script(rng: np.random.Generator, duration: float) -> list[dict[str, Any]]:
    gestures = sorted(GESTURES)
    steps: list[dict[str, Any]] = []
    t = float(rng.uniform(0.0, 3.0))
    while t < duration:
        kind = rng.random()
        if kind < 0.45:
            steps.append({"at": round(t, 1), "gesture": gestures[int(rng.integers(len(gestures)))],
                          "for": float(rng.uniform(0.8, 3.0))})  # fmt: skip
            t += 3.5
        elif kind < 0.7:
            speed = float(rng.uniform(0.3, 1.2))
            steps.append({"walk_to": _point(rng), "speed": speed})
            t += 8.0
        elif kind < 0.85:
            steps.append({"turn": "robot"})
            t += 1.0
        elif kind < 0.95:
            steps.append({"harvest": ["standing", "semi_squat", "crouch"][int(rng.integers(3))],
                          "side": "left" if rng.random() < 0.5 else "right", "for": float(rng.uniform(2, 8))})
            steps.append({"transition": {}})
            steps.append({"load": {"for": float(rng.uniform(1, 4))}})
            t += 12.0
        else:
            steps.append({"stand": float(rng.uniform(1, 4))})
            t += 3.0
    return steps


def _gesture_choice(gesture: str, oracle: dict[str, Any]) -> dict[str, Any]:
    """The mission's gesture recogniser: ``oracle`` as drawn, or the shipped neural LSTM."""
    return oracle if gesture == "oracle" else {"family": "neural"}


def random_mission(seed: int, gesture: str = "neural") -> Mission:
    """A valid random mission, the same for the same ``seed`` (and ``gesture`` family)."""
    if gesture not in GESTURE_FAMILIES:
        raise ValueError(f"gesture recogniser must be one of {GESTURE_FAMILIES}, not {gesture!r}")
    rng = np.random.default_rng([seed, 0xF022])
    duration = float(rng.uniform(25.0, 50.0))
    rows = []
    if rng.random() < 0.6:
        y = float(rng.uniform(4.0, 12.0))
        rows = [{"from": [6.0, y], "to": [26.0, y], "width": 0.8, "height": float(rng.uniform(0.8, 1.8))}]
    zones = [{"center": _point(rng), "size": [3.0, 1.5], "height": 0.8}] if rng.random() < 0.4 else []
    frame = LocalFrame(*ORIGIN)
    site = frame.to_geodetic(*_point(rng, 10.0))
    workers = []
    for i in range(int(rng.integers(1, 4))):
        x, y = _point(rng, 4.0)
        workers.append({"id": f"w{i}", "height": float(rng.uniform(1.5, 1.95)), "pose": [x, y, float(np.pi)],
                        "script": _script(rng, duration)})  # fmt: skip
    noisy = sorted(GESTURES)
    confusion = {"standing": {noisy[int(rng.integers(len(noisy)))]: float(rng.uniform(0.0, 0.02))}}
    data = {
        "name": f"fuzz_{seed}",
        "seed": int(seed),
        "duration": duration,
        "tick_jitter": float(rng.uniform(0.0, 0.2)),
        "world": {"origin": {"lat": ORIGIN[0], "lon": ORIGIN[1]}, "size": list(SIZE), "rows": rows,
                  "occlusion_zones": zones, "sites": {"site": {"lat": site[0], "lon": site[1]}}},
        "robot": {"pose": [2.0, float(rng.uniform(3.0, 13.0)), 0.0]},
        "workers": workers,
        "perception": {"pixel_sigma": float(rng.uniform(0.5, 4.0)), "depth_sigma": float(rng.uniform(0.002, 0.02)),
                       "joint_dropout": float(rng.uniform(0.0, 0.15)), "stall_rate": float(rng.uniform(0.0, 0.03)),
                       "following_point": "hips" if rng.random() < 0.5 else "hips_knees"},
        "recognisers": {
            # the oracle's numbers are drawn for both families, so the rest of the mission stays the same
            "gesture": _gesture_choice(gesture, {"family": "oracle", "delay": float(rng.uniform(0.1, 0.8)),
                                                 "flicker": float(rng.uniform(0.0, 0.05)), "confusion": confusion}),
            "activity": {"family": "oracle", "delay": float(rng.uniform(0.1, 0.8)),
                         "flicker": float(rng.uniform(0.0, 0.05))},
        },
    }  # fmt: skip
    if gesture == "neural":
        _bring_near(data)
    return Mission.model_validate(data)


NEAR_AHEAD = (1.5, 6.0)  # [m] ahead of the robot: the gesture LSTM's working range (model card: 1.2-4.5 m)
NEAR_SIDE = 2.0  # [m] either side of the robot's line


def _bring_near(data: dict[str, Any]) -> None:
    """Move every worker's start and walk targets into the neural recogniser's range, in place.

    The drawn field positions (x in [3, 28], y in [2.5, 13.5] m) are mapped linearly onto
    ``NEAR_AHEAD`` metres ahead of the robot and ``NEAR_SIDE`` metres either side of it; no
    random number is drawn, so everything else stays as drawn for the seed. Far workers would
    otherwise almost never have a gesture recognised (50 seeds: 0 commands accepted).
    """
    rx, ry = data["robot"]["pose"][0], data["robot"]["pose"][1]
    lo, hi = NEAR_AHEAD

    def near(pt: list[float]) -> list[float]:
        u = (pt[0] - 3.0) / (SIZE[0] - 5.0)
        v = (pt[1] - SIZE[1] / 2.0) / (SIZE[1] / 2.0 - 2.5)
        return [rx + lo + u * (hi - lo), min(max(ry + v * NEAR_SIDE, 1.0), SIZE[1] - 1.0)]

    for w in data["workers"]:
        w["pose"] = [*near(w["pose"][:2]), w["pose"][2]]
        for step in w["script"]:
            if "walk_to" in step:
                step["walk_to"] = near(step["walk_to"])


def run_one(seed: int, gesture: str = "neural") -> dict[str, Any]:
    """Run fuzz mission ``seed``; returns its violation counts (and ``crash`` if it raised)."""
    from agribot.runtime import MissionRunner, RunFailedError

    runner = MissionRunner(random_mission(seed, gesture))
    try:
        runner.run()
        crashed = None
    except RunFailedError as exc:
        crashed = str(exc)
    rec = runner.recorder
    accepted = sum(e["type"] == "command_accepted" for e in rec.events)
    stops = [e for e in rec.events if e["type"] == "command_accepted" and e["command"] == "emergency_stop"]
    return {"seed": seed, "violations": dict(runner.monitor.counts), "crash": crashed,
            "sim_s": runner.sim.t, "commands_accepted": accepted,
            "locked_switches": rec.locked_switches, "obeyed_from_others": rec.accepted_from_others,
            "identity_releases": sum(e["type"] == "lock_released" and "identity doubt" in e["why"] for e in rec.events),
            "estops": len(stops), "estops_from_unlocked": sum(e["worker"] != _locked_at(rec, e["t"]) for e in stops),
            "estop_latency_s": rec.latency_by_command.get("emergency_stop", [])}  # fmt: skip


def _locked_at(rec: Any, t: float) -> str:
    """Who was locked just before ``t`` [s] (the recorder's series; "" for nobody)."""
    s = rec.series
    i = max(int(np.searchsorted(s.t, t - 1e-6)) - 1, 0)
    return s.locked_worker[i] if len(s.locked_worker) else ""


def fuzz(seeds: list[int], jobs: int = 1, progress: bool = True, gesture: str = "neural") -> dict[str, Any]:
    """Run many fuzz missions; aggregate violations per invariant (ticks and missions)."""
    one = partial(run_one, gesture=gesture)
    ticks: Counter[str] = Counter()
    missions: Counter[str] = Counter()
    crashes: list[dict[str, Any]] = []
    sim = 0.0
    t0 = time.perf_counter()
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("fuzzing", total=len(seeds))
        if jobs > 1:
            with ProcessPoolExecutor(jobs) as pool:
                results = list(_progress(pool.map(one, seeds, chunksize=4), bar, task))
        else:
            results = list(_progress(map(one, seeds), bar, task))
    for r in results:
        sim += r["sim_s"]
        ticks.update(r["violations"])
        missions.update(k for k, v in r["violations"].items() if v)
        if r["crash"]:
            crashes.append({"seed": r["seed"], "error": r["crash"]})
    lat = [x for r in results for x in r["estop_latency_s"]]
    return {"missions": len(seeds), "gesture": gesture, "simulated_s": sim, "wall_s": time.perf_counter() - t0,
            "commands_accepted": sum(r["commands_accepted"] for r in results),
            "locked_switches": sum(r["locked_switches"] for r in results),
            "missions_with_locked_switch": sum(r["locked_switches"] > 0 for r in results),
            "locked_switch_seeds": [r["seed"] for r in results if r["locked_switches"]],
            "obeyed_from_others": sum(r["obeyed_from_others"] for r in results),
            "identity_releases": sum(r["identity_releases"] for r in results),
            "identity_release_seeds": [r["seed"] for r in results if r["identity_releases"]],
            "estops_obeyed": sum(r["estops"] for r in results),
            "estops_from_unlocked": sum(r["estops_from_unlocked"] for r in results),
            "estop_latency_n": len(lat),
            "estop_latency_s": {"mean": float(np.mean(lat)) if lat else None,
                                "p95": float(np.percentile(lat, 95)) if lat else None,
                                "max": float(np.max(lat)) if lat else None},
            "violation_ticks": {k: ticks.get(k, 0) for k in INVARIANTS},
            "violating_missions": {k: missions.get(k, 0) for k in INVARIANTS},
            "crashes": crashes,
            "worst_seeds": sorted((r["seed"] for r in results if r["violations"]), key=int)[:20]}  # fmt: skip


def _progress(it, bar, task):  # type: ignore[no-untyped-def]
    for x in it:
        bar.advance(task)
        yield x


def main(argv: list[str]) -> int:
    """``agribot fuzz``: run N random missions and print violations by invariant."""
    ap = argparse.ArgumentParser(prog="agribot fuzz", description=main.__doc__)
    ap.add_argument("--n", type=int, default=1000, help="number of missions")
    ap.add_argument("--start", type=int, default=0, help="first seed")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--gesture", choices=GESTURE_FAMILIES, default="neural",
                    help="gesture recogniser: the shipped LSTM (default) or the faster oracle")
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    res = fuzz(list(range(args.start, args.start + args.n)), args.jobs, gesture=args.gesture)
    table = Table(title=f"fuzzed missions: {res['missions']} ({res['simulated_s'] / 60:.0f} simulated minutes, "
                        f"{res['gesture']} gestures, {res['commands_accepted']} commands accepted, "
                        f"{res['wall_s']:.0f} s)")
    table.add_column("invariant")
    table.add_column("missions violating", justify="right")
    table.add_column("ticks violating", justify="right")
    for k in INVARIANTS:
        table.add_row(k, str(res["violating_missions"][k]), str(res["violation_ticks"][k]))
    table.add_row("crash (exception in a tick)", str(len(res["crashes"])), "-")
    Console().print(table)
    lat = res["estop_latency_s"]
    ident = Table(title="who the robot obeyed")
    ident.add_column("figure")
    ident.add_column("value", justify="right")
    ident.add_row("person behind the locked track changed", f"{res['locked_switches']} times in "
                                                             f"{res['missions_with_locked_switch']} missions")
    seeds = res["identity_release_seeds"]
    ident.add_row("locks released on identity doubt",
                  str(res["identity_releases"]) + (f" (seeds {', '.join(map(str, seeds[:10]))})" if seeds else ""))
    ident.add_row("commands obeyed from a person other than the locked worker", str(res["obeyed_from_others"]))
    ident.add_row("emergency stops obeyed (from someone not locked)",
                  f"{res['estops_obeyed']} ({res['estops_from_unlocked']})")
    if lat["mean"] is not None:
        ident.add_row("emergency stop: gesture onset -> obeyed", f"mean {lat['mean']:.2f} s, p95 {lat['p95']:.2f} s, "
                                                                  f"max {lat['max']:.2f} s")
    Console().print(ident)
    if res["worst_seeds"]:
        Console().print(f"seeds with violations (first 20): {res['worst_seeds']}")
    if args.json:
        write_json(Path(args.json), res)
    bad = sum(res["violating_missions"].values()) + len(res["crashes"]) + res["obeyed_from_others"]
    return 1 if bad else 0
