"""Re-export of the body model, which lives in :mod:`agribot.core.body` (kept so the gesture
vocabulary, ``agribot.gestures``, and the gesture models keep working while issue 15 rewrites them)."""

from agribot.core.body import (
    ANKLE_HEIGHT,
    EYE_HEIGHT,
    FOREARM,
    HIP_HEIGHT,
    HIP_WIDTH,
    KNEE_HEIGHT,
    SHANK,
    SHOULDER_HEIGHT,
    SHOULDER_WIDTH,
    STANDING,
    THIGH,
    UPPER_ARM,
    Body,
    BodyDims,
    Posture,
    Vec3,
    body_to_world,
    two_link_ik,
)

__all__ = ["ANKLE_HEIGHT", "EYE_HEIGHT", "FOREARM", "HIP_HEIGHT", "HIP_WIDTH", "KNEE_HEIGHT", "SHANK",
           "SHOULDER_HEIGHT", "SHOULDER_WIDTH", "STANDING", "THIGH", "UPPER_ARM", "Body", "BodyDims",
           "Posture", "Vec3", "body_to_world", "two_link_ik"]
