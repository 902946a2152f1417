"""Take a heap apart: when the searches come short of blocks the robot placed and lost again
(a look found them out of their slots, and no search has seen every block since), those blocks
may lie in a heap on the build that no look can make out (blocks tilted on a displaced one,
seen as one blob). Each is picked where it was placed, highest first, and set aside in the
pick area, where the next search sees it; a pick that closes on nothing was no harm (the block
lies elsewhere). Blocks placed on the table are left to the search: nothing lies under them,
so they show once what lay on them is off."""

from __future__ import annotations

from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.set_aside import set_aside
from assemblyrl.loop.search import RESTING_ON
from assemblyrl.types import BlockPose


def heaped(ctx: Context) -> list[tuple[str, BlockPose]]:
    """The lost blocks a heap may hold: (slot, the block where its slot is) for each whose
    slot is above the table, highest first."""
    out = []
    for slot_id, block in ctx.world.lost.items():
        slot = ctx.structure.slot(slot_id)
        pose = ctx.layout.slot_pose(slot)
        if pose.z - slot.block.size[2] / 2 > RESTING_ON:
            out.append((slot_id, BlockPose(block.id, pose, block.spec)))
    return sorted(out, key=lambda sb: -sb[1].pose.z)


def dismantle(ctx: Context) -> bool:
    """Pick each of the `heaped` blocks where its slot is and set it aside (see the module),
    each tried once. Whether there was any: the search goes on after them, else it gives up."""
    due = heaped(ctx)
    others = ctx.world.known()
    for slot_id, block in due:
        ctx.world.picked_where_placed(slot_id)
        size = block.spec.size
        set_aside(ctx, block, min(size[:2]), size[2] / 2, others, blind=True)
    return bool(due)
