"""Following-point accuracy under occlusion: ``agribot eval tracking`` (seed 001 §IV-B/C).

For each scenario the worker is simulated (``models/tracking/synth.py``) with a robot trailing
them at the far following distance (1.4 m + L/2 = 2.0 m, seed 000 Eq 15), seen through the
simulated camera; chosen lower-limb joints are hidden as foliage hides them. The following
point (midpoint of both hips and both knees, seed 001) is compared with the true one in the
robot frame (x forward, y left; seed 001's "X" is our y, its "Y" our x) for five methods:

- ``observation``: the point from the observed joints alone (``perception.following_point``);
- ``kalman``: the tracker's Kalman-smoothed observed point (no leg prediction);
- ``prediction``: the STS-GCN's one-step prediction P_pre before this tick's observation;
- ``fused``: the point of the fused pose (seed 001 Eq 1-2);
- ``fused+kalman``: the tracker with fusion, as the runtime uses it.

Scenarios: (a) walking along a furrow with speed changes and stops; (b) direction changes
(sharp turns, about-turns, turns on the spot); (c) the seed's ten-frame pattern (frames 0-1
right hip and knee hidden, 4-5 left hip and knee, 6 the whole lower body, 8-9 right knee and
both ankles), repeated every 20 frames over walks of both kinds; (d) bursts hiding the whole
lower body for 1 ... 30 frames. A frame where a method has no point counts against its
coverage, never as a zero error. Frames where the hips or knees fall outside the image (the
worker too close, or turned out of view before the robot turned) are not scored -- that is a
field-of-view failure, not the occlusion this evaluates -- and their share is reported.
``--crossing-seeds N`` also runs ``missions/crossing_workers.yaml`` N times and counts swaps
of the locked person.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from agribot.navigation.localisation import PoseEstimate
from agribot.output import write_json
from agribot.perception.fusion import FusionConfig, LowerLimbFuser
from agribot.perception.geometry import following_point
from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig, robot_to_world, world_to_robot
from models.tracking.predictor import DEFAULT_WEIGHTS, STSGCNPredictor
from models.tracking.synth import TICK, Walk, perceive, simulate_walk, truth_in_robot_frame

REPO = Path(__file__).resolve().parents[2]
METHODS = ("observation", "kalman", "prediction", "fused", "fused+kalman")
TOLERANCE = 0.1  # [m] seed 001 §IV-A
FOLLOW = 2.0  # [m] robot centre -> worker while walking (seed 000 Eq 15: 1.4 + 1.2 / 2)
#: Seed 001 §IV-C: joints hidden in each of the ten frames (rows of the six lower-limb joints:
#: 0 left hip, 1 right hip, 2 left knee, 3 right knee, 4 left ankle, 5 right ankle).
SEED_PATTERN: tuple[tuple[int, ...], ...] = ((1, 3), (1, 3), (), (), (0, 2), (0, 2), (0, 1, 2, 3, 4, 5), (),
                                             (3, 4, 5), (3, 4, 5))  # fmt: skip
PATTERN_PERIOD = 20  # frames: the pattern, then ten clear frames
BURSTS = (1, 2, 3, 5, 8, 10, 15, 20, 30)  # frames (at 10 Hz)


@dataclass
class Errors:
    """Absolute following-point errors [m] of one method over the evaluated frames."""

    dx: list[float] = field(default_factory=list)
    dy: list[float] = field(default_factory=list)
    frames: int = 0  # evaluated frames (with or without a point)

    def add(self, est: np.ndarray | None, ref: np.ndarray) -> None:
        self.frames += 1
        if est is not None:
            self.dx.append(abs(float(est[0] - ref[0])))
            self.dy.append(abs(float(est[1] - ref[1])))

    def summary(self) -> dict[str, float]:
        n = len(self.dx)
        if n == 0:
            return {"coverage": 0.0, "mean_x": math.nan, "mean_y": math.nan, "max_x": math.nan,
                    "max_y": math.nan, "within_tol": 0.0}  # fmt: skip
        dx, dy = np.asarray(self.dx), np.asarray(self.dy)
        return {"coverage": n / max(self.frames, 1), "mean_x": float(dx.mean()), "mean_y": float(dy.mean()),
                "max_x": float(dx.max()), "max_y": float(dy.max()),
                "within_tol": float(np.mean((dx <= TOLERANCE) & (dy <= TOLERANCE)))}  # fmt: skip


def _anchor(skel: np.ndarray, point: np.ndarray | None) -> np.ndarray | None:
    """Association anchor as agribot/runtime.py builds it (robot-frame x, y)."""
    if point is not None:
        return point[:2]
    vis = skel[skel[:, 3] >= 0.3, :2]
    return vis.mean(axis=0) if len(vis) else None


@dataclass
class Trace:
    """Per-frame following points of every method on one walk (robot frame, NaN = none)."""

    ref: np.ndarray  # (T, 3)
    points: dict[str, np.ndarray]  # method -> (T, 2)


def run_methods(walk: Walk, skeletons: np.ndarray, predictor: STSGCNPredictor,
                fusion: FusionConfig | None = None, tracking: TrackerConfig | None = None) -> Trace:  # fmt: skip
    """Run every method over one perceived walk (``skeletons`` (T, 17, 4) robot frame)."""
    fusion = fusion or FusionConfig()
    tracking = tracking or TrackerConfig()
    n = len(walk)
    ref = truth_in_robot_frame(walk)[:, :4].mean(axis=1)
    pts = {m: np.full((n, 2), np.nan) for m in METHODS}
    fuser = LowerLimbFuser(predictor, fusion, TICK)
    plain = PersonTracker(tracking, TICK)
    fused_tr = PersonTracker(tracking, TICK, lambda: LowerLimbFuser(predictor, fusion, TICK))
    for k in range(n):
        t = k * TICK
        pose = PoseEstimate(float(walk.robot[k, 0]), float(walk.robot[k, 1]), float(walk.robot[k, 2]), 0.0)
        skel = skeletons[k]
        detected = bool((skel[:, 3] > 0).any())
        point = following_point(skel, "hips_knees") if detected else None
        if point is not None:
            pts["observation"][k] = point[:2]
        fp = fuser.step(t, skel if detected else None, pose)
        if fp.point is not None:
            pts["fused"][k] = fp.point[:2]
        if fp.predicted_point is not None:
            pts["prediction"][k] = fp.predicted_point[:2]
        anchor = _anchor(skel, point) if detected else None
        obs = [] if anchor is None else [Observation(skel, point, robot_to_world(anchor, pose), 0)]
        for name, tracker in (("kalman", plain), ("fused+kalman", fused_tr)):
            tracker.update(t, obs, lambda xy: True, pose)
            best = max(tracker.tracks.values(), key=lambda tr: tr.hits, default=None)
            if best is not None and tracker.target_ok(best.id, t):
                pts[name][k] = world_to_robot(best.position, pose)
    return Trace(ref, pts)


def pattern_mask(n: int, pattern: tuple[tuple[int, ...], ...] = SEED_PATTERN, start: int = 20,
                 period: int = PATTERN_PERIOD) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(n, 6) hidden mask repeating ``pattern`` every ``period`` frames from ``start``, and
    (n,) the index within the pattern (-1 outside it)."""
    mask = np.zeros((n, 6), dtype=bool)
    pos = np.full(n, -1)
    for s in range(start, n - len(pattern), period):
        for i, joints in enumerate(pattern):
            mask[s + i, list(joints)] = True
            pos[s + i] = i
    return mask, pos


