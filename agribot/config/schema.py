"""The building blocks of every configuration model: strict number types, bounds, the frozen base.

Values are strict: a float field takes an int or a float but never a bool or a string, an
int field only an int, a bool field only a bool; every float is finite (README "Mission format").
"""

from __future__ import annotations

import math
import numbers
from typing import Annotated, Any

from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
)
from pydantic_core import PydanticCustomError

# --------------------------------------------------------------------------- limits

MAX_FILE_BYTES = 1 << 20  # a mission file is at most 1 MiB
MAX_DEPTH = 20  # levels of nested mappings/sequences
MAX_NODES = 100_000  # YAML values (keys included) in one file
MAX_DURATION = 86_400.0  # [s] of simulated time: 24 h
MAX_STEP = 3_600.0  # [s] longest script step
MAX_WORLD = 2_000.0  # [m] longest side of the world
POSE_MARGIN = 1_000.0  # [m] poses and targets may lie this far outside the world
MAX_GRID_CELLS = 4_000_000  # planning grid cells: (size_x / grid_resolution) * (size_y / grid_resolution)
MAX_IMAGE_SIDE = 8_192  # [px] camera image width or height
LEG_PREDICTION_TICK = 0.1  # [s] the shipped STS-GCN leg predictor is trained at 10 Hz
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$"  # a safe file name: runs/<name>/


def _describe(v: Any) -> str:
    """``v`` for an error message: its type and a short repr."""
    text = repr(v)
    return f"{type(v).__name__} {text[:40] + '...' if len(text) > 40 else text}"


def _real(v: Any) -> Any:
    """Before every float field: an int or a float, never a bool or a string (YAML ``true``, ``"5"``)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise PydanticCustomError("number_type", "Input should be a number, got {got}", {"got": _describe(v)})
    try:
        return float(v)
    except OverflowError:
        raise PydanticCustomError("finite_number", "Input should be a finite number") from None


def _integer(v: Any) -> Any:
    """Before every int field: an int, never a bool, a float (1.5, 2.0) or a string."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise PydanticCustomError("int_type", "Input should be an integer, got {got}", {"got": _describe(v)})
    return int(v)


Finite = Annotated[float, BeforeValidator(_real), AllowInfNan(False)]
Int = Annotated[int, BeforeValidator(_integer)]
Bool = StrictBool
Coord = Annotated[Finite, Field(ge=-POSE_MARGIN, le=MAX_WORLD + POSE_MARGIN)]  # [m] local east or north
Heading = Annotated[Finite, Field(ge=-4.0 * math.pi, le=4.0 * math.pi)]  # [rad]
Pos = tuple[Coord, Coord]
Pose = tuple[Coord, Coord, Heading]
Fraction = Annotated[Finite, Field(ge=0.0, le=1.0)]
Time = Annotated[Finite, Field(ge=0.0, le=MAX_DURATION)]  # [s] of mission time
StepTime = Annotated[Finite, Field(gt=0.0, le=MAX_STEP)]  # [s] a script step's length
Name = Annotated[str, Field(min_length=1, max_length=64)]


class Strict(BaseModel):
    """Base for every mission model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def _problems(problems: list[tuple[str, str]]) -> PydanticCustomError:
    """One validation error carrying several cross-field ``(field path, why)`` problems;
    :func:`parse_mission` prints one line per problem at the line of its field."""
    summary = "; ".join(f"{field}: {why}" for field, why in problems)
    return PydanticCustomError("mission", "{summary}", {"summary": summary, "problems": problems})

