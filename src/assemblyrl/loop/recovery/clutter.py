"""Clear clutter: something no block's face explains, standing higher than a flat block (one on
an end, propped, leaning steeply), gripped across its top and let go high over a clear spot,
to fall flat or on a side."""

from __future__ import annotations

from assemblyrl.clearance import fingers_clear
from assemblyrl.loop.context import Context
from assemblyrl.loop.recovery.set_aside import set_aside
from assemblyrl.loop.world import Obstacle
from assemblyrl.perception import Clutter
from assemblyrl.types import BlockPose, BlockSpec, Pose

#: clutter is gripped this far (m) below its top
CLUTTER_GRIP = 0.01


def clear_clutter(ctx: Context, thing: Clutter, others: list[Obstacle]) -> None:
    """Grip `thing` across its top, where the arm reaches it and the open fingers come down
    clear of the placed blocks, lift it as high as the longest block hangs and let it go over
    a clear spot (from that high it falls over)."""
    x, y = thing.top.x, thing.top.y
    where = f"at ({x:.3f}, {y:.3f}), {thing.top.z * 1000:.0f} mm high"
    specs = ctx.specs
    length = max(max(spec.size[:2]) for spec in specs)
    skills = ctx.config.skills
    grip = Pose(x, y, thing.top.z - CLUTTER_GRIP, thing.top.yaw)
    tool = Pose(x, y, grip.z + skills.grasp_above_center, grip.yaw)
    opening = thing.width + skills.pregrasp_margin
    above = Pose(x, y, max(ctx.agent.clear_z, tool.z), grip.yaw)
    if not (ctx.agent.reaches(tool) and ctx.agent.reaches(above)):
        # where the arm cannot grip it (by its own base, say): left where it is, not tried
        detail = f"something no block explains {where}, out of the arm's reach"
        ctx.journal.noticed("clutter", None, None, detail, thing.top.position)
        return
    if not fingers_clear(tool, opening, ctx.agent.hand, ctx.world.standing):
        detail = f"something no block explains {where}, with no room to grip it"
        ctx.journal.noticed("clutter", None, None, detail, thing.top.position)
        return
    ctx.journal.noticed(
        "clutter", None, None, f"something no block explains {where}", thing.top.position
    )
    # a spot with room for it to fall over whichever way: a block's length all round
    spec = BlockSpec((2 * length, thing.width, min(s.size[2] for s in specs)))
    # it may hang from the fingers by its whole length once lifted; let go with its lowest
    # point half a length up, it falls over rather than stand on its end
    below = max(grip.z - thing.bottom, length)
    block = BlockPose("clutter", grip, spec)
    set_aside(ctx, block, thing.width, below, others, lift=length, drop=length / 2)
