"""STS-GCN lower-limb motion predictor (seed 001 §III-B; Sofianos et al.'s space-time-separable GCN).

Input: the last ``T`` fused lower-limb frames of one person, the six joints of
``agribot.skeleton.LOWER_LIMB_JOINTS`` (left hip, right hip, left knee, right knee, left ankle,
right ankle) in the robot frame (x forward, y left, z up) [m], plus each entry's fusion weight
ω (seed 001 Eq 2), so the network knows which history entries were seen and which were its
own earlier predictions. Output: the next ``T'`` frames of the same joints.

Normalisation (:func:`normalise`): x and y relative to the hip midpoint of the last input frame
(the *anchor*), z unchanged. The network is therefore translation invariant; yaw invariance is
learnt from rotation-augmented training data.

Network. Each :class:`STSGraphConv` layer mixes (i) time, with one learnt T x T adjacency per
joint, (ii) joints, with one learnt V x V adjacency per frame (the space-time *separable*
factorisation), then (iii) channels with a 1x1 convolution, followed by batch norm, PReLU and
a residual. A temporal head maps T input frames to T' output frames (time as channels). A
linear *kinematic path* -- a per-joint T -> T' map applied identically to x, y and z, so it is
exactly rotation-equivariant -- carries constant-velocity-like extrapolation; the graph branch
adds the non-linear correction (leg swing, stops, turns).

Shape: ``forward`` takes (N, 4, T, V) and returns (N, 3, T', V), both normalised.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

NUM_LIMB_JOINTS = 6


@dataclass(frozen=True)
class STSGCNConfig:
    """One model variant: frames in/out, layer widths."""

    frames_in: int = 10  # T, at the frame period below
    frames_out: int = 10  # T'
    channels: tuple[int, ...] = (32, 16, 32)  # STS-GCN layer widths before the 3-channel output layer
    in_channels: int = 4  # x, y, z, ω
    frame_period: float = 0.1  # [s] (10 Hz, the runtime tick)

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> STSGCNConfig:
        d = dict(d)
        d["channels"] = tuple(d["channels"])  # type: ignore[arg-type]
        return cls(**d)  # type: ignore[arg-type]


class STSGraphConv(nn.Module):
    """Space-time-separable graph convolution. Shape: (N, C_in, T, V) -> (N, C_out, T, V)."""

    def __init__(self, c_in: int, c_out: int, frames: int, joints: int, last: bool = False) -> None:
        super().__init__()
        eye_t = torch.eye(frames).expand(joints, frames, frames).clone()
        eye_v = torch.eye(joints).expand(frames, joints, joints).clone()
        self.a_time = nn.Parameter(eye_t + 0.01 * torch.randn(joints, frames, frames))  # (V, T, T)
        self.a_space = nn.Parameter(eye_v + 0.01 * torch.randn(frames, joints, joints))  # (T, V, V)
        self.mix = nn.Conv2d(c_in, c_out, 1)
        self.last = last
        self.norm = nn.Identity() if last else nn.BatchNorm2d(c_out)
        self.act = nn.Identity() if last else nn.PReLU()
        self.residual = c_in == c_out and not last

    def folded(self) -> torch.Tensor:
        """Time then joint mixing as one (T*V, T*V) matrix: M[(q, w), (t, v)] = A_s[q, w, v] A_t[v, q, t]."""
        t, v = self.a_space.shape[0], self.a_space.shape[1]
        return torch.einsum("qwv,vqt->qwtv", self.a_space, self.a_time).reshape(t * v, t * v)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, t, v = x.shape
        y = (x.reshape(n, c, t * v) @ self.folded().T).reshape(n, c, t, v)
        y = self.act(self.norm(self.mix(y)))
        return y + x if self.residual else y


class STSGCN(nn.Module):
    """Lower-limb predictor. Shape: (N, 4, T, V) -> (N, 3, T', V) (normalised, see module doc)."""

    def __init__(self, config: STSGCNConfig) -> None:
        super().__init__()
        self.config = config
        t, v = config.frames_in, NUM_LIMB_JOINTS
        widths = (config.in_channels, *config.channels, 3)
        self.layers = nn.ModuleList(
            STSGraphConv(a, b, t, v, last=i == len(widths) - 2)
            for i, (a, b) in enumerate(itertools.pairwise(widths))
        )
        # Temporal head: per (channel, joint), T frames -> T' frames, one hidden layer.
        self.head_in = nn.Linear(t, 2 * t)
        self.head_act = nn.PReLU()
        self.head_out = nn.Linear(2 * t, config.frames_out)
        # Kinematic path: per joint, T -> T' over x, y, z alike (rotation-equivariant).
        kin = torch.zeros(v, config.frames_out, t)
        kin[:, :, -1] = 1.0  # start from "hold the last frame"
        self.kinematic = nn.Parameter(kin)
        nn.init.zeros_(self.head_out.weight)
        nn.init.zeros_(self.head_out.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        kin = torch.einsum("nctv,vqt->ncqv", x[:, :3], self.kinematic)
        y = x
        for layer in self.layers:
            y = layer(y)
        y = y.permute(0, 1, 3, 2)  # (N, 3, V, T)
        y = self.head_out(self.head_act(self.head_in(y))).permute(0, 1, 3, 2)  # (N, 3, T', V)
        return kin + y


def anchor_of(frames: np.ndarray) -> np.ndarray:
    """Hip midpoint (x, y) [m] of the last frame of lower-limb frames (..., T, 6, >=3)."""
    return 0.5 * (frames[..., -1, 0, :2] + frames[..., -1, 1, :2])


def normalise(history: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """History (..., T, 6, 4) [x, y, z, ω] -> network input (..., 4, T, 6) and the anchor (..., 2)."""
    anchor = anchor_of(history)
    x = history.copy()
    x[..., :2] -= anchor[..., None, None, :]
    return np.moveaxis(x, -1, -3), anchor


def denormalise(output: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """Network output (..., 3, T', 6) -> joints (..., T', 6, 3) in the input's frame [m]."""
    y = np.moveaxis(output, -3, -1).copy()
    y[..., :2] += anchor[..., None, None, :]
    return y


class NumpySTSGCN:
    """The same network evaluated with NumPy matmuls for one person per call (runtime path).

    Each STS layer's time and joint adjacencies are folded into one (T*V, T*V) matrix and
    batch norm into the 1x1 convolution, so a forward pass is a handful of small matmuls
    (tens of microseconds, no torch dispatch overhead).
    """

    def __init__(self, model: STSGCN) -> None:
        model = model.eval()
        self.config = model.config
        t, v = model.config.frames_in, NUM_LIMB_JOINTS
        self.layers: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, bool]] = []
        with torch.no_grad():
            for layer in model.layers:
                at = layer.a_time.double().numpy()  # (V, Q, T)
                asp = layer.a_space.double().numpy()  # (T', W, V) over output frames
                # M[(q, w), (t, v)] = a_space[q, w, v] * a_time[v, q, t]
                m = np.einsum("qwv,vqt->qwtv", asp, at).reshape(t * v, t * v)
                w = layer.mix.weight.double().numpy()[:, :, 0, 0]
                b = layer.mix.bias.double().numpy()
                if isinstance(layer.norm, nn.BatchNorm2d):
                    bn = layer.norm
                    scale = (bn.weight / torch.sqrt(bn.running_var + bn.eps)).double().numpy()
                    w = w * scale[:, None]
                    b = (b - bn.running_mean.double().numpy()) * scale + bn.bias.double().numpy()
                slope = layer.act.weight.double().numpy() if isinstance(layer.act, nn.PReLU) else None
                self.layers.append((m.T.copy(), w, b, slope, layer.residual))
            self.h1w = model.head_in.weight.double().numpy().T.copy()
            self.h1b = model.head_in.bias.double().numpy()
            self.h_slope = model.head_act.weight.double().numpy()
            self.h2w = model.head_out.weight.double().numpy().T.copy()
            self.h2b = model.head_out.bias.double().numpy()
            kin = model.kinematic.double().numpy()  # (V, Q, T)
            self.kin = kin

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """One normalised input (4, T, V) -> output (3, T', V); or a batch (N, 4, T, V) -> (N, 3, T', V)
        (one matmul per layer for all N people, each row as if alone)."""
        if x.ndim == 4:
            return np.stack([self._kinematic(xi) for xi in x]) + self._graph(x)
        return self._kinematic(x) + self._graph(x[None])[0]

    def _kinematic(self, x: np.ndarray) -> np.ndarray:
        """Kinematic path of one input (4, T, V) -> (3, T', V)."""
        return np.einsum("ctv,vqt->cqv", x[:3], self.kin)

    def _graph(self, x: np.ndarray) -> np.ndarray:
        """Graph branch and temporal head of a batch (N, 4, T, V) -> (N, 3, T', V)."""
        n, c, t, v = x.shape
        y = x.reshape(n, c, t * v)
        for m_t, w, b, slope, residual in self.layers:
            z = w @ (y @ m_t) + b[:, None]
            if slope is not None:
                z = np.where(z >= 0.0, z, slope * z)
            y = z + y if residual else z
        y = y.reshape(n, 3, t, v).transpose(0, 1, 3, 2)  # (N, 3, V, T)
        h = y @ self.h1w + self.h1b
        h = np.where(h >= 0.0, h, self.h_slope * h)
        return (h @ self.h2w + self.h2b).transpose(0, 1, 3, 2)  # (N, 3, T', V)
