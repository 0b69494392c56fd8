"""The command gate: a gesture becomes a command only when held long and surely enough.

Per track, a recognised gesture that maps to a command fires once it has been the
recogniser's label for ``hold`` seconds (``emergency_hold``, the shortest window, for an
urgent command -- the emergency stop: :attr:`agribot.core.vocabulary.CommandSpec.urgent`)
at confidence >= ``min_confidence``. It fires once per episode: the same
gesture fires again only after ``rearm`` seconds of another label.
"""

from __future__ import annotations

from dataclasses import dataclass

from agribot.config.robot import CommandGate
from agribot.core.contracts import CommandEvent
from agribot.core.vocabulary import command_spec
from agribot.recognisers.base import Estimate


@dataclass
class _GateState:
    label: str | None = None  # the label of the current run of ticks
    since: float = 0.0  # when that run began [s]
    fired: bool = False  # whether this run already produced its command
    fired_label: str | None = None  # the last label that fired ...
    fired_end: float = -1e9  # ... and when its run ended [s]


class CommandGateFilter:
    """Turns per-track gesture estimates into :class:`CommandEvent`s."""

    def __init__(self, config: CommandGate, command_map: dict[str, str]) -> None:
        self.config = config
        self.command_map = dict(command_map)
        #: commands fired after ``emergency_hold`` (the registry's urgent ones) rather than ``hold``
        self._urgent = {c for c in self.command_map.values() if command_spec(c).urgent}
        self._state: dict[int, _GateState] = {}

    def update(self, track_id: int, estimate: Estimate | None, t: float) -> CommandEvent | None:
        """Feed this tick's estimate for ``track_id``; return a command if one fires."""
        cfg = self.config
        st = self._state.setdefault(track_id, _GateState())
        label = None
        if estimate is not None and estimate.confidence >= cfg.min_confidence:
            label = estimate.label
        if label != st.label:
            if st.fired:
                st.fired_label, st.fired_end = st.label, t
            st.label, st.since, st.fired = label, t, False
        command = self.command_map.get(label) if label is not None else None
        if command is None or st.fired or estimate is None:
            return None
        if label == st.fired_label and t - st.fired_end < cfg.rearm:
            st.fired = True  # a flicker inside an episode that already fired
            return None
        hold = cfg.emergency_hold if command in self._urgent else cfg.hold
        if t - st.since + 1e-9 >= hold:
            st.fired = True
            return CommandEvent(track_id, label, command, t, estimate.confidence)  # type: ignore[arg-type]
        return None

    def forget(self, track_id: int) -> None:
        """Drop the state of a track that ended."""
        self._state.pop(track_id, None)
