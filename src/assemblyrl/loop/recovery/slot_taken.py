"""A slot something lies in that no look showed: the block lowered into it stopped above its
place (a block fallen into the slot, hidden from the last look by the one being carried, or
fallen there as it was lifted away). The held block is put aside
(`set_aside.put_aside_held`), and the next search looks at the slot first, from a search
view's height and yaw (loose blocks are located through the calibration made there), where
what lies there is found: the loop carries it into the slot if it is of the slot's size, else
sets it aside (`Loop.squatter`)."""

from __future__ import annotations

from dataclasses import dataclass

from assemblyrl.backends.base import Executed
from assemblyrl.loop.carrying import LOWER
from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.set_aside import put_aside_held
from assemblyrl.loop.search import over_slot
from assemblyrl.loop.tasks import Carry
from assemblyrl.types import Pose


@dataclass(frozen=True)
class Taken:
    """A slot found taken: the view to search from first, and whether the block put aside
    slipped out of the fingers on its way (over the build, perhaps onto it)."""

    view: Pose
    dropped: bool


def slot_taken(ctx: Context, task: Carry, done: Executed) -> Taken | None:
    """If `done` failed lowering `task`'s block, still held, into its slot: the robot has
    noticed the slot is taken, and the block is put aside. None otherwise."""
    lower = task.waypoints[LOWER]
    if done.failed_at is not lower or done.lost_hold:
        return None
    ctx.journal.noticed("slot taken", task.slot, task.block.id, done.failure)
    # the tool is off the block's centre by as much as over the slot (a grip off-centre)
    target = ctx.layout.slot_pose(ctx.structure.slot(task.slot))
    shift = (lower.pose.x - target.x, lower.pose.y - target.y)
    dropped = put_aside_held(ctx, task.block, shift)
    return Taken(over_slot(ctx, task.slot), dropped)
