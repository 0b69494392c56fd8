"""The model card ``models/weights/tracking.md`` written beside the shipped weights."""

from __future__ import annotations

from pathlib import Path


def write_card(weights: Path, meta: dict, evaluation: dict | None = None) -> Path:
    """Write ``<weights>.md`` from the training metadata (and an evaluation, when given)."""
    cfg, spec, val = meta["config"], meta["spec"], meta["validation"]
    lines = [
        "# Tracking predictor: STS-GCN over the six lower-limb joints",
        "",
        "Seed 001's lower-limb motion predictor, used by `agribot.perception.fusion.LowerLimbFuser`",
        "(`perception.leg_prediction: true`) to carry a worker's legs through crop occlusion: each",
        "tick the one-step prediction P_pre is fused with the observation per joint,",
        "P_est = ω P_obs + (1 - ω) P_pre, ω = 1 / (1 + e^(-20 (c - 0.65))) (seed 001 Eq 1-2), and the",
        "fused pose is the next prediction's history.",
        "",
        f"- Input: the last T = {cfg['frames_in']} fused frames at {1 / cfg['frame_period']:.0f} Hz of left/right hip,",
        "  knee, ankle in the current robot frame (x forward, y left, z up) with each entry's ω;",
        "  x, y relative to the last frame's hip midpoint. Output: the next",
        f"  T' = {cfg['frames_out']} frames of the same joints.",
        f"- Network: {len(cfg['channels']) + 1} space-time-separable graph convolutions (learnt per-joint",
        f"  T x T and per-frame V x V adjacencies, 1x1 channel mixing), widths {cfg['channels']} -> 3,",
        "  batch norm, PReLU, residuals; a temporal head T -> T'; plus a linear rotation-equivariant",
        f"  kinematic path. {meta['parameters']} parameters. Runs as NumPy matmuls at run time.",
        "",
        "## How it was trained",
        "",
        f"- Command: `{meta['command'].strip()}` (date {meta['date']}, seed {spec['seed']}, CPU, one thread,",
        f"  {meta['seconds']:.0f} s including data generation).",
        f"- Data: synthetic only (`models/tracking/synth.py`): {spec['walks']} recordings of",
        f"  {spec['duration']:.0f} s at 10 Hz ({meta['train_windows']} windows), half walking along a furrow with",
        "  speed changes (0.3-1.3 m/s) and stops, half zig-zags with 30-180 deg turns, about-turns",
        "  and turns on the spot; simulated workers (`agribot/sim/worker.py`, body/gait of",
        "  `agribot/core/body.py`, `agribot/sim/locomotion.py`) seen by the simulated RGB-D camera and pose",
        "  estimator (`agribot/sim/camera.py`) from a robot trailing at 1.6-3.0 m (10 % standing",
        "  still), random camera height/pitch; random occlusion bursts hide joints as foliage does.",
        "  Hidden history entries imitate the fuser's feedback: the truth plus a random-walk",
        f"  error ({spec['drift_sigma'] * 100:.1f} cm per frame); targets are the true future joints.",
        f"- Adam, one-cycle lr {spec['lr']}, {spec['epochs']} open-loop epochs, batch {spec['batch']}; then",
        f"  {spec['loop_rounds']} closed-loop rounds: the training walks are run through the real",
        "  `LowerLimbFuser` with the current model under random occlusion bursts, and the histories",
        "  it actually predicts from (its own earlier predictions included) are added to the data",
        f"  for {spec['loop_epochs']} more epochs at lr / 3 (without this, the model drifts when fed its own",
        "  output). Each batch rotated by a random yaw and mirrored left/right half of the time; best",
        "  epoch on validation kept. Loss: mean joint distance (first frame x3) + 2 x point distance.",
        "",
        f"## Validation (held-out synthetic recordings, {meta['val_windows']} windows)",
        "",
        "| following point (hips + knees midpoint) error | t+1 | t+T' |",
        "|---|---|---|",
        f"| STS-GCN | {val['point_err_t1'] * 100:.2f} cm | {val['point_err_tlast'] * 100:.2f} cm |",
        f"| hold the last frame | {val['hold_point_err_t1'] * 100:.2f} cm | "
        f"{val['hold_point_err_tlast'] * 100:.2f} cm |",
        f"| STS-GCN, closed-loop histories (occlusion bursts) | "
        f"{meta['validation_closed_loop']['point_err_t1'] * 100:.2f} cm | "
        f"{meta['validation_closed_loop']['point_err_tlast'] * 100:.2f} cm |",
        "",
        "Errors are against the true joints; the history itself is noisy (depth noise grows with",
        "distance squared), so part of the t+1 error is the input's own noise.",
    ]
    if evaluation is not None:
        lines += ["", "## Following point in the tracker (`agribot eval tracking`)", ""]
        lines += evaluation_lines(evaluation)
    lines += [
        "",
        "## Limits",
        "",
        "- Synthetic walking only: no harvesting postures, no real recordings (seed 001 trained on",
        "  about 1,400 real frames). Direction changes cannot be foreseen by any predictor; the fusion",
        "  recovers as soon as joints are seen again (scenario b), and a whole-lower-body gap longer",
        "  than the fuser's `max_bridge` makes the target lost (the robot stops) rather than guessed.",
    ]
    path = weights.with_suffix(".md")
    path.write_text("\n".join(lines) + "\n")
    return path


def evaluation_lines(result: dict) -> list[str]:
    """Markdown table rows of an ``evaluate()`` result."""
    out = ["Robot frame, x forward, y left [m] (seed 001's X is our y, its Y our x); the following",
           "point is the midpoint of both hips and both knees; worker 2.0 m ahead of the robot.", "",
           "| scenario | method | mean abs x | mean abs y | max abs x | max abs y | coverage |",
           "|---|---|---|---|---|---|---|"]  # fmt: skip
    for key, per in result["scenarios"].items():
        for m, s in per.items():
            out.append(f"| {key} | {m} | {s['mean_x']:.4f} | {s['mean_y']:.4f} | {s['max_x']:.4f} | "
                       f"{s['max_y']:.4f} | {s['coverage'] * 100:.1f} % |")  # fmt: skip
    out += ["", "Whole-lower-body bursts: largest error inside the burst [m] / coverage (no point = lost):", "",
            "| burst [frames] | " + " | ".join(next(iter(result["bursts"].values()))) + " |",
            "|---" * (1 + len(next(iter(result["bursts"].values())))) + "|"]  # fmt: skip
    for length, per in result["bursts"].items():
        cells = [f"{max(v['max_x'], v['max_y']):.3f} / {v['coverage'] * 100:.0f} %" for v in per.values()]
        out.append(f"| {length} | " + " | ".join(cells) + " |")
    if "targets" in result:
        out += ["", "| target | measured | bound | met |", "|---|---|---|---|"]
        out += [f"| {t['target']} | {t['measured']:.4f} | {t['bound']:g} | {'yes' if t['met'] else 'NO'} |"
                for t in result["targets"]]  # fmt: skip
    return out
