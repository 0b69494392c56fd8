"""Pose estimation on real images: backends behind one Protocol, selected by name.

Importing this package registers the shipped backends ("mediapipe", "yolo-onnx"); each imports
its heavy dependency (mediapipe, onnxruntime) only when it is built.
"""

from agribot.pose import mediapipe_backend, yolo_onnx  # noqa: F401  (registers the backends)
from agribot.pose.base import PoseBackend, PoseDetection, backend_names, build_backend, register_backend

__all__ = ["PoseBackend", "PoseDetection", "backend_names", "build_backend", "register_backend"]
