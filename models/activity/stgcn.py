"""ST-GCN (seed 000 §II-B/C, Eq 1-7) over the COCO-17 graph with (x, y, z, c) per joint.

Input batch norm over every (joint, channel), then stacked units of a spatial graph
convolution (Eq 5, one weight per partition subset) followed by a temporal convolution of
kernel ``Gamma`` (Eq 6-7), each with a residual; global average pooling over time and
joints; a linear classifier. ``forward`` returns logits; :meth:`STGCN.probabilities` the
softmax.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from models.activity.graph import adjacency_stack


@dataclass(frozen=True)
class STGCNConfig:
    """One model variant: partition strategy, unit widths and strides, temporal kernel."""

    partition: str = "arm_body_distance"
    in_channels: int = 4  # x, y, z, c (Eq 2)
    num_classes: int = 6
    channels: tuple[int, ...] = (32, 32, 64, 64)
    strides: tuple[int, ...] = (1, 1, 2, 1)
    temporal_kernel: int = 5  # Gamma, frames (at 10 Hz: 0.5 s)
    window: int = 16  # frames per input clip
    dropout: float = 0.1

    def to_dict(self) -> dict[str, object]:
        """Plain dict for checkpoints."""
        d = asdict(self)
        d["channels"], d["strides"] = list(self.channels), list(self.strides)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> STGCNConfig:
        """Inverse of :meth:`to_dict`; rejects unknown keys."""
        d = dict(d)
        d["channels"] = tuple(d["channels"])  # type: ignore[arg-type]
        d["strides"] = tuple(d["strides"])  # type: ignore[arg-type]
        return cls(**d)  # type: ignore[arg-type]


class GraphConv(nn.Module):
    """Spatial graph convolution (Eq 5): ``sum_k A_k X W_k``.

    Shape: (N, C_in, T, V) -> (N, C_out, T, V).
    """

    def __init__(self, c_in: int, c_out: int, adjacency: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("A", adjacency)  # (K, V, V), rows normalised by 1/Z
        self.k = adjacency.shape[0]
        self.conv = nn.Conv2d(c_in, c_out * self.k, kernel_size=1)
        # Learnable edge importance as in ST-GCN; starts at 1 (the plain partition).
        self.importance = nn.Parameter(torch.ones_like(adjacency))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, _, t, v = x.shape
        y = self.conv(x).view(n, self.k, -1, t, v)
        return torch.einsum("nkctj,kij->ncti", y, self.A * self.importance)


class STGCNUnit(nn.Module):
    """GCN -> BN -> ReLU -> temporal conv (Gamma x 1, stride) -> BN, plus residual, ReLU.

    Shape: (N, C_in, T, V) -> (N, C_out, T / stride, V).
    """

    def __init__(
        self,
        c_in: int,
        c_out: int,
        adjacency: torch.Tensor,
        kernel: int,
        stride: int,
        dropout: float,
        residual: bool = True,
    ) -> None:
        super().__init__()
        self.gcn = GraphConv(c_in, c_out, adjacency)
        pad = (kernel - 1) // 2
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True),
            nn.Conv2d(c_out, c_out, (kernel, 1), (stride, 1), (pad, 0)),
            nn.BatchNorm2d(c_out),
            nn.Dropout(dropout),
        )
        self.residual: nn.Module | None
        if not residual:
            self.residual = None
        elif c_in == c_out and stride == 1:
            self.residual = nn.Identity()
        else:
            self.residual = nn.Sequential(
                nn.Conv2d(c_in, c_out, kernel_size=1, stride=(stride, 1)), nn.BatchNorm2d(c_out)
            )
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.tcn(self.gcn(x))
        if self.residual is not None:
            y = y + self.residual(x)
        return self.relu(y)


class STGCN(nn.Module):
    """The recogniser network. Shape: (N, C, T, V) with C = 4, V = 17 -> logits (N, classes)."""

    def __init__(self, config: STGCNConfig) -> None:
        super().__init__()
        if len(config.channels) != len(config.strides):
            raise ValueError("channels and strides must have the same length")
        self.config = config
        adjacency = torch.from_numpy(adjacency_stack(config.partition))
        v = adjacency.shape[1]
        self.data_bn = nn.BatchNorm1d(config.in_channels * v)
        units = []
        c_in = config.in_channels
        for i, (c_out, stride) in enumerate(zip(config.channels, config.strides, strict=True)):
            units.append(
                STGCNUnit(
                    c_in,
                    c_out,
                    adjacency,
                    config.temporal_kernel,
                    stride,
                    config.dropout,
                    residual=i > 0,
                )
            )
            c_in = c_out
        self.units = nn.ModuleList(units)
        self.fc = nn.Linear(c_in, config.num_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, t, v = x.shape
        x = self.data_bn(x.permute(0, 3, 1, 2).reshape(n, v * c, t))
        x = x.view(n, v, c, t).permute(0, 2, 3, 1).contiguous()
        for unit in self.units:
            x = unit(x)
        return self.fc(x.mean(dim=(2, 3)))

    @torch.no_grad()
    def probabilities(self, x: torch.Tensor) -> torch.Tensor:
        """Softmax class probabilities. Shape: (N, C, T, V) -> (N, classes)."""
        return torch.softmax(self.forward(x), dim=1)
