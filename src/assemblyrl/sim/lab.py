"""A simulated cell that measures pick-and-place segments for the learned cost model.

The lab builds its own copy of the scene (the blocks where the estimate puts them, the
structure's slots), executes each segment for real — IK, physics, gripper — and measures its
duration in control timesteps, to the physics step (a twentieth of one). Between measurements
it restores saved simulator states, so every segment starts from the state it has in an
assembly, moving where the assembly's arm passes through: the arm leaving a slot after its
retreat (or at home), arriving above a block, lifting a block, arriving above a slot with it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from assemblyrl.backends.base import first_move, run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.executor import Carrier
from assemblyrl.planning.costs import MeasurementFailed
from assemblyrl.planning.problem import HOME
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.world import Cell, CellLayout
from assemblyrl.skills import Action, Motion, SkillParams, Waypoint, grasp_variant
from assemblyrl.types import BlockPose, Pose, Slot

#: What a measured segment means, for the learned cost model the package ships (it is part
#: of `model_key`, which that model's file holds, so a model fitted on an older lab is
#: refused). Bump it whenever the motion, gripper, skill or simulator code changes how many
#: timesteps a move takes. The cost caches need no bump: `scene_key` holds the package's
#: derived behaviour version (`assemblyrl.provenance`), so caches measured by other code are
#: never read again.
MEASUREMENT_VERSION = 5

# indices of each segment's waypoints in `skills.pick_place`
REACH, PICK, CARRY, PLACE = slice(0, 2), slice(2, 5), slice(5, 6), slice(6, 9)


class MoveLab:
    """Measures segments in a private cell (see `planning.costs.SegmentMeasurer`).

    A segment that fails raises `MeasurementFailed`; the state it would have ended in is
    never saved, so a segment that starts there fails too instead of starting from the
    wreck (a block not held, say) and being measured as if all were well.
    """

    def __init__(
        self,
        robot: str,
        layout: CellLayout,
        slots: Sequence[Slot],
        blocks: Sequence[BlockPose],
        travel_z: Mapping[str, float],
        skills: SkillParams | None = None,
        motion: MotionConfig | None = None,
        start: Pose | None = None,
    ) -> None:
        self.cell = Cell(robot, layout=layout, motion=motion)
        self.backend = SimManipulator(self.cell)
        self.slots = {s.id: s for s in slots}
        self.blocks = {b.id: b for b in blocks}
        self.skills = skills or SkillParams()
        base = tuple(self.cell.arm.model.base_position)
        self.carrier = Carrier(slots, layout, travel_z, self.skills, base)
        for block in blocks:
            self.cell.add_block(block.id, block.spec, block.pose)
        self._states: dict[tuple[str, ...], int] = {}
        #: states `_make` could not make, with the failure that prevented them
        self._unreachable: dict[tuple[str, ...], str] = {}
        # the first moves leave from where the arm plans (at rest there), home by default
        moved = None if start is None else self.backend.move(_to_start(start, self.skills))
        if moved is not None and not moved.ok:
            self._unreachable["at", HOME] = f"the start pose cannot be reached: {moved.failure}"
        else:
            self._states["at", HOME] = self.cell.save()

    def close(self) -> None:
        self.cell.close()

    def _waypoints(self, block: str, slot: str) -> list[Waypoint]:
        return self.carrier.waypoints(self.blocks[block], slot)

    def _any_block(self, slot: str, other_than: str | None = None) -> str:
        """The first block of the slot's size, one other than `other_than` where there is one:
        the block that stands in `slot` in the states after placing into it."""
        spec = self.slots[slot].block
        fits = [b for b, block in self.blocks.items() if block.spec == spec]
        return next((b for b in fits if b != other_than), fits[0])

    def grasp(self, block: str, slot: str) -> int:
        """Which of the block's symmetric grasps carrying it to `slot` uses."""
        b, s = self.blocks[block], self.slots[slot]
        target, base = self.cell.layout.slot_pose(s), self.cell.arm.model.base_position
        return grasp_variant(b.pose, target, b.spec.yaw_symmetry, self.skills.yaw_range, base)

    def _run(self, start: tuple, waypoints, end: tuple | None, following) -> float:
        """Run `waypoints` from a saved state, blending into `following` as an assembly does."""
        self.cell.restore(self._state(start))
        clock = self.cell.clock
        began = clock.elapsed
        failure = run_waypoints(self.backend, waypoints, following).failure
        # to the physics step: a segment's whole-step count would depend on where in a control
        # step the lab's clock happens to be, which an assembly's is not
        taken = clock.elapsed - began
        if failure is not None:
            raise MeasurementFailed(failure, taken)
        if end is not None and end not in self._states:
            self._states[end] = self.cell.save()
        return taken

    def _state(self, key: tuple) -> int:
        """A saved state, made on demand from the states before it.

        Raises:
            MeasurementFailed: a move needed to make it failed (now or before).
        """
        if key not in self._states and key not in self._unreachable:
            try:
                self._make(key)
            except MeasurementFailed as exc:
                self._unreachable[key] = exc.root
        if key not in self._states:
            root = self._unreachable[key]
            raise MeasurementFailed(f"the move before it failed: {root}", 0, root)
        return self._states[key]

    def _make(self, key: tuple) -> None:
        kind = key[0]
        if kind == "at":  # after placing block key[2] into slot key[1]: leaving it
            self._place(key[1], key[2])
        elif kind == "above":  # above block key[1], opened for the slot key[2]
            self.reach(HOME, key[1], key[2])
        elif kind == "held":  # holding block key[1], grasped for the slot key[2]
            self.pick(key[1], key[2])
        elif kind == "carried":  # above slot key[1], holding block key[2]
            self.carry(key[2], key[1])

    def _at(self, location: str, block: str) -> tuple:
        """The state an assembly reaches for `block` from: at home, or leaving `location`
        with a block of its size in it, never `block` itself (it lies where it is reached)."""
        return (
            ("at", HOME) if location == HOME else ("at", location, self._any_block(location, block))
        )

    def reach(self, location: str, block: str, slot: str) -> float:
        # the state above the block is the one reached from home, whatever reach is measured
        # first: what a segment after it measures never depends on the order of the queries
        end = ("above", block, self._grasp_slot(block, slot)) if location == HOME else None
        waypoints = self._waypoints(block, slot)
        start = self._at(location, block)
        return self._run(start, waypoints[REACH], end, first_move(waypoints[PICK]))

    def pick(self, block: str, slot: str) -> float:
        key = self._grasp_slot(block, slot)
        waypoints = self._waypoints(block, slot)
        return self._run(
            ("above", block, key), waypoints[PICK], ("held", block, key), waypoints[CARRY][0]
        )

    def carry(self, block: str, slot: str) -> float:
        start, end = ("held", block, self._grasp_slot(block, slot)), ("carried", slot, block)
        waypoints = self._waypoints(block, slot)
        return self._run(start, waypoints[CARRY], end, first_move(waypoints[PLACE]))

    def place(self, slot: str) -> float:
        """Lower, release and retreat, leaving moving toward the next block as in an assembly
        (the retreat's speed does not depend on where the arm goes next)."""
        return self._place(slot, self._any_block(slot))

    def _place(self, slot: str, block: str) -> float:
        waypoints = self._waypoints(block, slot)
        start, end = ("carried", slot, block), ("at", slot, block)
        return self._run(start, waypoints[PLACE], end, waypoints[REACH][1])

    def _grasp_slot(self, block: str, slot: str) -> str:
        """The first slot whose carry uses the same grasp of `block` as `slot` (state key)."""
        g = self.grasp(block, slot)
        return next(s for s in self.slots if self.grasp(block, s) == g)


