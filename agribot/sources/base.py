"""The frame-source contract: timed colour images, optionally with aligned depth.

A :class:`FrameSource` yields :class:`Frame` s in time order. Colour is BGR uint8 (H, W, 3)
as OpenCV uses it; depth, where the source has it, is float32 (H, W) in metres, aligned to
the colour image pixel for pixel (0 or NaN: no return). Intrinsics are the colour camera's
pinhole parameters in pixels (seed 000 Eq 12 uses them to deproject).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from pydantic import ValidationError

from agribot.config.robot import Camera
from agribot.core.sensing import DEFAULT_HFOV_DEG, Intrinsics  # noqa: F401 -- re-exported

#: Largest colour image side a source may deliver [px] (4K UHD is 3840 x 2160): larger
#: frames are refused when the source is opened (pose backends and memory are sized for this).
MAX_FRAME_SIDE = 4096


class SourceError(RuntimeError):
    """A source that cannot be opened or read; the message names the file or device."""


def check_frame_size(name: str, width: int, height: int) -> None:
    """Raise :class:`SourceError` naming ``name`` unless a ``width`` x ``height`` [px] frame is supported."""
    if not (0 < width <= MAX_FRAME_SIDE and 0 < height <= MAX_FRAME_SIDE):
        raise SourceError(f"{name}: {width}x{height} frames are not supported (at most "
                          f"{MAX_FRAME_SIDE}x{MAX_FRAME_SIDE}); scale the recording down")  # fmt: skip


def check_intrinsics(name: str, intr: Intrinsics) -> None:
    """Raise :class:`SourceError` naming ``name`` unless ``intr`` fits a mission ``Camera`` (the
    replay builds one from a frame's intrinsics: focal lengths 50-5000 px, principal point
    inside the image, sides up to :data:`MAX_FRAME_SIDE`)."""
    check_frame_size(name, intr.width, intr.height)
    try:
        Camera(fx=intr.fx, fy=intr.fy, cx=intr.cx, cy=intr.cy, size=(int(intr.width), int(intr.height)))
    except ValidationError as exc:
        why = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'camera'}: {e['msg']}" for e in exc.errors())
        raise SourceError(f"{name}: unusable camera intrinsics fx={intr.fx:g} fy={intr.fy:g} cx={intr.cx:g} "
                          f"cy={intr.cy:g} at {intr.width}x{intr.height} ({why})") from None  # fmt: skip


@dataclass(frozen=True)
class Frame:
    """One image of a recording or live stream.

    ``t`` [s] since the source's first frame; ``index`` counts frames read from the source
    (0-based); ``color`` (H, W, 3) uint8 BGR; ``depth`` (H, W) float32 [m] aligned to colour
    or None; ``intrinsics`` of ``color`` (None: the source does not know them); ``pose`` the
    robot's (x [m], y [m], heading [rad]) in its odometry frame when the image was taken (None:
    the source knows no robot motion; the camera is taken as static at the origin).
    """

    t: float
    index: int
    color: np.ndarray
    depth: np.ndarray | None = None
    intrinsics: Intrinsics | None = None
    pose: tuple[float, float, float] | None = None


@runtime_checkable
class FrameSource(Protocol):
    """Iterate frames in time order; ``close`` releases the file or device."""

    name: str  # what was opened (a path, ``camera:0``, ``realsense``)
    fps: float | None  # nominal frame rate [1/s], None if unknown
    has_depth: bool
    # Known once opened, so a run can be checked before it starts (None: unknown):
    frame_size: tuple[int, int] | None  # (width, height) [px] of the first colour frame
    first_intrinsics: Intrinsics | None  # what the first frame will carry (None: the source knows none)

    def __iter__(self) -> Iterator[Frame]: ...

    def close(self) -> None: ...
