"""The tasks the loop hands to an agent: carry block b to slot s, move a block out of the way
(set it aside, push it over, slide it), look at an area, inspect a slot.

A task is what to do, decided from the world model; `Agent.do` does it on the agent's arm and
eyes and returns what came of it. Each task names the block and slot it is about and the kind
of action it is, for the run's record (`metrics.StepRecord`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from assemblyrl.skills import Waypoint
from assemblyrl.types import BlockPose, BlockSpec, Pose


@dataclass(frozen=True)
class Carry:
    """Carry `block` into `slot`: `waypoints` from the pick to the retreat, the retreat
    blending into `following` (the next carry's first move), if given."""

    block: BlockPose
    slot: str
    waypoints: Sequence[Waypoint]
    following: Waypoint | None = None
    kind = "carry"

    @property
    def block_id(self) -> str:
        return self.block.id


@dataclass(frozen=True)
class Handle:
    """Handle a block that is in the way or lies awkwardly (set it aside, push it over, slide
    it, let it go again): `waypoints`, ending at rest."""

    block_id: str
    waypoints: Sequence[Waypoint]
    slot: str = ""
    kind = "carry"


@dataclass(frozen=True)
class Look:
    """Look for loose blocks from tool pose `view`, leaving out those `known` to stand where
    they are; and, given the `build` believed (slot -> pose and size), at where the frame
    shows it otherwise."""

    view: Pose
    specs: Sequence[BlockSpec]
    known: Sequence[tuple[Pose, BlockSpec]]
    build: Mapping[str, tuple[Pose, BlockSpec]] | None = None
    block_id = ""
    slot = ""
    kind = "look"


@dataclass(frozen=True)
class Inspect:
    """Look at `slot`, where `block_id` was placed at `target`, from `view` (None: from where
    the arm is, a glance), on the way to `then`, the next move, if known; and, given the
    `build` believed (slot -> pose and size, the block at `target` among them), at where the
    frame shows it otherwise."""

    block_id: str
    slot: str
    view: Pose | None
    target: Pose
    spec: BlockSpec
    beside: Sequence[tuple[Pose, BlockSpec]]
    then: Waypoint | None = None
    build: Mapping[str, tuple[Pose, BlockSpec]] | None = None
    kind = "inspect"


Task = Carry | Handle | Look | Inspect
