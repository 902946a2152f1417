"""Slide a block the open fingers cannot come down to (lying flat, or on a side, against the
build) along its length until it is clear of the standing blocks it lies against."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assemblyrl.clearance import corners, fingers_clear, footprint_gap, top
from assemblyrl.loop.carrying import graspable
from assemblyrl.loop.context import Context
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.tasks import Handle
from assemblyrl.skills import SLIDE_HEIGHT, Waypoint, slide_along, slide_shape
from assemblyrl.structures.spec import Hand
from assemblyrl.types import BlockPose, BlockSpec, Pose

#: a block on its side is slid along until its end is this far (m) past the standing blocks
#: it lay against, ...
SLIDE_ROOM = 0.03
#: ... if that is at most this far (m)
SLIDE_MAX = 0.25
#: standing blocks this close (m) to a block on its side are what it lies against
SLIDE_NEAR = 0.03
#: the closed fingers come down behind it this far (m) from every standing block at least
#: (they come down beside what it lies against, as close as it lies)
SLIDE_FINGER_ROOM = 0.001
#: the closed fingers' descent behind a block `skills.slide_along` slides (the push follows)
SLIDE_DESCENT = 2
#: a block lying on a side whose centre is this much (m) above where it would lie on the
#: table rests on something
ON_TABLE = 0.005
#: a block slid lands this far (m) from every other block
LAND_ROOM = 0.005


@dataclass(frozen=True)
class SlidePlan:
    """A slide `slide_plan` chose: which way along the block's length, how far (m), which
    way across it the fingers overhang (away from what it lies against), and its waypoints
    (`skills.slide_along`)."""

    direction: int
    distance: float
    away: tuple[float, float]
    waypoints: tuple[Waypoint, ...]
    #: where the block lies once slid
    end: Pose


def slide_plan(
    block: BlockPose,
    standing,
    others,
    hand: Hand,
    clear_z: float,
    reaches=lambda pose: True,
    on_side: bool = True,
) -> SlidePlan | None:
    """How to slide `block` (on its side, or flat) clear of the `standing` blocks it lies
    against: the shorter way along its length whose start has room for the closed fingers,
    whose end lands clear of `others`, and where the arm `reaches` every pose of the slide and
    the tool over the block where it ends (it is handled there next: gripped, or pushed over);
    None if neither way does."""
    length, thickness, stand = slide_shape(block.spec, on_side)
    lying = (block.pose, BlockSpec((length, thickness, stand), block.spec.mass))
    near = [o for o in standing if footprint_gap(lying, o) < SLIDE_NEAR]
    if not near:
        return None
    c, s = math.cos(block.pose.yaw), math.sin(block.pose.yaw)
    axis, across = np.array([c, s]), np.array([-s, c])
    here = np.asarray(block.pose.position[:2])
    points = np.concatenate([corners(*o) for o in near]) - here
    along = points @ axis
    side = float(np.mean((np.asarray([o[0].position[:2] for o in near]) - here) @ across))
    away = tuple(float(v) for v in (-across if side > 0 else across))
    # its trailing end goes `SLIDE_ROOM` past their far extent along it, one way or the other
    ways = sorted(
        (
            (1, float(along.max()) + SLIDE_ROOM + length / 2),
            (-1, length / 2 - float(along.min()) + SLIDE_ROOM),
        ),
        key=lambda way: way[1],
    )
    # the closed fingers' footprint, as thick as they are at the top of the tallest block near
    tallest = max(top(*o) for o in near)
    finger = BlockSpec(
        (2 * hand.thickness(tallest - SLIDE_HEIGHT * stand), hand.finger_width, stand)
    )
    for direction, distance in ways:
        if distance > SLIDE_MAX:
            continue
        waypoints = tuple(
            slide_along(
                block.id, block.pose, block.spec, direction, distance, away, hand, clear_z, on_side
            )
        )
        down = waypoints[SLIDE_DESCENT].pose  # where the closed fingers come down
        start = (Pose(down.x, down.y, stand / 2, block.pose.yaw), finger)
        end = Pose(*(here + direction * distance * axis), block.pose.z, block.pose.yaw)
        if any(footprint_gap(start, o) < SLIDE_FINGER_ROOM for o in standing):
            continue
        if any(
            footprint_gap((end, lying[1]), o) < LAND_ROOM for o in others if o[0] is not block.pose
        ):
            continue
        poses = [w.pose for w in waypoints if w.pose is not None]
        if not all(map(reaches, [*poses, Pose(end.x, end.y, clear_z, down.yaw)])):
            continue
        return SlidePlan(direction, distance, away, waypoints, end)
    return None


def slide_flat_clear(ctx: Context, block: BlockPose, slot_id: str) -> bool:
    """Slide a flat block the open fingers cannot come down to, clear of the standing
    blocks it lies against, where there is a way (`slide_plan`), at most
    `LoopSettings.max_slides` times; whether it was slid."""
    on_table = block.pose.z <= block.spec.size[2] / 2 + ON_TABLE
    world = ctx.world
    if not on_table or world.in_slots(block) or graspable(ctx, block, [slot_id]):
        return False  # one on the build, or in a slot's place, is gripped as it is
    agent = ctx.agent
    plan = slide_plan(
        block,
        world.standing,
        world.obstacles(block),
        agent.hand,
        agent.clear_z,
        agent.reaches,
        on_side=False,
    )
    return plan is not None and slide(ctx, block, plan, on_side=False) is not None


def slide_lying_clear(ctx: Context, block: BlockPose, standing, others) -> Pose | None:
    """Slide a block on its side along its length until it is clear of the standing blocks
    it lies against, where the open fingers cannot come down beside it to set it aside and
    there is a way (`slide_plan`), at most `LoopSettings.max_slides` times; where it was slid
    to, or None."""
    skills, agent = ctx.config.skills, ctx.agent
    grasp_z = block.pose.z + skills.grasp_above_center  # as `set_aside` grips it
    grasp = Pose(*block.pose.position[:2], grasp_z, block.pose.yaw)
    opening = block.spec.size[2] + skills.pregrasp_margin  # across its thickness
    if fingers_clear(grasp, opening, agent.hand, standing):
        return None  # it can be gripped where it lies
    plan = slide_plan(block, standing, others, agent.hand, agent.clear_z, agent.reaches)
    return None if plan is None else slide(ctx, block, plan, on_side=True)


def slide(ctx: Context, block: BlockPose, plan: SlidePlan, on_side: bool) -> Pose | None:
    """Carry out a `slide_plan`, if the block has been slid fewer than `max_slides` times
    where it lies now; where it ends, or None."""
    here = block.pose.position[:2]
    if ctx.world.slid_from(here) >= ctx.settings.max_slides:
        return None
    where = "on its side" if on_side else "flat"
    detail = (
        f"block {block.id}, {where}, slid {plan.distance * 1000:.0f} mm along, clear of the build"
    )
    ctx.journal.noticed("cramped", None, block.id, detail)
    done = ctx.do(Handle(block.id, list(plan.waypoints)), recovery=True)
    ctx.world.slid_away(here)
    if done.failure is not None and done.failed_at is plan.waypoints[SLIDE_DESCENT]:
        # the closed fingers came down on something: up, and the next look tells
        ctx.journal.noticed("blocked", None, block.id, done.failure)
        ctx.rise("", block.id)
        return block.pose
    if done.failure is not None and done.failed_at is plan.waypoints[SLIDE_DESCENT + 1]:
        # the push stopped short (the block, or the fingers, met something): up, and the
        # next look tells where it went
        ctx.journal.noticed("blocked", None, block.id, done.failure)
        ctx.rise("", block.id)
        return plan.end
    if done.failure is not None:
        raise GiveUp(done.failure)
    return plan.end