def _to_start(start: Pose, skills: SkillParams) -> Waypoint:
    """The travel from home to where the arm plans from, ending at rest."""
    label = "move to where the arm plans from"
    return Waypoint(Action.MOVE, label, start, skills.travel_speed, motion=Motion.TRAVEL)


def model_key(robot: str, skills: SkillParams, motion: MotionConfig) -> str:
    """What a learned cost model fitted on this lab's measurements is valid for: the lab's
    `MEASUREMENT_VERSION`, the arm, the skill parameters and the motion settings."""
    import json
    from dataclasses import asdict

    def numbers(value):  # 1 and 1.0 are the same setting
        if isinstance(value, dict):
            return {k: numbers(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [numbers(v) for v in value]
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        return value

    settings = [MEASUREMENT_VERSION, robot, asdict(skills), asdict(motion)]
    return json.dumps(numbers(settings), sort_keys=True, default=str)


def scene_key(
    robot: str,
    layout: CellLayout,
    slots,
    blocks,
    skills: SkillParams,
    motion: MotionConfig,
    start: Pose | None = None,
) -> str:
    """A stable name for a scene's cost table: robot, layout, slots, rounded block poses,
    skill parameters, motion settings, the start pose (None: home) and the behaviour version
    of the code measuring it (`provenance.behaviour_version`)."""
    import hashlib
    import json
    from dataclasses import asdict

    from assemblyrl import provenance

    rounded = [
        (b.id, *np.round(b.pose.position, 4).tolist(), round(b.pose.yaw, 3), b.spec.size)
        for b in blocks
    ]
    text = json.dumps(
        [
            provenance.behaviour_version(),
            robot,
            asdict(layout),
            [asdict(s) for s in slots],
            rounded,
            asdict(skills),
            asdict(motion),
            None if start is None else [*np.round(start.position, 3).tolist(), round(start.yaw, 2)],
        ],
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]
