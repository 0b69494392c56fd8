"""Re-export of the stack's glue, now :mod:`agribot.stack.glue` (kept for existing imports)."""

from agribot.stack.glue import (
    ANCHOR_CONFIDENCE,
    REID_SLACK,
    REID_SPEED,
    RING_MERGE,
    SAFETY_MEMORY,
    SEEN_RECENTLY,
    drive,
    follow_lock_owner,
    heading_aligned,
    identity_evidence,
    observation,
    people_in_view,
    person_gaps,
    remembered_people,
)

__all__ = ["ANCHOR_CONFIDENCE", "REID_SLACK", "REID_SPEED", "RING_MERGE", "SAFETY_MEMORY", "SEEN_RECENTLY", "drive",
           "follow_lock_owner", "heading_aligned", "identity_evidence", "observation", "people_in_view",
           "person_gaps", "remembered_people"]
