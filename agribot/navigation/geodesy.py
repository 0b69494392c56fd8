"""Re-export of the local east-north frame, which lives in :mod:`agribot.core.geodesy`."""

from agribot.core.geodesy import LocalFrame

__all__ = ["LocalFrame"]
