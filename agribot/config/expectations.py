"""What a simulated run must meet: the ``expect:`` entries of a mission (checked by
:mod:`agribot.report.expectations` against the simulator's ground truth)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    Discriminator,
    Field,
    Tag,
)

from agribot.config.schema import MAX_DURATION, MAX_STEP, Bool, Finite, Fraction, Int, Strict, Time
from agribot.core.vocabulary import MODE_NAMES

#: The behaviour tree's modes: the registered modes' names (a live view of the vocabulary, so a
#: plugin's mode may be expected once it is registered).
MODES: Sequence[str] = MODE_NAMES


def _registered_mode(v: str) -> str:
    if v not in MODE_NAMES:
        raise ValueError(f"unknown mode {v!r}; the registered modes: {', '.join(map(repr, MODE_NAMES))}")
    return v


#: A registered mode's name (:data:`agribot.core.vocabulary.MODE_NAMES`).
ModeName = Annotated[str, AfterValidator(_registered_mode)]

# --------------------------------------------------------------------------- expectations


class ExpectMode(Strict):
    mode: ModeName
    at: Time


class ExpectLocked(Strict):
    locked: str | None  # worker id, or null for "nobody"
    at: Time


class ExpectReached(Strict):
    reached: str  # a site name, or "nav_start"
    within: Annotated[Finite, Field(gt=0.0, le=MAX_DURATION)]  # [s] of mission time


class ExpectMinGap(Strict):
    min_gap: Annotated[Finite, Field(gt=0.0, le=10.0)]  # [m] robot front to every person, over the whole run


class ExpectIgnored(Strict):
    ignored_commands_from_others: Bool


class ExpectFollowError(Strict):
    follow_distance_rms: Annotated[Finite, Field(gt=0.0, le=10.0)]  # [m] per activity, after settling
    settle: Annotated[Finite, Field(ge=0.0, le=MAX_STEP)] = 3.0  # [s] after each change of distance goal


class ExpectNoCollision(Strict):
    no_collision: Bool


class ExpectIdentitySwitches(Strict):
    identity_switches: Annotated[Int, Field(ge=0, le=1_000_000)]  # at most this many track identity switches


class ExpectFollowedOnly(Strict):
    followed_only: str  # worker id: while following, the locked track only ever saw this worker


class ExpectNearGoalLoading(Strict):
    near_goal_loading: Fraction  # at least this share of true-loading ticks with the near goal


class ExpectNoAwayFromStill(Strict):
    no_reversing_from_still: Bool  # never reverses from a still, loading or harvesting worker


class ExpectLockKept(Strict):
    lock_kept: Bool  # the lock is never lost while the worker is within the camera's range


EXPECT_KEYS = ("mode", "locked", "reached", "min_gap", "ignored_commands_from_others",
               "follow_distance_rms", "no_collision", "identity_switches", "followed_only",
               "near_goal_loading", "no_reversing_from_still", "lock_kept")  # fmt: skip


def _expect_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        found = [k for k in EXPECT_KEYS if k in value]
        return found[0] if len(found) == 1 else None
    return next((k for k in EXPECT_KEYS if hasattr(value, k)), None)


Expectation = Annotated[
    Annotated[ExpectMode, Tag("mode")]
    | Annotated[ExpectLocked, Tag("locked")]
    | Annotated[ExpectReached, Tag("reached")]
    | Annotated[ExpectMinGap, Tag("min_gap")]
    | Annotated[ExpectIgnored, Tag("ignored_commands_from_others")]
    | Annotated[ExpectFollowError, Tag("follow_distance_rms")]
    | Annotated[ExpectNoCollision, Tag("no_collision")]
    | Annotated[ExpectIdentitySwitches, Tag("identity_switches")]
    | Annotated[ExpectFollowedOnly, Tag("followed_only")]
    | Annotated[ExpectNearGoalLoading, Tag("near_goal_loading")]
    | Annotated[ExpectNoAwayFromStill, Tag("no_reversing_from_still")]
    | Annotated[ExpectLockKept, Tag("lock_kept")],
    Discriminator(
        _expect_kind,
        custom_error_type="expectation",
        custom_error_message=f"each expectation needs exactly one of: {', '.join(EXPECT_KEYS)}",
    ),
]

