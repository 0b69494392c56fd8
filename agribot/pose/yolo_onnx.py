"""A user-supplied YOLO-pose ONNX model (YOLOv8/11-pose layout) run with onnxruntime, as ``"yolo-onnx"``.

Multi-person, COCO-17. No weights ship with agribot (the Ultralytics weights are AGPL-3.0); the
user exports one and passes its path, e.g. ``yolo export model=yolov8n-pose.pt format=onnx``.

The raw output is (1, 56, N) or its transpose (1, N, 56): per candidate ``cx, cy, w, h`` [px in
the letterboxed input], the person score in [0, 1] and 17 x (x, y, confidence). Candidates above
the score threshold go through non-maximum suppression, then the letterbox is undone.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from agribot.pose.base import PoseDetection, register_backend

NUM_KEYPOINTS = 17
ROW = 5 + 3 * NUM_KEYPOINTS  # cx, cy, w, h, score, 17 x (x, y, conf) = 56
PAD_VALUE = 114  # Ultralytics' letterbox grey

INSTALL_HINT = "the 'yolo-onnx' pose backend needs onnxruntime: pip install \"agribot[onnx]\""


@dataclass(frozen=True)
class Letterbox:
    """How an image was fitted into the model input: scaled by (sx, sy), then shifted by (left, top) [px].

    Image pixel (u, v) sits at input pixel (u sx + left, v sy + top).
    """

    sx: float
    sy: float
    left: int
    top: int

    def to_image(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Input-pixel coordinates -> image pixels: u = (x - left) / sx, v = (y - top) / sy."""
        return (x - self.left) / self.sx, (y - self.top) / self.sy


def letterbox(image: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, Letterbox]:
    """Fit ``image`` (H, W, 3) into ``size`` = (height, width) keeping its aspect ratio, grey-padded.

    The scale is r = min(height / H, width / W); the resized image is centred.
    Returns the (height, width, 3) uint8 canvas and the mapping back.
    """
    in_h, in_w = size
    h, w = image.shape[:2]
    r = min(in_h / h, in_w / w)
    new_w, new_h = max(1, round(w * r)), max(1, round(h * r))
    left, top = (in_w - new_w) // 2, (in_h - new_h) // 2
    canvas = np.full((in_h, in_w, 3), PAD_VALUE, dtype=np.uint8)
    resized = image if (new_w, new_h) == (w, h) else cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    canvas[top : top + new_h, left : left + new_w] = resized
    return canvas, Letterbox(sx=new_w / w, sy=new_h / h, left=left, top=top)


def candidates_from_output(raw: np.ndarray) -> np.ndarray:
    """A raw output (1, 56, N) or (1, N, 56) -> (N, 56) rows; anything else is a ValueError.

    When both trailing axes are 56 the Ultralytics layout (1, 56, N) is assumed.
    """
    if raw.ndim != 3 or raw.shape[0] != 1 or ROW not in raw.shape[1:]:
        raise ValueError(f"expected a YOLO-pose output of shape (1, {ROW}, N) or (1, N, {ROW}), got {tuple(raw.shape)}")
    rows = raw[0].T if raw.shape[1] == ROW else raw[0]
    return np.asarray(rows, dtype=np.float64)


def decode(
    rows: np.ndarray, box: Letterbox, score_threshold: float, iou_threshold: float, max_detections: int
) -> list[PoseDetection]:
    """Candidate rows (N, 56) in input pixels -> detections in image pixels, best score first.

    Score gate, then class-agnostic NMS on the input-pixel boxes (cv2.dnn.NMSBoxes), then the
    letterbox is undone for the keypoints.
    """
    keep = rows[:, 4] >= score_threshold
    rows = rows[keep]
    if len(rows) == 0:
        return []
    cx, cy, bw, bh = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    boxes = np.stack([cx - bw / 2, cy - bh / 2, bw, bh], axis=1)
    picked = cv2.dnn.NMSBoxes(boxes.tolist(), rows[:, 4].tolist(), score_threshold, iou_threshold)
    order = sorted((int(i) for i in np.asarray(picked).reshape(-1)), key=lambda i: -rows[i, 4])
    out = []
    for i in order[:max_detections]:
        kp = rows[i, 5:].reshape(NUM_KEYPOINTS, 3)
        u, v = box.to_image(kp[:, 0], kp[:, 1])
        keypoints = np.stack([u, v, np.clip(kp[:, 2], 0.0, 1.0)], axis=1)
        out.append(PoseDetection(keypoints=keypoints, score=float(rows[i, 4])))
    return out


