"""The scenario of a simulated mission: the workers, their scripted timelines of actions.

A recording or a live robot has none of this; the simulator (:mod:`agribot.sim`) plays it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
    field_validator,
)

from agribot.config.schema import Finite, Name, Pos, Pose, StepTime, Strict, Time
from agribot.gestures import GESTURES

# --------------------------------------------------------------------------- workers


class _Action(Strict):
    at: Time | None = None  # absolute start [s]; default: right after the previous action


class WalkTo(_Action):
    walk_to: Pos
    speed: Annotated[Finite, Field(gt=0.0, le=2.5)] = 1.0  # [m/s]


class Stand(_Action):
    stand: StepTime  # duration [s]


class Turn(_Action):
    turn: Annotated[Finite, Field(ge=-720.0, le=720.0)] | Literal["robot"]  # heading [deg], or face the robot
    duration: StepTime = 0.8


Tempo = Annotated[Finite, Field(gt=0.0, le=5.0)]  # relative to the recorded movement


class GestureAction(_Action):
    gesture: str
    duration: StepTime = Field(2.0, alias="for")  # movement time [s], onset/release included
    tempo: Tempo = 1.0
    amplitude: Tempo = 1.0

    @field_validator("gesture")
    @classmethod
    def _known_gesture(cls, v: str) -> str:
        if v not in GESTURES:
            raise ValueError(f"unknown gesture {v!r}; known: {', '.join(sorted(GESTURES))}")
        return v


class Harvest(_Action):
    harvest: Literal["standing", "semi_squat", "crouch"]
    side: Literal["left", "right"] = "left"
    duration: StepTime = Field(10.0, alias="for")
    drift: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.0  # walking along the row [m/s]
    tempo: Tempo = 0.8


class TransitionSpec(Strict):
    duration: Annotated[Finite, Field(gt=0.1, le=3.0)] = 0.8


class Transition(_Action):
    transition: TransitionSpec = TransitionSpec()


class LoadSpec(Strict):
    duration: StepTime = Field(5.0, alias="for")


class Load(_Action):
    load: LoadSpec = LoadSpec()


ACTION_KEYS = ("walk_to", "stand", "turn", "gesture", "harvest", "transition", "load")


def _action_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        found = [k for k in ACTION_KEYS if k in value]
        return found[0] if len(found) == 1 else None
    return next((k for k in ACTION_KEYS if hasattr(value, k)), None)


Action = Annotated[
    Annotated[WalkTo, Tag("walk_to")]
    | Annotated[Stand, Tag("stand")]
    | Annotated[Turn, Tag("turn")]
    | Annotated[GestureAction, Tag("gesture")]
    | Annotated[Harvest, Tag("harvest")]
    | Annotated[Transition, Tag("transition")]
    | Annotated[Load, Tag("load")],
    Discriminator(
        _action_kind,
        custom_error_type="action",
        custom_error_message=f"each script step needs exactly one of: {', '.join(ACTION_KEYS)}",
    ),
]


class Worker(Strict):
    id: Name
    height: Annotated[Finite, Field(ge=1.3, le=2.1)] = 1.7  # [m]
    build: Annotated[Finite, Field(ge=0.8, le=1.3)] = 1.0
    pose: Pose
    script: list[Action] = []


