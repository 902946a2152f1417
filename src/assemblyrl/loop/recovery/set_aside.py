"""Set a block aside: pick it up (or take the one held) and let it go low where none of the
blocks known lies."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from assemblyrl.backends.base import Executed
from assemblyrl.loop.context import Context
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.recovery.held import let_go_if_held
from assemblyrl.loop.tasks import Handle
from assemblyrl.loop.world import Obstacle
from assemblyrl.skills import grip_yaw, put_down, set_down
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockPose, Pose
from assemblyrl.workcell import CellLayout

#: a block set aside goes where its centre is this far (m) from every other block's, beyond
#: the two blocks' half lengths
ASIDE_CLEARANCE = 0.015
#: candidate spots for it, on a grid this fine (m) over the pick area
ASIDE_GRID = 0.01
#: where the pick area has no room, it goes beside it, up to this far (m) beyond its edges
#: (a block's length and clearance beyond the blocks lying along them)
ASIDE_BEYOND = 0.12
#: the descent to a block `skills.set_down` picks up where it lies, the grasp, the lowering
#: of it to its spot, and the opening that lets it go
SET_DOWN_DESCENT = 2
SET_DOWN_GRASP = 3
SET_DOWN_LOWER = 6
SET_DOWN_RELEASE = 7
#: how many of `skills.set_down`'s waypoints come before its `skills.put_down` (the pick)
SET_DOWN_PICKING = 4
#: fingers open this much (m) wider than what they held have let go of it
RELEASE_FREE = 0.002


def free_spot(
    layout: CellLayout,
    block: BlockPose,
    others: Sequence[Obstacle],
    reaches: Callable[[tuple[float, float]], bool] = lambda xy: True,
    beyond: float = 0.0,
) -> tuple[float, float] | None:
    """The point of the pick area (grown by `beyond`, m, each way) farthest from every other
    block that the arm `reaches`, if it is far enough that `block` set down there, at any
    yaw, touches none (None otherwise). Where `block` lies now is no such point: a block set
    aside because it rests on another, seen nowhere else, would be set down on it again."""
    half = max(block.spec.size[:2]) / 2
    obstacles = [*others, (block.pose, block.spec)]
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    sx, sy = sx + 2 * beyond, sy + 2 * beyond
    xs = np.arange(cx - sx / 2 + half, cx + sx / 2 - half + 1e-9, ASIDE_GRID)
    ys = np.arange(cy - sy / 2 + half, cy + sy / 2 - half + 1e-9, ASIDE_GRID)
    spots = []
    for x in xs:
        for y in ys:
            gap = min(
                (
                    math.dist((x, y), pose.position[:2]) - half - max(spec.size[:2]) / 2
                    for pose, spec in obstacles
                ),
                default=math.inf,
            )
            if gap >= ASIDE_CLEARANCE:
                spots.append((gap, (float(x), float(y))))
    spots.sort(key=lambda spot: -spot[0])
    return next((xy for _, xy in spots if reaches(xy)), None)


def aside_spot(
    layout: CellLayout,
    structure: Structure,
    block: BlockPose,
    others: Sequence[Obstacle],
    reaches: Callable[[tuple[float, float]], bool],
) -> tuple[float, float] | None:
    """Where to set `block` down (`free_spot`): in the pick area, or where it has no room
    (blocks a person added fill it), beside it within `ASIDE_BEYOND`, clear of every slot's
    place as well (the searches beyond the pick area find it there, if it is needed)."""
    spot = free_spot(layout, block, others, reaches)
    if spot is not None:
        return spot
    slots = [(layout.slot_pose(s), s.block) for s in structure.slots]
    return free_spot(layout, block, [*others, *slots], reaches, ASIDE_BEYOND)


def set_aside_task(
    ctx: Context,
    block: BlockPose,
    grip_width: float,
    below_centre: float,
    others: Sequence[Obstacle],
    lift: float = 0.0,
    drop: float = 0.0,
) -> tuple[Handle, tuple[float, float]] | None:
    """The task that picks `block` up across `grip_width` and lets it go low at a free spot
    (`skills.set_down`), and the spot; None where the pick area has no room for it.
    `below_centre` is how far its lowest point is below its centre; it travels `lift` (m)
    higher than the usual clearing height and is let go `drop` (m) higher than low."""
    clear, yaw = ctx.agent.clear_z + lift, grip_yaw(block.pose.yaw, math.pi)  # as set_down
    # where the arm reaches at the travel's height: one set down on its side is pushed over
    # there next, and near the arm's base the rise from it takes a joint past its limit
    spot = aside_spot(
        ctx.layout,
        ctx.structure,
        block,
        others,
        lambda xy: ctx.agent.reaches(Pose(*xy, clear, yaw)),
    )
    if spot is None:
        return None
    skills = ctx.config.skills
    grasp_z = block.pose.z + skills.grasp_above_center
    below_tool = skills.grasp_above_center + below_centre
    waypoints = set_down(
        block.id, block.pose, grip_width, grasp_z, below_tool + drop, spot, clear, skills
    )
    return Handle(block.id, waypoints), spot


def set_aside(
    ctx: Context,
    block: BlockPose,
    grip_width: float,
    below_centre: float,
    others: list[Obstacle],
    lift: float = 0.0,
    drop: float = 0.0,
    blind: bool = False,
) -> bool:
    """Set `block` aside (`set_aside_task`) and add it where it was let go to `others`.
    `blind`: a pick where no look has seen it (`recovery.dismantle`): fingers that come down
    on something else or close on nothing there rise again, nothing noticed (it lies
    elsewhere, or under what is in the way). Whether it came away from where it lay (a block
    that slipped out of the fingers on the way lies somewhere about it, for the next search:
    not at its spot, and if it was lost from the build it is so still)."""
    planned = set_aside_task(ctx, block, grip_width, below_centre, others, lift, drop)
    if planned is None:
        ctx.journal.noticed(
            "no room", None, block.id, f"no room in the pick area for block {block.id}"
        )
        return False
    task, spot = planned
    done = ctx.do(task, recovery=True)
    picking = (task.waypoints[SET_DOWN_DESCENT], task.waypoints[SET_DOWN_GRASP])
    if blind and done.failure is not None and any(done.failed_at is w for w in picking):
        ctx.rise("", block.id)  # something else in the way, or nothing there
        return False
    landed = _landed(ctx, block, task, done, grip_width)
    if landed and not done.lost_hold:
        pose = Pose(*spot, block.spec.size[2] / 2, block.pose.yaw)
        ctx.world.set_down(block.id, pose)
        others.append((pose, block.spec))
    return landed


def put_aside_held(ctx: Context, block: BlockPose, shift: tuple[float, float]) -> bool:
    """Take `block`, held flat with the tool where it stopped (`shift` off the block's centre,
    in the world's x and y), up and over so that its centre comes to the free spot of the pick
    area farthest from every block known, and let it go low there (`skills.put_down`); the
    next search sees where it lies. Whether it slipped out of the fingers on the way."""
    tool, skills = ctx.agent.tool_pose(), ctx.config.skills
    clear = ctx.agent.clear_z
    centre = (tool.x - shift[0], tool.y - shift[1])
    here = BlockPose(block.id, Pose(*centre, block.pose.z, tool.yaw), block.spec)

    def reaches(xy: tuple[float, float]) -> bool:
        return ctx.agent.reaches(Pose(xy[0] + shift[0], xy[1] + shift[1], clear, tool.yaw))

    spot = aside_spot(ctx.layout, ctx.structure, here, ctx.world.known(), reaches)
    if spot is None:
        raise GiveUp(f"no room in the pick area to put down block {block.id}, held")
    grip_width = min(block.spec.size[:2])
    below_tool = skills.grasp_above_center + block.spec.size[2] / 2
    over = (spot[0] + shift[0], spot[1] + shift[1])
    waypoints = put_down(block.id, tool, grip_width, below_tool, over, clear, skills)
    task = Handle(block.id, waypoints)
    done = ctx.do(task, recovery=True)
    if _landed(ctx, block, task, done, grip_width, SET_DOWN_PICKING) and not done.lost_hold:
        ctx.world.set_down(block.id, Pose(*spot, block.spec.size[2] / 2, tool.yaw))
    return done.lost_hold


def _landed(
    ctx: Context, block: BlockPose, task: Handle, done: Executed, grip_width, skipped: int = 0
) -> bool:
    """What came of a set-aside: whether the block is taken to lie at its spot now.
    `skipped`: how many of `skills.set_down`'s first waypoints the task leaves out (a block
    already held is not picked)."""

    def waypoint(index: int):
        return task.waypoints[index - skipped] if index >= skipped else None

    def failed_at(index: int) -> bool:
        at = waypoint(index)
        return done.failure is not None and at is not None and done.failed_at is at

    if failed_at(SET_DOWN_DESCENT):
        # the open fingers came down on something beside it: leave it, for the next look to
        # see it, perhaps otherwise
        ctx.journal.noticed("blocked", None, block.id, done.failure)
        ctx.rise("", block.id)
        return False
    if failed_at(SET_DOWN_LOWER) and not done.lost_hold:
        # it came down on something at its spot that no look had shown (a block the last
        # search could not make out): let it go there, low as it is; the next look sees it
        ctx.journal.noticed("blocked", None, block.id, done.failure)
        release = waypoint(SET_DOWN_RELEASE)
        opened = ctx.agent.arm.grip(release.width, f"{release.label} where it stopped")
        ctx.record(task, opened.timesteps, opened.failure, True)
        ctx.rise("", block.id)
        return False
    if failed_at(SET_DOWN_RELEASE):
        # a finger caught on it as they opened, low over the table: open once more if they
        # still pinch it, then rise from it; the next look sees where it is
        ctx.journal.noticed("release blocked", None, block.id, done.failure)
        if ctx.agent.arm.gripper_width() < grip_width + RELEASE_FREE:
            release = waypoint(SET_DOWN_RELEASE)
            opened = ctx.agent.arm.grip(release.width, f"{release.label} again")
            ctx.record(task, opened.timesteps, opened.failure, True)
        ctx.rise("", block.id)
        return True
    if failed_at(0) and let_go_if_held(ctx, waypoint(0), done):
        return False
    if done.failure is not None and not done.lost_hold:
        raise GiveUp(done.failure)
    if done.lost_hold:  # it fell on the way aside: the next look finds it where it lies
        ctx.journal.noticed("dropped", None, block.id, done.failure)
    return True


def set_aside_flat(ctx: Context, block: BlockPose, others: list[Obstacle]) -> bool:
    """`set_aside` for a block lying flat: gripped across its width, its bottom half its
    height down."""
    return set_aside(ctx, block, min(block.spec.size[:2]), block.spec.size[2] / 2, others)
