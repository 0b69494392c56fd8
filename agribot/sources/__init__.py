"""Frame sources: video files, cameras, Intel RealSense (live or recorded), ROS 2 bags.

``open_source(spec)`` picks the reader from the spec:

==========================================  ================================================
spec                                        reader
==========================================  ================================================
``clip.mp4`` (.avi .mov .mkv .webm ...)     OpenCV, colour only
``camera:0``                                OpenCV camera 0, colour only
``realsense``                               a live RealSense camera (pyrealsense2), RGB-D
``rec.bag``, ``rec.db3``, ``realsense:F``   a RealSense recording, depth aligned to colour
``bag_dir/`` (with ``metadata.yaml``)       ROS 2 bag via rosbags; also ``rosbag:DIR``
==========================================  ================================================
"""

from __future__ import annotations

from pathlib import Path

from agribot.sources.base import DEFAULT_HFOV_DEG, Frame, FrameSource, Intrinsics, SourceError
from agribot.sources.video import VIDEO_SUFFIXES, OpenCVSource

__all__ = ["DEFAULT_HFOV_DEG", "Frame", "FrameSource", "Intrinsics", "SourceError", "open_source"]


def open_source(spec: str, *, intrinsics: Intrinsics | None = None, color_topic: str | None = None,
                depth_topic: str | None = None, info_topic: str | None = None) -> FrameSource:  # fmt: skip
    """Open the source ``spec`` names (table above); raise :class:`SourceError` naming it.

    ``intrinsics`` apply to OpenCV sources (plain video knows none); RealSense and ROS 2
    bags carry their own. The topics apply to ROS 2 bags.
    """
    from agribot.sources.rosbag import RosBagSource, is_rosbag2

    spec = str(spec)
    if spec.startswith("camera:"):
        index = spec.split(":", 1)[1]
        if not index.isdigit():
            raise SourceError(f"{spec}: camera sources are camera:N with N a device index")
        return OpenCVSource(camera=int(index), intrinsics=intrinsics)
    if spec == "realsense" or spec.startswith("realsense:"):
        from agribot.sources.realsense import RealSenseSource

        return RealSenseSource(spec.split(":", 1)[1] if ":" in spec else None)
    if spec.startswith("rosbag:"):
        return RosBagSource(spec.split(":", 1)[1], color_topic, depth_topic, info_topic)
    path = Path(spec)
    if not path.exists():
        raise SourceError(f"{path}: no such file or folder")
    if is_rosbag2(path) or (path.suffix in (".db3", ".mcap") and is_rosbag2(path.parent)):
        return RosBagSource(path if path.is_dir() else path.parent, color_topic, depth_topic, info_topic)
    suffix = path.suffix.lower()
    if suffix in (".bag", ".db3"):
        from agribot.sources.realsense import RealSenseSource

        return RealSenseSource(path)
    if suffix in VIDEO_SUFFIXES:
        return OpenCVSource(path=path, intrinsics=intrinsics)
    if path.is_dir():
        raise SourceError(f"{path}: a folder that is not a ROS 2 bag (no metadata.yaml)")
    raise SourceError(f"{path}: unknown source type {suffix or '(no suffix)'}; "
                      f"video ({', '.join(sorted(VIDEO_SUFFIXES))}), .bag/.db3 (RealSense) or a ROS 2 bag folder")
