"""Release again: the fingers stopped short as they opened, the block still held (the finger
pads caught on the block just placed: in PyBullet their convex hulls bite half a millimetre into
its faces and hold it at 16 N, and it rides up with them). The block is free only when the
fingers reach the width asked for. First press the block back onto its support, a little lower,
and open again: the pads slide down its faces off what they caught on. Short again: close on
the block, lift a little and open once more. Short a third time: the arm rises from it all the
same and the looks tell where the block is. Then retreat as the carry would have; the
inspection tells whether the block stayed."""

from __future__ import annotations

from assemblyrl.backends.base import Executed, run_waypoints
from assemblyrl.loop.context import Context
from assemblyrl.loop.inspection import recheck
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.search import look
from assemblyrl.loop.tasks import Carry
from assemblyrl.skills import RELEASE, Action, Waypoint
from assemblyrl.types import Pose

#: a release that stuck presses this much lower (m) and opens again; the block rests on its
#: support, so the tool comes down along its faces (from seed 38 of the wall: pressed 2 mm,
#: the pads that held its faces let go)
RELEASE_PRESS = 0.002
#: a release still stuck opens again this much higher (m), after closing on the block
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
    release, retreat = done.failed_at, waypoints[-1]
    if arm.gripper_width() > release.width:
        # the fingers stopped wider than the release opens to: they held it across more than
        # its width (along its length, or two blocks at once), and closed in as they "opened":
        # open them wide instead, and retreat as the carry would have
        opened = arm.grip(ctx.agent.hand.stroke, f"{RELEASE} {block.id} wide")
        steps, failure = opened.timesteps, opened.failure
        if failure is None:
            left = run_waypoints(arm, [retreat], task.following)
            steps, failure = steps + left.timesteps, left.failure
        ctx.record(task, steps, failure, True)
        if failure is not None:
            # they cannot open out (a block beside them in the build): rise all the same; where
            # the block is and what it knocked the next looks tell
            journal.noticed("release blocked", slot_id, block.id, failure)
            ctx.rise(slot_id, block.id)
            recheck(ctx)
            look(ctx, recovery=True)
            return True
        return False
    here = arm.tool_pose()
    down = Pose(here.x, here.y, here.z - RELEASE_PRESS, here.yaw)
    pressed = arm.move(Waypoint(Action.MOVE, f"press block {block.id} onto its support", down))
    steps, failure, regrip, lifted = pressed.timesteps, pressed.failure, None, pressed
    if pressed.ok:
        opened = arm.grip(release.width, f"{RELEASE} {block.id} pressed")
        steps, failure = steps + opened.timesteps, opened.failure
    if failure is not None:  # still held: grip it again and open from a little higher
        journal.noticed("release blocked", slot_id, block.id, failure)
        regrip = arm.grip(0.0, f"grip block {block.id} again", waypoints[3].min_hold)
        steps, failure = steps + regrip.timesteps, regrip.failure
        if regrip.ok:
            here = arm.tool_pose()
            up = Pose(here.x, here.y, here.z + RELEASE_LIFT, here.yaw)
            lifted = arm.move(Waypoint(Action.MOVE, f"lift block {block.id} a little", up))
            opened = arm.grip(release.width, f"{RELEASE} {block.id} again")
            steps += lifted.timesteps + opened.timesteps
            failure = lifted.failure or opened.failure
    if failure is None:
        left = run_waypoints(arm, [retreat], task.following)
        steps, failure = steps + left.timesteps, left.failure
    ctx.record(task, steps, failure, True)
    if regrip is not None and not regrip.ok:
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
