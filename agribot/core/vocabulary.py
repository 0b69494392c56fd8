"""The robot's vocabulary: its modes, the commands a gesture may give, the activity labels.

Adding a mode (README "Adding a mode"): a :class:`Mode` member here, its rows in the
transition table (:mod:`behaviours.transitions`) and the one behaviour that acts in it
(:func:`behaviours.tree.create_root`'s ``MODE_ACTIONS``).
"""

from __future__ import annotations

from enum import Enum


class Mode(str, Enum):
    """The robot's operating modes (seed 002 §2.3); the value is what logs and missions say."""

    IDLE = "idle"  # nobody locked
    LOCKED = "locked"  # locked onto one worker, holding position
    FOLLOW = "follow"
    PAUSE = "pause"
    NAVIGATE = "navigate"  # GPS navigation to the mission's site
    RETURN = "return"  # back to where navigation was first activated
    ESTOP = "emergency_stop"  # latched; only the deliberate reset clears it


#: What a gesture may command (seed 002 §2.2); a mission maps gestures onto these.
COMMANDS: tuple[str, ...] = (
    "lock",
    "unlock",
    "follow",
    "pause",
    "navigate",
    "return",
    "emergency_stop",
)

#: The activity classes the harvest/loading recogniser reports (seed 000 §III-A), in the
#: order of the shipped ST-GCN checkpoint's softmax (the checkpoint stores the list and the
#: loader checks it against :data:`ACTIVITY_CLASSES`).
ACTIVITY_LABELS: tuple[str, ...] = (
    "harvest_standing",
    "harvest_semi_squat",
    "harvest_crouch",
    "transition",
    "loading",
)
#: Every class of the activity network: the activity labels plus the two situation labels
#: it is also trained on (a worker who stands or walks is not harvesting).
ACTIVITY_CLASSES: tuple[str, ...] = (*ACTIVITY_LABELS, "standing", "walking")
#: Labels after which the robot comes near (seed 000 Eq 15); every other label keeps it far.
NEAR_ACTIVITIES: frozenset[str] = frozenset({"transition", "loading"})
#: The harvest postures of seed 000 (the activity labels ``harvest_<posture>``).
HARVEST_POSTURES: tuple[str, ...] = ("standing", "semi_squat", "crouch")
