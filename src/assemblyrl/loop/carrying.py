"""Carrying: the waypoints of a carry made clear of the blocks the robot knows of, which loose
blocks can be picked, and how a carry's retreat leaves the build and blends into the next.

Blocks lie wherever faults leave them, beside the build too, so each pick is made clear of the
blocks known (`assemblyrl.clearance`): the empty fingers' travel ends high enough over the block
that their tips pass over what stands near the way, and the block is gripped where the open
fingers come down clear of its neighbours (one with no such grip waits while others fill the
slots).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from assemblyrl.backends.base import first_move
from assemblyrl.clearance import fingers_clear, reach_height
from assemblyrl.loop.context import Context
from assemblyrl.loop.world import SAME_BLOCK, Obstacle
from assemblyrl.skills import Waypoint
from assemblyrl.types import BlockPose, Pose
from assemblyrl.viewpoints import clearing_height

#: the pick-and-place's descent to the block, and its lowering into the slot
#: (`skills.pick_place`)
DESCENT = 2
LOWER = 6
#: a grip moved off a block's centre: this fraction of its length, then this (the Panda's
#: 22 mm fingers then span 14-36 mm of a Jenga block's 37.5 mm half)
GRASP_SHIFT = 0.25
GRASP_FAR = 1 / 3


def grasp_offsets(ctx: Context, block: BlockPose) -> list[float]:
    """Where along its long axis to grip `block`, in the order to try: at its centre, then
    a quarter of its length from the centre either way, then a third (the fingers still
    wholly on it: for a block lying turned against the build, its far end); where a descent
    was blocked at it, first a quarter away from the nearest block known beside it (the other
    way on each try after)."""
    length = max(block.spec.size[:2])
    quarter, third = GRASP_SHIFT * length, GRASP_FAR * length
    tries = ctx.world.blocked_at(block)
    if not tries:
        return [0.0, quarter, -quarter, third, -third]
    axis = np.array([math.cos(block.pose.yaw), math.sin(block.pose.yaw)])
    here = np.asarray(block.pose.position[:2])
    others = [pose.position[:2] for pose, _ in ctx.world.known()]
    others = [xy for xy in others if math.dist(xy, here) > SAME_BLOCK]
    side = 1.0
    if others:
        nearest = min(others, key=lambda xy: math.dist(xy, here))
        side = -1.0 if float((np.asarray(nearest) - here) @ axis) > 0 else 1.0
    if tries % 2 == 0:
        side = -side
    return [side * quarter, -side * quarter, side * third, -side * third, 0.0]


def carry_waypoints(
    ctx: Context, block: BlockPose, slot_id: str, start: Pose, also: Sequence[Obstacle] = ()
) -> list[Waypoint]:
    """The carry of `block` into `slot_id` with the tool at `start`: gripped at the first of
    `grasp_offsets` where the open fingers come down clear of the blocks known beside it
    (`clearance.fingers_clear`; else the first clear of the placed ones, else the first), and
    reached no lower than clears the blocks known near the way there
    (`clearance.reach_height`); `also`: blocks about to be there, ``(pose, spec)``."""
    carrier, agent = ctx.agent.carrier, ctx.agent
    others = ctx.world.obstacles(block, also)
    offsets = grasp_offsets(ctx, block)
    standing = ctx.world.standing
    # where none is clear of every block, the first clear of the placed ones
    offset = next(
        (o for o in offsets if _fingers_clear(ctx, block, slot_id, o, others)),
        next((o for o in offsets if _fingers_clear(ctx, block, slot_id, o, standing)), offsets[0]),
    )
    pick = carrier.waypoints(block, slot_id, offset)[DESCENT].pose
    reach = reach_height(start, pick, others, agent.fingertip_depth)
    waypoints = carrier.waypoints(block, slot_id, offset, reach)
    if reach > 0.0 and not agent.reaches(waypoints[1].pose):
        # the arm cannot be sent there (far out, the arm cannot rise as high): the plain
        # approach, as before there was anything in the way
        return carrier.waypoints(block, slot_id, offset)
    return waypoints


def on_build(ctx: Context, waypoints: Sequence[Waypoint]) -> bool:
    """Whether a carry's open fingers come down on a placed block."""
    return not clear_of(ctx, waypoints, ctx.world.standing)


def clear_of(ctx: Context, waypoints: Sequence[Waypoint], others) -> bool:
    """Whether a carry's open fingers come down to its grasp clear of `others`."""
    grasp, opening = waypoints[DESCENT].pose, waypoints[0].width
    return fingers_clear(grasp, opening, ctx.agent.hand, others)


def _fingers_clear(ctx: Context, block: BlockPose, slot_id: str, offset: float, others) -> bool:
    return clear_of(ctx, ctx.agent.carrier.waypoints(block, slot_id, offset), others)


def graspable(
    ctx: Context, block: BlockPose, slots: Sequence[str], also: Sequence[Obstacle] = ()
) -> bool:
    """Whether the open fingers can come down to `block` clear of the blocks known beside
    it (and `also`), gripping it at any of `grasp_offsets`, for a slot of its size among
    `slots` (the grip's line is the block's, whichever slot)."""
    slot = next((s for s in slots if ctx.structure.slot(s).block == block.spec), None)
    if slot is None:
        return True
    others = ctx.world.obstacles(block, also)
    return any(_fingers_clear(ctx, block, slot, o, others) for o in grasp_offsets(ctx, block))


def pickable(ctx: Context, remaining: Sequence[str]) -> list[BlockPose]:
    """The loose blocks to plan with: those no descent was blocked at and the open fingers
    can come down to clear of the blocks beside them, if they are enough for the empty
    slots (picking them may free the others); else those no descent was blocked at, if
    enough; else all."""
    loose = list(ctx.world.loose.values())
    need = Counter(ctx.structure.slot(s).block for s in remaining)
    unblocked = [b for b in loose if not ctx.world.blocked_at(b)]
    clear = [b for b in unblocked if graspable(ctx, b, remaining)]
    for choice in (clear, unblocked):
        have = Counter(b.spec for b in choice)
        if all(have[spec] >= n for spec, n in need.items()):
            return choice
    return loose


def following(
    ctx: Context, after: tuple[str, str] | None, retreat: Pose, placed: Obstacle
) -> Waypoint | None:
    """The move the retreat (to `retreat`) from a slot blends into: the first move of the
    next carry, `after` (the glance at the block is taken as the retreat ends), if its block
    is still loose, with the block just `placed` (pose, spec) in its slot; else none (the arm
    stops)."""
    block = ctx.world.loose.get(after[0]) if after else None
    if block is None or not graspable(ctx, block, [after[1]], [placed]):
        return None  # none, or one slid clear first (`slide.slide_flat_clear`)
    return first_move(carry_waypoints(ctx, block, after[1], retreat, [placed]))


def clearing_retreat(ctx: Context, retreat: Waypoint, slot_id: str) -> Waypoint:
    """The retreat from a slot, straight up until the tool clears every block top that
    stands by `INSPECT_CLEARANCE` (the height the slot's view would have): the glance is
    taken there, and the free travel to the next block leaves from there (from lower, a
    joint-space travel can cut down through the courses below; the view's rise used to keep
    it clear)."""
    slots = (*ctx.world.placed, slot_id)
    clear = clearing_height(ctx.structure, ctx.layout, slots)
    pose = retreat.pose
    if pose.z >= clear:
        return retreat
    return replace(retreat, pose=Pose(pose.x, pose.y, clear, pose.yaw))