@dataclass(frozen=True)
class YoloOnnxConfig:
    """Options of the YOLO-pose ONNX backend.

    ``model``: path to the .onnx file (required). ``score_threshold``: minimum person score;
    ``iou_threshold``: NMS overlap above which the weaker box is dropped; ``input_size``:
    (height, width) [px] when the model's input shape is dynamic; ``threads``: onnxruntime
    intra-op threads (1 = one core).
    """

    model: str | Path
    score_threshold: float = 0.25
    iou_threshold: float = 0.45
    max_detections: int = 20
    input_size: tuple[int, int] = (640, 640)
    threads: int = 1

    def __post_init__(self) -> None:
        for name in ("score_threshold", "iou_threshold"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1]")
        if self.max_detections < 1 or self.threads < 1:
            raise ValueError("max_detections and threads must be at least 1")


class YoloOnnxPose:
    """Runs a YOLO-pose ONNX model on BGR images; one :class:`PoseDetection` per person found."""

    name = "yolo-onnx"

    def __init__(self, config: YoloOnnxConfig) -> None:
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise ImportError(INSTALL_HINT) from exc
        path = Path(config.model)
        if not path.is_file():
            raise FileNotFoundError(f"yolo-onnx: no model file at {path}")
        self.config = config
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = config.threads
        opts.inter_op_num_threads = 1
        try:
            self._session = ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for unreadable graphs
            raise ValueError(f"yolo-onnx: {path} is not a loadable ONNX model: {exc}") from exc
        inp = self._session.get_inputs()[0]
        if len(inp.shape) != 4 or (isinstance(inp.shape[1], int) and inp.shape[1] != 3):
            raise ValueError(f"yolo-onnx: expected an image input (1, 3, H, W), got {inp.shape}")
        self._input_name = inp.name
        self._dtype = np.float16 if inp.type == "tensor(float16)" else np.float32
        h, w = inp.shape[2], inp.shape[3]
        self._size = (h, w) if isinstance(h, int) and isinstance(w, int) else tuple(config.input_size)
        out = self._session.get_outputs()[0].shape
        if len(out) != 3 or all(isinstance(d, int) and d != ROW for d in out[1:]):
            raise ValueError(f"yolo-onnx: expected an output of shape (1, {ROW}, N) or (1, N, {ROW}), got {out}")

    @property
    def input_hw(self) -> tuple[int, int]:
        """The network's input (height, width) [px]: the model's own for a fixed-shape model, else ``input_size``."""
        return (int(self._size[0]), int(self._size[1]))

    def estimate(self, image: np.ndarray) -> list[PoseDetection]:
        """``image`` (H, W, 3) uint8 BGR -> the people found, best score first, u, v in image pixels."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 BGR image, got {image.shape} {image.dtype}")
        canvas, box = letterbox(image, self._size)
        blob = cv2.cvtColor(canvas, cv2.COLOR_BGR2RGB).transpose(2, 0, 1)[None].astype(np.float32) / 255.0
        raw = self._session.run(None, {self._input_name: blob.astype(self._dtype)})[0]
        c = self.config
        return decode(candidates_from_output(raw), box, c.score_threshold, c.iou_threshold, c.max_detections)

    def close(self) -> None:
        self._session = None


@register_backend("yolo-onnx")
def build_yolo_onnx(**options: Any) -> YoloOnnxPose:
    """Factory: ``build_backend("yolo-onnx", model="yolov8n-pose.onnx", score_threshold=0.3)``."""
    if "model" not in options:
        raise ValueError(
            "the 'yolo-onnx' pose backend needs model=PATH to a YOLO-pose ONNX file "
            "(e.g. exported with 'yolo export model=yolov8n-pose.pt format=onnx'); agribot ships no weights"
        )
    return YoloOnnxPose(YoloOnnxConfig(**options))
