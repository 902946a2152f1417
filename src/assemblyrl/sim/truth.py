"""The `truth` state source: the simulator's own block poses, for runs that leave vision out.

It answers the same questions as the wrist camera (`perception.StateSource`): a look reports
every block where the simulator has it, without moving the arm; an inspection moves the arm
to the camera's view of the slot, as vision's does (so the arm's path, and what it clears,
is the same), and reports the block of the slot's size nearest the slot, its tilt, and its
whole top face; and, asked about the build, the slots with no block where they are believed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from assemblyrl.backends.base import Manipulator
from assemblyrl.perception import LOOK_AT_BUILD, Build, Inspection, Perception, move_to_view
from assemblyrl.sim.world import Cell
from assemblyrl.skills import Waypoint
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.vision.build_check import Unlike
from assemblyrl.vision.depth import TopEstimate

#: a block tilted more than this (rad) lies on a side
FALLEN = math.radians(45)
#: a block this close (m) to where a neighbour is believed to stand is that neighbour
SAME_BLOCK = 0.005


class TruthSource:
    """Block poses read from a simulated cell."""

    #: the simulator's bodies keep their ids
    stable_ids = True

    def __init__(self, cell: Cell) -> None:
        self.cell = cell

    def look(
        self,
        backend: Manipulator,
        view: Pose,
        specs: Sequence[BlockSpec],
        known: Sequence[tuple[Pose, BlockSpec]] = (),
        build: Build | None = None,
    ) -> Perception:
        blocks, fallen = [], []
        for block, spec in self.cell.blocks.items():
            pose, tilt = self.cell.block_state(block)
            (fallen if tilt > FALLEN else blocks).append(BlockPose(block, pose, spec))
        return Perception(tuple(blocks), fallen=tuple(fallen), unlike=self._unlike(build or {}))

    def inspect(
        self,
        backend: Manipulator,
        view: Pose | None,
        target: Pose,
        spec: BlockSpec,
        beside: Sequence[tuple[Pose, BlockSpec]],
        then: Waypoint | None = None,
        build: Build | None = None,
    ) -> Inspection:
        steps = 0
        if view is not None:  # None: a glance from where the arm is
            moved, _ = move_to_view(backend, view, LOOK_AT_BUILD, then)
            if not moved.ok:
                return Inspection(None, moved.timesteps, moved.failure)
            steps = moved.timesteps
        states = [
            state
            for state in (
                self.cell.block_state(b) for b, s in self.cell.blocks.items() if s == spec
            )
            if all(math.dist(state[0].position, p.position) > SAME_BLOCK for p, _ in beside)
        ]
        odd = self._unlike(build or {})
        if not states:
            return Inspection(None, steps, unlike=odd)
        pose, tilt = min(states, key=lambda state: math.dist(state[0].position, target.position))
        footprint = tuple(sorted(spec.size[:2], reverse=True))
        return Inspection(TopEstimate(pose, tilt, footprint, 0), steps, unlike=odd)

    def _unlike(self, build: Build) -> tuple[Unlike, ...]:
        """The slots of `build` where no block of its size stands within `SAME_BLOCK` of
        where it is believed (the truth needs no depth image to tell)."""
        states = [(self.cell.block_state(b)[0], s) for b, s in self.cell.blocks.items()]
        odd = []
        for slot, (believed, spec) in build.items():
            if not any(
                s == spec and math.dist(pose.position, believed.position) < SAME_BLOCK
                for pose, s in states
            ):
                odd.append(Unlike(slot, False, 0.0, believed.position[:2], believed.z))
        return tuple(odd)
