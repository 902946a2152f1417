"""A slot something lies in that no look showed: the block lowered into it stopped above its
place (a block fallen into the slot, hidden from the last look by the one being carried, or
fallen there as it was lifted away). The held block is put aside
(`set_aside.put_aside_held`), and the next search looks at the slot first, where what lies
there is found: the loop carries it into the slot if it is of the slot's size, else sets it
aside (`Loop.squatter`)."""

from __future__ import annotations

from assemblyrl.backends.base import Executed
from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.set_aside import put_aside_held
from assemblyrl.loop.tasks import Carry

#: the lowering of a carry's block into its slot (`skills.pick_place`)
LOWER = 6


def slot_taken(ctx: Context, task: Carry, done: Executed) -> bool:
    """Whether `done` failed lowering `task`'s block, still held, into its slot: then the
    robot has noticed the slot is taken, and the block is put aside."""
    if done.failed_at is not task.waypoints[LOWER] or done.lost_hold:
        return False
    ctx.journal.noticed("slot taken", task.slot, task.block.id, done.failure)
    put_aside_held(ctx, task.block)
    return True
