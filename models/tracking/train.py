"""Train the STS-GCN lower-limb predictor on synthetic walking: ``agribot train tracking``.

Data (``models/tracking/synth.py``): walks along furrows with speed changes and stops, and
zig-zags with sharp turns, about-turns and turns on the spot, seen by the simulated camera
from a trailing (or standing) robot, with random occlusion bursts. The input history imitates
what the fuser feeds back at run time (seed 001 Eq 1): where a joint was seen, the observation
weighted by ω (Eq 2); where it was hidden, the truth plus a random-walk error standing in for
the predictor's own drift. Targets are the true next T' frames. Each batch is rotated by a
random yaw about its anchor and mirrored left/right half of the time.

Writes ``runs/tracking/stsgcn.pt``; ``--ship`` also writes ``models/weights/tracking.pt`` and
its model card ``models/weights/tracking.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from agribot.navigation.localisation import PoseEstimate
from agribot.perception.fusion import FusionConfig, LowerLimbFuser, fusion_weight
from models.tracking.predictor import STSGCNPredictor, save_checkpoint
from models.tracking.stsgcn import STSGCN, STSGCNConfig
from models.tracking.synth import (
    KINDS,
    LIMBS,
    TICK,
    Walk,
    perceive,
    random_bursts,
    robot_to_world_frames,
    simulate_walk,
)

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "runs" / "tracking"
SHIPPED = REPO / "models" / "weights" / "tracking.pt"
MIRROR = [1, 0, 3, 2, 5, 4]  # left <-> right of the six lower-limb joints
POINT = [0, 1, 2, 3]  # hips and knees: seed 001's following point


@dataclass(frozen=True)
class TrainSpec:
    walks: int = 160  # training recordings (half furrow, half turns)
    val_walks: int = 40
    duration: float = 45.0  # [s] per recording
    epochs: int = 8  # open loop
    loop_rounds: int = 2  # closed-loop fine-tuning rounds on the fuser's own histories
    loop_epochs: int = 3
    batch: int = 512
    lr: float = 3e-3
    drift_sigma: float = 0.008  # [m per frame] random-walk error of imitated predictions
    seed: int = 0


def make_walks(n: int, seed: int, duration: float) -> list[Walk]:
    """``n`` recordings alternating between the kinds, deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    return [simulate_walk(KINDS[i % len(KINDS)], rng, duration) for i in range(n)]


def fused_history(walk: Walk, rng: np.random.Generator, drift_sigma: float,
                  burst_rate: float = 0.05) -> np.ndarray:  # fmt: skip
    """World-frame (T, 6, 4) frames [x, y, z, ω] imitating the fuser's feedback (module doc)."""
    hidden = random_bursts(len(walk), rng, rate=burst_rate, max_len=10) if burst_rate > 0 else None
    obs = perceive(walk, hidden, rng)[:, LIMBS]
    world = robot_to_world_frames(obs, walk.robot)
    w = fusion_weight(world[..., 3])
    w = np.where(np.isfinite(world[..., :3]).all(axis=-1), w, 0.0)
    err = np.zeros((6, 3))
    out = np.empty((len(walk), 6, 4))
    for k in range(len(walk)):
        seen = w[k] >= 0.5
        err = np.where(seen[:, None], 0.3 * err, err + rng.normal(0.0, drift_sigma, (6, 3)))
        pred = walk.truth[k] + err
        o = np.where(np.isfinite(world[k, :, :3]), world[k, :, :3], 0.0)
        out[k, :, :3] = w[k, :, None] * o + (1 - w[k, :, None]) * pred
        out[k, :, 3] = w[k]
    return out


