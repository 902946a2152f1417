"""Push a block lying on a side over onto a broad face, from a side where the closed fingers
come down clear of the blocks standing and it lands clear of every block known; where there
is no such side, slide it clear of the build or set it down on its side where there is room."""

from __future__ import annotations

from collections.abc import Sequence

from assemblyrl.clearance import corners, gap, overlap_area
from assemblyrl.loop.context import Context
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.recovery.set_aside import set_aside
from assemblyrl.loop.recovery.slide import LAND_ROOM, ON_TABLE, slide_lying_clear
from assemblyrl.loop.tasks import Handle
from assemblyrl.loop.world import Obstacle, same_place
from assemblyrl.skills import push_start, tip_over, tipped_pose
from assemblyrl.types import BlockPose

#: closed fingers coming down to push need this much room (m) from any standing block's side
PUSH_ROOM = 0.02
#: the closed fingers' descent beside a block `skills.tip_over` pushes over (the push follows)
PUSH_DESCENT = 2


def _room(point: tuple[float, float], known: Sequence[Obstacle]) -> bool:
    """No known block's footprint comes within `PUSH_ROOM` of `point`."""
    return all(gap(point, pose, spec) >= PUSH_ROOM for pose, spec in known)


def push_room(block: BlockPose, side: int, standing, loose=()) -> bool:
    """Whether the closed fingers can come down `PUSH_ROOM` from every `standing` block
    (pose, spec) to push `block` (on its side) over from `side`, and it lands with as much
    room from them, and `LAND_ROOM` from every `loose` one."""
    if not _room(push_start(block.pose, block.spec, side), standing):
        return False
    landed = tipped_pose(block.pose, block.spec, side)
    return not any(
        overlap_area(corners(landed, block.spec, room), corners(*other)) > 0.0
        for others, room in ((standing, PUSH_ROOM), (loose, LAND_ROOM))
        for other in others
    )


def pushes(ctx: Context, block: BlockPose, others: Sequence[Obstacle]) -> dict[int, Handle]:
    """The pushes that would turn `block` over, by the side they push from: those whose
    fingers come down clear and whose block lands clear (`push_room`); none for a block on its
    side on top of something (it would fall on)."""
    known = ctx.world.standing
    sides = (1, -1) if on_table(block) else ()
    loose = [o for o in others if o not in known and not same_place(o[0], block.pose)]
    depth, clear, skills = ctx.agent.fingertip_depth, ctx.agent.clear_z, ctx.config.skills
    return {
        side: Handle(
            block.id, tip_over(block.id, block.pose, block.spec, side, depth, clear, skills)
        )
        for side in sides
        if push_room(block, side, known, loose)
    }


def reachable(ctx: Context, tasks: dict[int, Handle]) -> dict[int, Handle]:
    """Those of `tasks` where the arm reaches every pose of the push (near its base, the rise
    from the block can take a joint past its limit)."""
    return {
        side: task
        for side, task in tasks.items()
        if all(ctx.agent.reaches(w.pose) for w in task.waypoints if w.pose is not None)
    }


def on_table(block: BlockPose) -> bool:
    """Whether a block on its side lies on the table (not on top of something)."""
    return block.pose.z <= min(block.spec.size[:2]) / 2 + ON_TABLE


def push_over(ctx: Context, fallen: Sequence[BlockPose], others: list[Obstacle]) -> None:
    """Push each of `fallen` over (`pushes` the arm `reachable`), or, with no push to make,
    slide it along clear of the build it lies against (`slide.slide_lying_clear`) or, where it
    can be gripped or there is no way, set it down on its side where there is room; each one's
    new place is added to `others`."""
    for block in fallen:
        roomy = pushes(ctx, block, others)
        free = reachable(ctx, roomy)
        if not free:
            _cannot_push(ctx, block, others, bool(roomy))
            continue
        detail = f"block {block.id} lies on a side"
        ctx.journal.noticed("fallen", None, block.id, detail, block.pose.position)
        side, task = next(iter(free.items()))
        done = ctx.do(task, recovery=True)
        if done.failure is not None and done.failed_at in task.waypoints[PUSH_DESCENT:-1]:
            # the closed fingers came down on something, or the push stopped short: up, and
            # the next look tells where it is
            ctx.journal.noticed("blocked", None, block.id, done.failure)
            ctx.rise("", block.id)
        elif done.failure is not None:
            raise GiveUp(done.failure)
        others.append((tipped_pose(block.pose, block.spec, side), block.spec))


def _cannot_push(ctx: Context, block: BlockPose, others: list[Obstacle], roomy: bool) -> None:
    """A block on its side with no push to make (`roomy`: one had room, out of reach): slid
    clear, or set down on its side."""
    if not on_table(block):
        why = f"on something, {block.pose.z * 1000:.0f} mm up"
    elif roomy:
        why = "where the arm cannot push it over"
    else:
        why = "with no room beside it to push it over"
    detail = f"block {block.id} lies on a side, {why}"
    ctx.journal.noticed("fallen", None, block.id, detail, block.pose.position)
    known = ctx.world.standing
    slid = slide_lying_clear(ctx, block, known, others) if on_table(block) else None
    if slid is not None:  # the next look sees it in the open, to push over
        others.append((slid, block.spec))
        return
    # gripped across its thickness; its lowest point is half its width down
    width, thickness = min(block.spec.size[:2]), block.spec.size[2]
    set_aside(ctx, block, thickness, width / 2, others)
