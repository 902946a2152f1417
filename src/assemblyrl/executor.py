"""The one executor of pick-and-places: the waypoints of a (block, slot) pair, which
`backends.base.run_waypoints` carries out on any `Manipulator`.

The pipeline, the cost lab that measures segments and the sequencing environment's live scene
all carry blocks through `Carrier`, so a skill parameter, a travel height or the arm's base
means the same in each of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from assemblyrl.skills import SkillParams, Waypoint, pick_height, pick_place
from assemblyrl.structures.geometry import top_z
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockPose, Pose, Slot
from assemblyrl.workcell import CellLayout


def travel_heights(
    structure: Structure, layout: CellLayout, skills: SkillParams
) -> dict[str, float]:
    """For each slot, the tool height its travel ends at before coming down to it.

    The block carried there clears, by the approach height, every block that can already
    stand when it comes: any slot but those that rest on it (directly or not) or are declared
    after it. Whatever order a plan takes, nothing standing is higher.
    """
    heights = {}
    for slot in structure.slots:
        later = structure.successors(slot.id)
        standing = [s for s in structure.slots if s.id != slot.id and s.id not in later]
        top = max((top_z(s) for s in standing), default=0.0)
        hang = skills.grasp_above_center + slot.block.size[2] / 2
        heights[slot.id] = layout.build_origin[2] + top + hang + skills.approach_height
    return heights


class Carrier:
    """The waypoints of each pick-and-place into a structure's slots.

    Args:
        slots: the structure's slots.
        layout: where the build frame is in the world.
        travel_z: each slot's travel height (`travel_heights`).
        skills: speeds, heights and openings.
        base: where the arm's base stands (yaws are chosen relative to it).
        hang: how far a block held by this arm's fingers may hang below where the grasp put
            it (`Hand.hang`): it is let go that much higher.
    """

    def __init__(
        self,
        slots: Sequence[Slot],
        layout: CellLayout,
        travel_z: Mapping[str, float],
        skills: SkillParams,
        base: tuple[float, ...],
        hang: float = 0.0,
    ) -> None:
        self.slots = {s.id: s for s in slots}
        self.layout = layout
        self.travel_z = travel_z
        self.skills = skills
        self.base = base
        self.hang = hang
        self.pick_z = pick_height([s.block for s in slots], skills)

    @classmethod
    def of(
        cls, structure: Structure, layout: CellLayout, skills: SkillParams, base, hang: float = 0.0
    ) -> Carrier:
        """The carrier of a whole structure (travel heights from its order constraints)."""
        travel_z = travel_heights(structure, layout, skills)
        return cls(structure.slots, layout, travel_z, skills, tuple(base), hang)

    def retreat(self, slot_id: str) -> Pose:
        """Where the tool leaves slot `slot_id` from, whichever block went in (the yaw over
        a slot depends on the slot alone; a block at the pick area's centre stands in)."""
        spec = self.slots[slot_id].block
        any_block = BlockPose("any", Pose(*self.layout.pick_center, spec.size[2] / 2), spec)
        return self.waypoints(any_block, slot_id)[-1].pose

    def waypoints(
        self, block: BlockPose, slot_id: str, grasp_offset: float = 0.0, reach_z: float = 0.0
    ) -> list[Waypoint]:
        """The pick-and-place of `block` (where it is believed to be) into slot `slot_id`,
        gripped `grasp_offset` along its long axis from its centre, the empty fingers coming
        to it no lower than `reach_z` (see `skills.pick_place`)."""
        target = self.layout.slot_pose(self.slots[slot_id])
        return pick_place(
            block.id,
            block.pose,
            slot_id,
            target,
            block.spec,
            self.travel_z[slot_id],
            self.skills,
            self.base,
            self.pick_z,
            grasp_offset,
            reach_z,
            self.hang,
        )
