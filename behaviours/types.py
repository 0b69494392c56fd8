"""Re-export of the blackboard contracts, which live in :mod:`agribot.core.contracts` (and the
modes in :mod:`agribot.core.vocabulary`); kept so existing imports keep working."""

from agribot.core.contracts import CommandEvent, Decision, Goal, Person, Snapshot
from agribot.core.vocabulary import Mode

__all__ = ["CommandEvent", "Decision", "Goal", "Mode", "Person", "Snapshot"]
