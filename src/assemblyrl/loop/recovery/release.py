"""Release again: the fingers stopped short as they opened (a finger pad caught on the block
just placed). Close on the block again, lift a little and open once more, then retreat as the
carry would have; the inspection tells whether the block stayed."""

from __future__ import annotations

from assemblyrl.backends.base import Executed, run_waypoints
from assemblyrl.loop.context import Context
from assemblyrl.loop.inspection import recheck
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.recovery.set_aside import RELEASE_FREE
from assemblyrl.loop.search import look
from assemblyrl.loop.tasks import Carry
from assemblyrl.skills import RELEASE, Action, Waypoint
from assemblyrl.types import Pose

#: a release that stuck opens again this much higher (m): the block drops no further
RELEASE_LIFT = 0.003


def blocked_release(waypoint: Waypoint | None) -> bool:
    """The failed action was the release (the grip that opens and waits, holding nothing)."""
    return (
        waypoint is not None
        and waypoint.action is Action.GRIP
        and waypoint.min_hold is None
        and waypoint.wait
    )


def release_again(ctx: Context, task: Carry, done: Executed) -> bool:
    """Release `task`'s block again after `done` stopped at its release (see the module);
    whether to plan again (the block was gone, or caught again: where it is and what it
    knocked the next looks tell)."""
    block, slot_id, waypoints = task.block, task.slot, task.waypoints
    journal, arm = ctx.journal, ctx.agent.arm
    journal.noticed("release blocked", slot_id, block.id, done.failure)
    grasp, release, retreat = waypoints[3], done.failed_at, waypoints[-1]
    regrip = arm.grip(0.0, f"grip block {block.id} again", grasp.min_hold)
    steps, failure = regrip.timesteps, regrip.failure
    lifted = None
    if regrip.ok:  # open again from a little higher: the pads leave the block's edges
        here = arm.tool_pose()
        up = Pose(here.x, here.y, here.z + RELEASE_LIFT, here.yaw)
        lifted = arm.move(Waypoint(Action.MOVE, f"lift block {block.id} a little", up))
        opened = arm.grip(release.width, f"{RELEASE} {block.id} again")
        steps += lifted.timesteps + opened.timesteps
        failure = lifted.failure or opened.failure
        free = min(block.spec.size[:2]) + RELEASE_FREE
        if lifted.ok and not opened.ok and (opened.width or 0.0) >= free:
            # short of the width asked for, but clear of the block: go on, and let the
            # inspection tell whether it stayed
            journal.noticed("release blocked", slot_id, block.id, opened.failure)
            failure = None
    if failure is None:
        left = run_waypoints(arm, [retreat], task.following)
        steps, failure = steps + left.timesteps, left.failure
    ctx.record(task, steps, failure, True)
    if not regrip.ok:
        journal.noticed("missing", slot_id, block.id, regrip.failure)
        ctx.rise(slot_id, block.id)
        look(ctx, recovery=True)
        return True
    if failure is not None and not lifted.ok:
        raise GiveUp(failure)
    if failure is not None:
        # caught again: rise from it all the same (it comes along, or falls back); where it
        # is and what it knocked the next looks tell
        journal.noticed("release blocked", slot_id, block.id, failure)
        ctx.rise(slot_id, block.id)
        recheck(ctx)
        look(ctx, recovery=True)
        return True
    return False
