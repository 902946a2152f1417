"""Uncover: look at the build from over it and set aside each loose block seen lying on a
placed block that something hides (a block that fell onto the build)."""

from __future__ import annotations

from collections.abc import Sequence

from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.set_aside import set_aside, set_aside_flat
from assemblyrl.loop.search import look_once, loose_in
from assemblyrl.loop.world import SAME_LEVEL
from assemblyrl.types import BlockPose


def slot_top(ctx: Context, slot) -> float:
    """The height of the top of `slot`'s block, placed, less `SAME_LEVEL`."""
    return ctx.layout.slot_pose(slot).z + slot.block.size[2] / 2 - SAME_LEVEL


def uncover(ctx: Context, hidden: Sequence[str]) -> None:
    """Set aside each loose block seen lying on one of the `hidden` slots' blocks (over its
    footprint, its bottom at its top), flat or on a side (gripped across its thickness, as
    `push_over` sets one down)."""
    view = ctx.agent.views()[-1]  # the one over the build
    perception = look_once(ctx, view, recovery=True)
    if perception.failure is not None:
        return  # the looks again at the slots tell
    slots = [ctx.structure.slot(s) for s in hidden]
    others = ctx.world.known()

    def on_hidden(block: BlockPose, height: float) -> bool:
        bottom = block.pose.z - height / 2
        return any(
            ctx.world.lies_in(block, slot) and bottom >= slot_top(ctx, slot) for slot in slots
        )

    for block in loose_in(ctx, perception):
        if on_hidden(block, block.spec.size[2]):
            detail = f"block {block.id} rests on the build, {block.pose.z * 1000:.0f} mm up"
            ctx.journal.noticed("stacked", None, block.id, detail, block.pose.position)
            set_aside_flat(ctx, block, others)
    for block in perception.fallen:
        width, thickness = min(block.spec.size[:2]), block.spec.size[2]
        if on_hidden(block, width):
            detail = (
                f"block {block.id} lies on a side on the build, {block.pose.z * 1000:.0f} mm up"
            )
            ctx.journal.noticed("fallen", None, block.id, detail, block.pose.position)
            set_aside(ctx, block, thickness, width / 2, others)
