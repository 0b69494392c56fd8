"""Blackboard keys, their types and their single writers (namespace ``/agribot``, or one per
tree from :func:`tree_namespace`).

| key        | type                  | written by                          |
|------------|-----------------------|-------------------------------------|
| snapshot   | types.Snapshot        | the runtime (perception side)       |
| mode       | types.Mode            | ModeArbiter                         |
| locked_id  | int or None           | ModeArbiter                         |
| nav_start  | (x, y) or None        | ModeArbiter                         |
| decisions  | list[types.Decision]  | ModeArbiter (this tick's)           |
| nav_status | str                   | the active navigation behaviour     |
| nav_reason | str                   | the active navigation behaviour     |
| goal       | types.Goal            | the active mode's action (one/tick) |
"""

import itertools

NAMESPACE = "/agribot"
_trees = itertools.count(1)


def tree_namespace() -> str:
    """A namespace of its own for one more tree in this process (``/agribot/tree<N>``): two
    runners' trees never share a mode, a lock or an e-stop latch."""
    return f"{NAMESPACE}/tree{next(_trees)}"

SNAPSHOT = "snapshot"
MODE = "mode"
LOCKED_ID = "locked_id"
NAV_START = "nav_start"
DECISIONS = "decisions"
NAV_STATUS = "nav_status"
NAV_REASON = "nav_reason"
GOAL = "goal"
