"""Re-export of the map, which lives in :mod:`agribot.core.world` (kept for existing imports)."""

from agribot.core.world import Box, Occluders, boxes_from_world

__all__ = ["Box", "Occluders", "boxes_from_world"]