def burst_mask(n: int, length: int, start: int = 20, gap: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """(n, 6) mask hiding the whole lower body for ``length`` frames every ``length + gap``
    frames, and (n,) the frame's index inside its burst (-1 outside)."""
    mask = np.zeros((n, 6), dtype=bool)
    pos = np.full(n, -1)
    for s in range(start, n - length, length + gap):
        mask[s:s + length] = True
        pos[s:s + length] = np.arange(length)
    return mask, pos


def _accumulate(errs: dict[str, Errors], trace: Trace, frames: np.ndarray, walk: Walk,
                skipped: list[int]) -> None:  # fmt: skip
    inside = walk.in_image()
    skipped[0] += int((~inside[frames]).sum())
    skipped[1] += len(frames)
    frames = frames[inside[frames]]
    for m in METHODS:
        for k in frames:
            p = trace.points[m][k]
            errs[m].add(p if np.isfinite(p).all() else None, trace.ref[k])


@dataclass(frozen=True)
class EvalSpec:
    walks: int = 8  # per scenario
    duration: float = 40.0  # [s] per walk
    seed: int = 500  # disjoint from training seeds (0..) and validation (1000..)
    warmup: int = 10  # frames skipped at the start of each walk


def evaluate(predictor: STSGCNPredictor, spec: EvalSpec | None = None,
             fusion: FusionConfig | None = None, tracking: TrackerConfig | None = None) -> dict:  # fmt: skip
    """Scenarios (a)-(d) -> {scenario: {method: summary}} plus traces for the figure."""
    spec = spec or EvalSpec()
    rng = np.random.default_rng(spec.seed)
    walks = {kind: [simulate_walk(kind, rng, spec.duration, follow=FOLLOW, static_robot=False)
                    for _ in range(spec.walks)] for kind in ("furrow", "turns")}  # fmt: skip
    out: dict = {"scenarios": {}, "bursts": {}, "example": None, "out_of_image": {}}
    for name, kind in (("a_walking", "furrow"), ("b_direction_changes", "turns")):
        errs = {m: Errors() for m in METHODS}
        skipped = [0, 0]
        for w in walks[kind]:
            tr = run_methods(w, perceive(w, None, rng), predictor, fusion, tracking)
            _accumulate(errs, tr, np.arange(spec.warmup, len(w)), w, skipped)
        out["scenarios"][name] = {m: e.summary() for m, e in errs.items()}
        out["out_of_image"][name] = skipped[0] / max(skipped[1], 1)
    errs = {m: Errors() for m in METHODS}
    by_kind = {kind: {m: Errors() for m in METHODS} for kind in walks}
    skipped = [0, 0]
    for i, w in enumerate(walks["furrow"] + walks["turns"]):
        mask, pos = pattern_mask(len(w))
        tr = run_methods(w, perceive(w, mask, rng), predictor, fusion, tracking)
        _accumulate(errs, tr, np.nonzero(pos >= 0)[0], w, skipped)
        _accumulate(by_kind[w.kind], tr, np.nonzero(pos >= 0)[0], w, [0, 0])
        if i == 0:
            first = int(np.nonzero(pos == 0)[0][2])
            out["example"] = {"frames": list(range(first - 5, first + 15)), "pattern_start": first,
                              "ref": tr.ref[first - 5:first + 15, :2].tolist(),
                              "points": {m: tr.points[m][first - 5:first + 15].tolist() for m in METHODS}}  # fmt: skip
    out["scenarios"]["c_seed_pattern"] = {m: e.summary() for m, e in errs.items()}
    out["out_of_image"]["c_seed_pattern"] = skipped[0] / max(skipped[1], 1)
    for kind, per in by_kind.items():  # the same frames, split by walk kind
        out["scenarios"][f"c_seed_pattern_{kind}"] = {m: e.summary() for m, e in per.items()}
    for length in BURSTS:
        errs = {m: Errors() for m in METHODS}
        skipped = [0, 0]
        for w in walks["furrow"][: max(2, spec.walks // 2)] + walks["turns"][: max(2, spec.walks // 2)]:
            mask, pos = burst_mask(len(w), length)
            tr = run_methods(w, perceive(w, mask, rng), predictor, fusion, tracking)
            _accumulate(errs, tr, np.nonzero(pos >= 0)[0], w, skipped)
        out["bursts"][length] = {m: e.summary() for m, e in errs.items()}
    return out


def targets(result: dict) -> list[tuple[str, float, float, bool]]:
    """(target, measured, bound, met) for the issue's targets on the runtime method."""
    sc = result["scenarios"]
    a, c = sc["a_walking"]["fused+kalman"], sc["c_seed_pattern"]["fused+kalman"]
    fa, fc = sc["a_walking"]["fused"], sc["c_seed_pattern"]["fused"]
    rows = [("(a) walking mean |x| fused", fa["mean_x"], 0.02), ("(a) walking mean |y| fused", fa["mean_y"], 0.02),
            ("(a) walking mean |x| fused+kalman", a["mean_x"], 0.02),
            ("(a) walking mean |y| fused+kalman", a["mean_y"], 0.02),
            ("(c) seed pattern max |x| fused", fc["max_x"], 0.05),
            ("(c) seed pattern max |y| fused", fc["max_y"], 0.05),
            ("(c) seed pattern max |x| fused+kalman", c["max_x"], 0.05),
            ("(c) seed pattern max |y| fused+kalman", c["max_y"], 0.05)]  # fmt: skip
    for key in ("a_walking", "b_direction_changes", "c_seed_pattern"):
        s = sc[key]["fused"]
        rows.append((f"{key} fused max error (0.1 m tolerance)", max(s["max_x"], s["max_y"]), TOLERANCE))
    return [(name, v, bound, bool(v <= bound)) for name, v, bound in rows]


def print_tables(result: dict, console: Console) -> None:
    for key, per in result["scenarios"].items():
        share = result["out_of_image"].get(key, 0.0) * 100
        t = Table(title=f"following point error, {key} (robot frame: x forward, y left) [m]; "
                        f"{share:.1f} % of frames out of the image, not scored")
        for col in ("method", "mean |x|", "mean |y|", "max |x|", "max |y|", "coverage", "≤ 0.1 m"):
            t.add_column(col, justify="right" if col != "method" else "left")
        for m, s in per.items():
            t.add_row(m, f"{s['mean_x']:.4f}", f"{s['mean_y']:.4f}", f"{s['max_x']:.4f}", f"{s['max_y']:.4f}",
                      f"{s['coverage'] * 100:.1f} %", f"{s['within_tol'] * 100:.1f} %")  # fmt: skip
        console.print(t)
    t = Table(title="(d) whole-lower-body bursts: max error inside the burst [m] / share within 0.1 m / coverage")
    t.add_column("burst [frames]", justify="right")
    for m in METHODS:
        t.add_column(m, justify="right")
    for length, per in result["bursts"].items():
        t.add_row(str(length), *(f"{max(s['max_x'], s['max_y']):.3f} / {s['within_tol'] * 100:.0f} % / "
                                 f"{s['coverage'] * 100:.0f} %" for s in per.values()))  # fmt: skip
    console.print(t)
    t = Table(title="targets")
    for col in ("target", "measured", "bound", "met"):
        t.add_column(col)
    for name, v, bound, ok in targets(result):
        t.add_row(name, f"{v:.4f}", f"≤ {bound:g}", "yes" if ok else "[red]NO[/]")
    console.print(t)


def plot(result: dict, path: Path) -> Path:
    """Seed 001 Fig. 12-13 style: x and y of the following point over the seed pattern."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex = result["example"]
    frames = np.asarray(ex["frames"]) - ex["pattern_start"]
    ref = np.asarray(ex["ref"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    styles = {"observation": ("x", "tab:orange"), "prediction": ("^", "tab:purple"), "fused": ("o", "tab:green"),
              "fused+kalman": ("s", "tab:blue")}  # fmt: skip
    for ax, dim, label in ((axes[0], 1, "lateral y [m] (seed 001 X)"), (axes[1], 0, "forward x [m] (seed 001 Y)")):
        ax.axvspan(-0.5, 9.5, color="0.92")
        ax.plot(frames, ref[:, dim], "k-", lw=2, label="reference (truth)")
        for m, (mk, col) in styles.items():
            p = np.asarray(ex["points"][m], dtype=float)
            ax.plot(frames, p[:, dim], marker=mk, color=col, lw=1, label=m)
        ax.set_xlabel("frame (0-9: seed 001 occlusion pattern)")
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    ax = axes[2]
    lengths = list(result["bursts"])
    for m in ("kalman", "prediction", "fused", "fused+kalman"):
        ax.plot(lengths, [max(result["bursts"][k][m]["max_x"], result["bursts"][k][m]["max_y"]) for k in lengths],
                marker="o", label=m)  # fmt: skip
    ax.axhline(TOLERANCE, color="r", ls="--", label="0.1 m tolerance")
    ax.set_xlabel("whole-lower-body burst [frames at 10 Hz]")
    ax.set_ylabel("max error inside bursts [m]")
    ax.set_ylim(0, 0.4)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def crossing_swaps(seeds: int, path: Path | None = None) -> dict:
    """Run the crossing mission for ``seeds`` seeds; count swaps of the locked person."""
    from agribot.mission import load_mission
    from agribot.report.expectations import check_all, metrics
    from agribot.runtime import MissionRunner

    mission = load_mission(path or REPO / "missions" / "crossing_workers.yaml")
    rows = []
    for seed in range(seeds):
        rec = MissionRunner(mission.model_copy(update={"seed": seed})).run()
        f = metrics(rec)
        rows.append({"seed": seed, "identity_switches": f["identity_switches"],
                     "locked_switches": f["locked_switches"],
                     "passed": all(c.passed for c in check_all(rec))})  # fmt: skip
    return {"runs": rows, "locked_swaps": sum(r["locked_switches"] for r in rows),
            "identity_switches": sum(r["identity_switches"] for r in rows),
            "passed": sum(r["passed"] for r in rows)}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="agribot eval tracking", description=__doc__.splitlines()[0])
    p.add_argument("--weights", default=str(DEFAULT_WEIGHTS))
    p.add_argument("--walks", type=int, default=EvalSpec.walks, help="walks per scenario")
    p.add_argument("--duration", type=float, default=EvalSpec.duration)
    p.add_argument("--seed", type=int, default=EvalSpec.seed)
    p.add_argument("--max-bridge", type=float, default=FusionConfig.max_bridge, help="[s] fuser bridging limit")
    p.add_argument("--crossing-seeds", type=int, default=0, help="also run the crossing mission this many seeds")
    p.add_argument("--plot", default=str(REPO / "runs" / "tracking" / "eval_tracking.png"))
    p.add_argument("--json", help="write all figures to this JSON file")
    p.add_argument("--card", action="store_true", help="rewrite the weights' model card with these figures")
    args = p.parse_args(argv)
    console = Console()
    predictor = STSGCNPredictor.from_file(args.weights)
    spec = EvalSpec(walks=args.walks, duration=args.duration, seed=args.seed)
    result = evaluate(predictor, spec, FusionConfig(max_bridge=args.max_bridge))
    result["targets"] = [{"target": n, "measured": v, "bound": b, "met": ok} for n, v, b, ok in targets(result)]
    print_tables(result, console)
    png = plot(result, Path(args.plot))
    console.print(f"figure: {png}")
    if args.crossing_seeds > 0:
        cross = crossing_swaps(args.crossing_seeds)
        result["crossing"] = cross
        t = Table(title=f"crossing_workers over {args.crossing_seeds} seeds")
        for col in ("locked-person swaps", "identity switches (all tracks)", "missions passed"):
            t.add_column(col, justify="right")
        t.add_row(str(cross["locked_swaps"]), str(cross["identity_switches"]),
                  f"{cross['passed']}/{args.crossing_seeds}")  # fmt: skip
        console.print(t)
    if args.card:
        from models.tracking.card import write_card
        from models.tracking.predictor import load_checkpoint

        _, ckpt = load_checkpoint(args.weights)
        console.print(f"model card: {write_card(Path(args.weights), ckpt['meta'], result)}")
    if args.json:
        write_json(Path(args.json), result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