def make_windows(walks: list[Walk], cfg: STSGCNConfig, rng: np.random.Generator,
                 drift_sigma: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Inputs (N, T, 6, 4) and targets (N, T', 6, 3), world frame, every tick of every walk."""
    xs, ys = [], []
    t_in, t_out = cfg.frames_in, cfg.frames_out
    for walk in walks:
        hist = fused_history(walk, rng, drift_sigma, burst_rate=float(rng.choice([0.0, 0.03, 0.08])))
        n = len(walk) - t_in - t_out + 1
        idx = np.arange(n)[:, None]
        xs.append(hist[idx + np.arange(t_in)])
        ys.append(walk.truth[idx + t_in + np.arange(t_out)])
    return np.concatenate(xs).astype(np.float32), np.concatenate(ys).astype(np.float32)


def to_network(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator | None) -> tuple[torch.Tensor, torch.Tensor]:
    """World windows -> normalised (N, 4, T, 6) inputs and (N, 3, T', 6) targets; with ``gen``,
    a random yaw about the anchor and a random left/right mirror per window."""
    anchor = 0.5 * (x[:, -1, 0, :2] + x[:, -1, 1, :2])
    x, y = x.clone(), y.clone()
    x[..., :2] -= anchor[:, None, None]
    y[..., :2] -= anchor[:, None, None]
    if gen is not None:
        n = len(x)
        th = (torch.rand(n, generator=gen) * 2 - 1) * math.pi
        c, s = torch.cos(th)[:, None, None], torch.sin(th)[:, None, None]
        for a in (x, y):
            ax, ay = a[..., 0].clone(), a[..., 1].clone()
            a[..., 0], a[..., 1] = c * ax - s * ay, s * ax + c * ay
        flip = torch.rand(n, generator=gen) < 0.5
        x[flip] = x[flip][:, :, MIRROR]
        y[flip] = y[flip][:, :, MIRROR]
        x[flip, ..., 1] *= -1
        y[flip, ..., 1] *= -1
    return x.permute(0, 3, 1, 2).contiguous(), y.permute(0, 3, 1, 2).contiguous()


def loss_fn(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean joint distance [m] over T' (first frame x3, the one the fuser uses) plus twice the
    following-point distance. Shapes (N, 3, T', 6)."""
    t_out = pred.shape[2]
    w = torch.ones(t_out)
    w[0] = 3.0
    w = w / w.sum()
    joint = torch.linalg.vector_norm(pred - target, dim=1).mean(dim=(0, 2))  # (T',)
    point = torch.linalg.vector_norm(pred[..., POINT].mean(-1) - target[..., POINT].mean(-1), dim=1).mean(0)
    return ((joint + 2.0 * point) * w).sum()


@torch.no_grad()
def validate(model: STSGCN, x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Following-point and joint errors [m] on held-out windows, at the first and last frame."""
    model.eval()
    xi, yi = to_network(torch.from_numpy(x), torch.from_numpy(y), None)
    out = torch.cat([model(xi[i:i + 4096]) for i in range(0, len(xi), 4096)])
    pe = torch.linalg.vector_norm(out[..., POINT].mean(-1) - yi[..., POINT].mean(-1), dim=1)  # (N, T')
    je = torch.linalg.vector_norm(out - yi, dim=1).mean(-1)
    hold = xi[:, :3, -1:, :]
    he = torch.linalg.vector_norm(hold[..., POINT].mean(-1) - yi[..., POINT].mean(-1), dim=1)
    return {"point_err_t1": float(pe[:, 0].mean()), "point_err_tlast": float(pe[:, -1].mean()),
            "joint_err_t1": float(je[:, 0].mean()), "joint_err_tlast": float(je[:, -1].mean()),
            "hold_point_err_t1": float(he[:, 0].mean()), "hold_point_err_tlast": float(he[:, -1].mean())}  # fmt: skip


def closed_loop_windows(model: STSGCN, walks: list[Walk], rng: np.random.Generator,
                        fusion: FusionConfig | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Histories the fuser really feeds the predictor at run time, with their true futures.

    Each walk is perceived under random occlusion bursts and run through a
    :class:`LowerLimbFuser` driven by ``model``; every full history it predicts from (world
    frame (T, 6, 4), its own earlier predictions included) is a window. Shapes as
    :func:`make_windows`.
    """
    predictor = STSGCNPredictor(model)
    cfg = model.config
    xs, ys = [], []
    for walk in walks:
        hidden = random_bursts(len(walk), rng, rate=float(rng.choice([0.03, 0.08, 0.15])), max_len=12)
        skels = perceive(walk, hidden, rng)
        fuser = LowerLimbFuser(predictor, fusion or FusionConfig(), TICK)
        for k in range(len(walk) - cfg.frames_out):
            if len(fuser.history) == cfg.frames_in:
                xs.append(np.stack(fuser.history))
                ys.append(walk.truth[k:k + cfg.frames_out])
            detected = bool((skels[k, :, 3] > 0).any())
            fuser.step(k * TICK, skels[k] if detected else None, PoseEstimate(*map(float, walk.robot[k]), 0.0))
    model.train()
    return np.asarray(xs, np.float32), np.asarray(ys, np.float32)


def fit(model: STSGCN, data: tuple[np.ndarray, np.ndarray], val: tuple[np.ndarray, np.ndarray], epochs: int,
        lr: float, batch: int, gen: torch.Generator, log, tag: str) -> list[dict]:  # type: ignore[no-untyped-def]  # fmt: skip
    """Adam + one-cycle over ``data``; keeps the epoch with the best validation t+1 point error."""
    xt, yt = torch.from_numpy(data[0]), torch.from_numpy(data[1])
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, lr, total_steps=epochs * math.ceil(len(xt) / batch))
    best, best_state, history = math.inf, None, []
    for epoch in range(epochs):
        model.train()
        perm = torch.randperm(len(xt), generator=gen)
        total = 0.0
        for i in range(0, len(perm), batch):
            b = perm[i:i + batch]
            xi, yi = to_network(xt[b], yt[b], gen)
            loss = loss_fn(model(xi), yi)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(b)
        v = validate(model, *val)
        history.append({"phase": tag, "epoch": epoch + 1, "loss": total / len(xt), **v})
        log(f"{tag} epoch {epoch + 1:2d}  loss {total / len(xt):.4f}  val point err t+1 "
            f"{v['point_err_t1'] * 100:.2f} cm  t+{model.config.frames_out} {v['point_err_tlast'] * 100:.2f} cm")
        if v["point_err_t1"] < best:
            best = v["point_err_t1"]
            best_state = {k: t.clone() for k, t in model.state_dict().items()}
    assert best_state is not None
    model.load_state_dict(best_state)
    return history


def train(spec: TrainSpec, cfg: STSGCNConfig, log=print,  # type: ignore[no-untyped-def]
          command: str = "agribot train tracking") -> tuple[STSGCN, dict]:
    """Generate data, train (open loop, then ``loop_rounds`` of closed-loop fine-tuning on the
    fuser's own histories), return (model, metadata)."""
    t0 = time.perf_counter()
    torch.manual_seed(spec.seed)
    rng = np.random.default_rng(spec.seed)
    train_walks = make_walks(spec.walks, spec.seed, spec.duration)
    val_walks = make_walks(spec.val_walks, spec.seed + 1000, spec.duration)
    x, y = make_windows(train_walks, cfg, rng, spec.drift_sigma)
    val = make_windows(val_walks, cfg, np.random.default_rng(spec.seed + 1), spec.drift_sigma)
    log(f"data: {len(x)} training windows, {len(val[0])} validation windows ({time.perf_counter() - t0:.1f} s)")
    model = STSGCN(cfg)
    gen = torch.Generator().manual_seed(spec.seed)
    history = fit(model, (x, y), val, spec.epochs, spec.lr, spec.batch, gen, log, "open-loop")
    loop_val = val
    for r in range(spec.loop_rounds):
        lx, ly = closed_loop_windows(model, train_walks, rng)
        loop_val = closed_loop_windows(model, val_walks, np.random.default_rng(spec.seed + 2 + r))
        log(f"closed loop round {r + 1}: {len(lx)} windows from the fuser's own histories")
        history += fit(model, (np.concatenate([x, lx]), np.concatenate([y, ly])), loop_val, spec.loop_epochs,
                       spec.lr / 3, spec.batch, gen, log, f"closed-loop {r + 1}")  # fmt: skip
    model.eval()
    meta = {"spec": asdict(spec), "config": cfg.to_dict(), "history": history,
            "validation": validate(model, *val), "validation_closed_loop": validate(model, *loop_val),
            "train_windows": len(x), "val_windows": len(val[0]),
            "seconds": round(time.perf_counter() - t0, 1), "date": dt.date.today().isoformat(),
            "command": command,
            "parameters": sum(p.numel() for p in model.parameters())}  # fmt: skip
    model.eval()
    return model, meta


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="agribot train tracking", description=__doc__.splitlines()[0])
    p.add_argument("--walks", type=int, default=TrainSpec.walks)
    p.add_argument("--epochs", type=int, default=TrainSpec.epochs)
    p.add_argument("--loop-rounds", type=int, default=TrainSpec.loop_rounds)
    p.add_argument("--loop-epochs", type=int, default=TrainSpec.loop_epochs)
    p.add_argument("--seed", type=int, default=TrainSpec.seed)
    p.add_argument("--frames-in", type=int, default=STSGCNConfig.frames_in)
    p.add_argument("--frames-out", type=int, default=STSGCNConfig.frames_out)
    p.add_argument("--channels", type=int, nargs="+", default=list(STSGCNConfig.channels))
    p.add_argument("--out", default=str(RUNS / "stsgcn.pt"))
    p.add_argument("--ship", action="store_true", help="also write models/weights/tracking.pt + model card")
    p.add_argument("--json", help="write the training metadata to this JSON file")
    args = p.parse_args(argv)
    torch.set_num_threads(1)  # tiny batches of a tiny model: extra threads only contend
    spec = TrainSpec(walks=args.walks, epochs=args.epochs, seed=args.seed, loop_rounds=args.loop_rounds,
                     loop_epochs=args.loop_epochs)  # fmt: skip
    cfg = STSGCNConfig(frames_in=args.frames_in, frames_out=args.frames_out, channels=tuple(args.channels))
    argv = list(sys.argv[1:] if argv is None else argv)
    model, meta = train(spec, cfg, command=" ".join(["agribot train tracking", *argv]))
    save_checkpoint(model, Path(args.out), meta)
    print(f"wrote {args.out}")
    if args.ship:
        from models.tracking.card import write_card

        save_checkpoint(model, SHIPPED, meta)
        card = write_card(SHIPPED, meta)
        print(f"wrote {SHIPPED} and {card}")
    if args.json:
        Path(args.json).write_text(json.dumps(meta, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
