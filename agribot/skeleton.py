"""Re-export of the skeleton model, which lives in :mod:`agribot.core.skeleton` (kept for existing imports)."""

from agribot.core.skeleton import (
    ARM_JOINTS,
    BODY_JOINTS,
    COCO_FROM_KINECT,
    EDGES,
    HIP_JOINTS,
    JOINT_NAMES,
    KINECT_SDK_ORDER,
    KNEE_JOINTS,
    LOWER_LIMB_JOINTS,
    NUM_JOINTS,
    UTD_MHAD_ORDER,
    Joint,
    empty_frame,
    kinect_to_coco,
    validate_frame,
)

__all__ = ["ARM_JOINTS", "BODY_JOINTS", "COCO_FROM_KINECT", "EDGES", "HIP_JOINTS", "JOINT_NAMES", "KINECT_SDK_ORDER",
           "KNEE_JOINTS", "LOWER_LIMB_JOINTS", "NUM_JOINTS", "UTD_MHAD_ORDER", "Joint", "empty_frame", "kinect_to_coco",
           "validate_frame"]
