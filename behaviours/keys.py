"""Blackboard keys, their types and their single writers (namespace ``/agribot``).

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

NAMESPACE = "/agribot"
SNAPSHOT = "snapshot"
MODE = "mode"
LOCKED_ID = "locked_id"
NAV_START = "nav_start"
DECISIONS = "decisions"
NAV_STATUS = "nav_status"
NAV_REASON = "nav_reason"
GOAL = "goal"
