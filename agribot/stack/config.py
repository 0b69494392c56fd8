"""The robot stack's configuration: everything a robot needs, nothing of a scenario.

A :class:`StackConfig` is the robot, its camera, the map (world boxes and sites), perception,
recognisers, the gesture -> command map, the command gate, who may command, the safety
envelope, following, smoothing and navigation. A mission adds the scenario (workers and their
scripts, the simulation's noise, duration) and the expectations; a recording or a live robot
needs this only (:meth:`StackConfig.from_mission` takes it out of a mission).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from agribot.config.robot import (
    Authority,
    CommandGate,
    Following,
    Navigation,
    Perception,
    Recognisers,
    Robot,
    Safety,
    Smoothing,
    World,
)

if TYPE_CHECKING:
    from agribot.mission import Mission


@dataclass(frozen=True)
class StackConfig:
    """The stack's validated sections (each a frozen pydantic model of :mod:`agribot.config.robot`).

    ``tick`` [s] is the nominal control period; ``seed`` seeds the recognisers' own random
    draws (the oracle's flicker); ``command_map`` is gesture -> command (defaults already merged).
    """

    command_map: dict[str, str]
    tick: float = 0.1
    seed: int = 0
    world: World = field(default_factory=World)
    robot: Robot = field(default_factory=Robot)
    perception: Perception = field(default_factory=Perception)
    recognisers: Recognisers = field(default_factory=Recognisers)
    command_gate: CommandGate = field(default_factory=CommandGate)
    authority: Authority = field(default_factory=Authority)
    safety: Safety = field(default_factory=Safety)
    following: Following = field(default_factory=Following)
    smoothing: Smoothing = field(default_factory=Smoothing)
    navigation: Navigation = field(default_factory=Navigation)

    @classmethod
    def from_mission(cls, mission: Mission) -> StackConfig:
        """The robot/stack part of a (validated) mission."""
        m = mission
        return cls(command_map=m.command_map(), tick=m.tick, seed=m.seed, world=m.world, robot=m.robot,
                   perception=m.perception, recognisers=m.recognisers, command_gate=m.command_gate,
                   authority=m.authority, safety=m.safety, following=m.following, smoothing=m.smoothing,
                   navigation=m.navigation)  # fmt: skip

    def target_site(self) -> str | None:
        """The site "navigate" drives to: ``navigation.site``, else the map's first site."""
        if self.navigation.site is not None:
            return self.navigation.site
        return next(iter(self.world.sites), None)
