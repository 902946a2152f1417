"""Manipulation-cost models: how many control timesteps a pick-and-place takes.

`TravelCost` is the transparent prior: straight-line travel at the skills' speeds plus fixed
gripper and approach overheads. It needs no physics and is what the planners see until costs
learned from executed moves replace it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from assemblyrl.planning.problem import HOME
from assemblyrl.skills import SkillParams
from assemblyrl.types import Pose, Vec3

#: control timesteps of the gripper actions and vertical approaches of one pick-and-place,
#: roughly as executed (open, close, release ~10 each; four vertical moves ~9 each).
FIXED_OVERHEAD_STEPS = 66.0


@dataclass(frozen=True)
class TravelCost:
    """Cost estimate from distances: home -> block -> slot, at the travel speed.

    Attributes:
        home: tool position at the start of an episode.
        blocks: block id -> pose of the loose block.
        slots: slot id -> world pose of the slot.
        dt: seconds per control timestep.
        params: the skills' speeds.
    """

    home: Vec3
    blocks: Mapping[str, Pose]
    slots: Mapping[str, Pose]
    dt: float
    params: SkillParams = field(default_factory=SkillParams)

    def _where(self, location: str) -> Vec3:
        return self.home if location == HOME else self.slots[location].position

    def __call__(self, location: str, block: str, slot: str) -> float:
        start, pick, place = self._where(location), self.blocks[block], self.slots[slot]
        distance = math.dist(start[:2], pick.position[:2]) + math.dist(
            pick.position[:2], place.position[:2]
        )
        return FIXED_OVERHEAD_STEPS + distance / (self.params.travel_speed * self.dt)
