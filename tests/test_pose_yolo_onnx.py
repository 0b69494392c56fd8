"""The 'yolo-onnx' backend against small ONNX graphs whose detections are known by hand.

The test model outputs fixed YOLO-pose candidates (in 320x320 input pixels) plus one
candidate whose score is the mean of the input's red channel, so the letterbox un-mapping,
the score and IoU thresholds, NMS, the colour order and the normalisation are all checked
against positions and scores computed here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
from onnx import TensorProto, helper  # noqa: E402

from agribot.pose import PoseBackend, build_backend  # noqa: E402
from agribot.pose.yolo_onnx import PAD_VALUE, ROW, letterbox  # noqa: E402

SIZE = 320  # model input height = width [px]
J = np.arange(17)


def candidate(cx: float, cy: float, w: float, h: float, score: float) -> np.ndarray:
    """One raw row: the box, the score and keypoints j at (cx - 20 + 2j, cy - 50 + 6j), conf 0.5 + j/40."""
    kp = np.stack([cx - 20 + 2 * J, cy - 50 + 6 * J, 0.5 + J / 40], axis=1)
    return np.concatenate([[cx, cy, w, h, score], kp.reshape(-1)])


# Rows in input pixels. B overlaps A with IoU 56/64 = 0.875; D is below the default score gate;
# RED's score is 0 plus the mean red value of the letterboxed input.
A = candidate(100, 120, 60, 120, 0.9)
B = candidate(104, 120, 60, 120, 0.8)
C = candidate(250, 200, 50, 100, 0.7)
D = candidate(200, 100, 40, 80, 0.1)
RED = candidate(40, 250, 30, 60, 0.0)
ROWS = np.stack([A, B, C, D, RED, np.zeros(ROW), np.zeros(ROW)])  # (N, 56), N = 7
RED_INDEX = 4


def write_model(path: Path, channels_first: bool = True, rows: int = ROW) -> Path:
    """A YOLO-pose-shaped graph: output = ROWS (+ mean red channel in RED's score), (1, 56, N) or (1, N, 56)."""
    n = ROWS.shape[0]
    base = np.zeros((1, rows, n), dtype=np.float32)
    base[0, : min(rows, ROW)] = ROWS.T[: min(rows, ROW)]
    mask = np.zeros_like(base)
    mask[0, 4, RED_INDEX] = 1.0
    nodes = [
        helper.make_node("Gather", ["images", "red_index"], ["red"], axis=1),
        helper.make_node("ReduceMean", ["red"], ["red_mean"], keepdims=0),
        helper.make_node("Mul", ["mask", "red_mean"], ["red_score"]),
        helper.make_node("Add", ["base", "red_score"], ["raw" if not channels_first else "output0"]),
    ]
    out_shape = [1, rows, n]
    if not channels_first:
        nodes.append(helper.make_node("Transpose", ["raw"], ["output0"], perm=[0, 2, 1]))
        out_shape = [1, n, rows]
    graph = helper.make_graph(
        nodes,
        "yolo_pose_fixture",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, SIZE, SIZE])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, out_shape)],
        initializer=[
            helper.make_tensor("red_index", TensorProto.INT64, [], [0]),
            onnx.numpy_helper.from_array(base, "base"),
            onnx.numpy_helper.from_array(mask, "mask"),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


@pytest.fixture
def model_path(tmp_path: Path) -> Path:
    return write_model(tmp_path / "pose.onnx")


def expected_keypoints(row: np.ndarray, scale: float, left: float, top: float) -> np.ndarray:
    kp = row[5:].reshape(17, 3)
    return np.stack([(kp[:, 0] - left) / scale, (kp[:, 1] - top) / scale, kp[:, 2]], axis=1)


def bgr(height: int, width: int, colour: tuple[int, int, int]) -> np.ndarray:
    return np.full((height, width, 3), colour, dtype=np.uint8)


def test_letterbox_centres_the_scaled_image_on_grey() -> None:
    image = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    canvas, box = letterbox(image, (SIZE, SIZE))
    assert canvas.shape == (SIZE, SIZE, 3)
    assert (box.sx, box.sy, box.left, box.top) == (0.5, 0.5, 0, 40)
    assert (canvas[:40] == PAD_VALUE).all() and (canvas[280:] == PAD_VALUE).all()
    assert abs(float(canvas[40:280].mean()) - float(image.mean())) < 1.0


def test_detections_are_unmapped_from_the_letterbox_to_image_pixels(model_path: Path) -> None:
    backend = build_backend("yolo-onnx", model=model_path)
    assert isinstance(backend, PoseBackend)
    # 640x480 -> scale 0.5, bars of 40 px above and below.
    people = backend.estimate(bgr(480, 640, (0, 0, 0)))
    assert [round(p.score, 3) for p in people] == [0.9, 0.7]  # B suppressed by A, D under the gate
    np.testing.assert_allclose(people[0].keypoints, expected_keypoints(A, 0.5, 0, 40), atol=1e-3)
    np.testing.assert_allclose(people[1].keypoints, expected_keypoints(C, 0.5, 0, 40), atol=1e-3)
    assert people[0].keypoints[0, :2] == pytest.approx([160.0, 60.0], abs=1e-3)  # (80, 70) in the input
    # A portrait 480x640 image: scale 0.5, bars of 40 px left and right.
    people = backend.estimate(bgr(640, 480, (0, 0, 0)))
    np.testing.assert_allclose(people[0].keypoints, expected_keypoints(A, 0.5, 40, 0), atol=1e-3)
    # A small 160x120 image is scaled up by 2, bars of 40 px above and below.
    people = backend.estimate(bgr(120, 160, (0, 0, 0)))
    np.testing.assert_allclose(people[0].keypoints, expected_keypoints(A, 2.0, 0, 40), atol=1e-3)
    backend.close()


def test_transposed_output_decodes_the_same(tmp_path: Path) -> None:
    first = build_backend("yolo-onnx", model=write_model(tmp_path / "a.onnx"))
    last = build_backend("yolo-onnx", model=write_model(tmp_path / "b.onnx", channels_first=False))
    image = bgr(480, 640, (0, 0, 0))
    a, b = first.estimate(image), last.estimate(image)
    assert len(a) == len(b) == 2
    for p, q in zip(a, b, strict=True):
        assert p.score == pytest.approx(q.score)
        np.testing.assert_allclose(p.keypoints, q.keypoints)


def test_input_is_rgb_scaled_to_unit_range(model_path: Path) -> None:
    backend = build_backend("yolo-onnx", model=model_path)
    # Red in BGR fills the red channel of the 320x240 image area; the bars are grey 114.
    red_mean = (240 * 320 * 1.0 + 80 * 320 * PAD_VALUE / 255) / (320 * 320)
    people = backend.estimate(bgr(480, 640, (0, 0, 255)))
    assert [round(p.score, 4) for p in people] == [0.9, round(red_mean, 4), 0.7]
    # RED's box centre (40, 250) in the input is (80, 420) in the image.
    kp = people[1].keypoints
    assert kp[10, :2] == pytest.approx([(40 - 20 + 20) / 0.5, (250 - 50 + 60 - 40) / 0.5], abs=1e-3)
    # Blue in BGR leaves the red channel empty: only the bars count, 0.112 < 0.25.
    assert [round(p.score, 3) for p in backend.estimate(bgr(480, 640, (255, 0, 0)))] == [0.9, 0.7]


def test_thresholds_decide_what_survives(model_path: Path) -> None:
    image = bgr(480, 640, (0, 0, 0))
    loose = build_backend("yolo-onnx", model=model_path, iou_threshold=0.9, score_threshold=0.05)
    assert [round(p.score, 3) for p in loose.estimate(image)] == [0.9, 0.8, 0.7, 0.112, 0.1]  # 0.112: grey bars
    strict = build_backend("yolo-onnx", model=model_path, score_threshold=0.85)
    assert [round(p.score, 3) for p in strict.estimate(image)] == [0.9]
    capped = build_backend("yolo-onnx", model=model_path, max_detections=1)
    assert len(capped.estimate(image)) == 1


def test_missing_model_option_says_what_to_pass() -> None:
    with pytest.raises(ValueError, match="model=PATH"):
        build_backend("yolo-onnx")


def test_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nothere\.onnx"):
        build_backend("yolo-onnx", model=tmp_path / "nothere.onnx")


def test_corrupt_file_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "broken.onnx"
    path.write_bytes(b"this is not a protobuf")
    with pytest.raises(ValueError, match="not a loadable ONNX model"):
        build_backend("yolo-onnx", model=path)


def test_wrong_output_shape_is_rejected(tmp_path: Path) -> None:
    path = write_model(tmp_path / "det.onnx", rows=50)  # e.g. a detection model, not a pose model
    with pytest.raises(ValueError, match=r"\(1, 56, N\)"):
        build_backend("yolo-onnx", model=path)
