"""Straighten what one search saw lying awkwardly, so that the next look finds blocks to pick:
clutter is cleared, each block resting on another (which may hide one the search is short of)
or leaning is set down flat where there is room, and each one on a side is pushed over (or slid
clear, or set down on its side)."""

from __future__ import annotations

import math

from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.clutter import clear_clutter
from assemblyrl.loop.recovery.push_over import push_over
from assemblyrl.loop.recovery.set_aside import set_aside, set_aside_flat


def straighten(ctx: Context) -> None:
    """Deal with what the world model's last sighting holds (see the module)."""
    seen = ctx.world.sighting
    others = [(b.pose, b.spec) for b in (*ctx.world.placed.values(), *seen.blocks)]
    others += [(b.pose, b.spec) for b in seen.fallen]
    others += [(b.block.pose, b.block.spec) for b in seen.leaning]
    for thing in seen.clutter:
        clear_clutter(ctx, thing, others)
    for block in seen.stacked:
        detail = f"block {block.id} rests on another, {block.pose.z * 1000:.0f} mm up"
        ctx.journal.noticed("stacked", None, block.id, detail, block.pose.position)
        set_aside_flat(ctx, block, others)
    for leaned in seen.leaning:
        block, tilt = leaned.block, leaned.tilt
        length, width = max(block.spec.size[:2]), min(block.spec.size[:2])
        height = block.spec.size[2]
        below = length / 2 * math.sin(tilt) + height / 2 * math.cos(tilt)
        detail = f"block {block.id} leans, tilted {math.degrees(tilt):.0f}°"
        ctx.journal.noticed("leaning", None, block.id, detail, block.pose.position)
        set_aside(ctx, block, width, below, others)
    push_over(ctx, seen.fallen, others)
