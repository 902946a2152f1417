"""Inspecting: a look at each block just placed, judged against its slot with the scorer's
own tolerances (a glance as the retreat ends; the slot's own view where that does not settle
it), the recheck of the build after something may have knocked it, and the final check of the
whole build before the robot calls it done.

Every frame of the build is also held against the build believed
(`vision.build_check.unlike`): a placed block that a frame shows elsewhere than believed (a
person moved it, something knocked it unseen), covered ones included by what shows of them,
is looked at again from its slot's view, the blocks on it taken off first."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from assemblyrl.judging import judge
from assemblyrl.loop.carrying import following
from assemblyrl.loop.context import Context
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.recovery.set_aside import set_aside_flat
from assemblyrl.loop.recovery.uncover import uncover
from assemblyrl.loop.search import OCCLUSION, look, over_slot
from assemblyrl.loop.tasks import Inspect
from assemblyrl.metrics import Verdict
from assemblyrl.perception import Build, Inspection
from assemblyrl.tasks import check_block
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.viewpoints import inspection_view
from assemblyrl.vision.build_check import Unlike

#: a glance at a block just placed settles it only within the position and yaw tolerances
#: by this much (m, degrees) to spare; a block nearer their edge is looked at from its view
GLANCE_SLACK = 0.003
GLANCE_TURN = 2.0

#: what `inspect` found: the block in its slot, the block lying flat out of tolerance where
#: it was seen (to carry again), or `REPLAN`: it is not there (the looks after it told where)
REPLAN = "replan"


def inspect(
    ctx: Context, block: BlockPose, slot_id: str, yaw: float, again: bool, after=None, placed=None
) -> BlockPose | str | None:
    """Judge `block` just placed in `slot_id` (see the module): None if it is in tolerance,
    the block as seen if it lies flat out of tolerance, `REPLAN` if it is not there. The
    slot's view has the tool at `yaw` and passes it on the way to the next carry, `after`
    (with the block just `placed` in its slot), if there is one."""
    # the blocks known around it, placed or loose: their top faces are not its
    beside = ctx.world.known()
    build = believed(ctx, (slot_id, ctx.layout.slot_pose(ctx.structure.slot(slot_id)), block.spec))
    seen, verdict = look_at(ctx, block, slot_id, None, beside, again, build=build)
    if seen.failure is None and not settles(ctx, seen, verdict, slot_id):
        # a block seen out of place is a fault's doing (or a false alarm): looking again is
        # recovery; one the glance could not make out is the price of glancing
        wrong = seen.estimate is not None and not seen.estimate.cut and not verdict.ok
        view = slot_view(ctx, slot_id, yaw)
        then = following(ctx, after, view, placed)  # that carry as it leaves the view
        seen, verdict = look_at(ctx, block, slot_id, view, beside, again or wrong, then, build)
    ctx.journal.verdict(verdict)
    ctx.world.judged(verdict)
    if seen.failure is not None:
        raise GiveUp(seen.failure)
    if verdict.ok:
        ctx.world.in_place(block, verdict)
        odd = patches(ctx, seen.unlike, but=slot_id)
        if verify(ctx, {s: u.describe() for s, u in odd.items()}, odd):
            look(ctx, recovery=True)  # where the blocks taken out are now
            return REPLAN
        return None
    if verdict.hidden:  # something rests on it (a block dropped onto it): believed there
        # under it, until what rests there is taken off and it is looked at again
        ctx.world.placed_in(slot_id, block)
        standing = len(ctx.world.placed)
        recheck(ctx, only=[slot_id])
        if len(ctx.world.placed) == standing:
            return None
        # not in place under what rested on it: what it lay on, in or beside the slot (a
        # block a person dropped that fell off the build), the search sees first
        look(ctx, recovery=True, first=(over_slot(ctx, slot_id),))
        return REPLAN
    lies_flat = verdict.whole and verdict.tilt <= math.radians(ctx.config.tolerances.tilt_deg)
    if lies_flat:
        ctx.journal.noticed("misplaced", slot_id, block.id, verdict.reason)
        return BlockPose(block.id, verdict.pose, block.spec)
    ctx.journal.noticed("missing", slot_id, block.id, verdict.reason)
    ctx.world.went_missing(slot_id, block)
    recheck(ctx)  # where it went, it may have knocked others
    # where it went, and what it may have landed on in or beside the slot, seen first
    look(ctx, recovery=True, first=(over_slot(ctx, slot_id),))
    return REPLAN


def settles(ctx: Context, seen: Inspection, verdict: Verdict, slot_id: str) -> bool:
    """Whether a glance settles a block: its face made out, within the tolerances by
    `GLANCE_SLACK` and `GLANCE_TURN` to spare (a glance sees part of the face, and what it
    makes of it may be off by a little)."""
    if not verdict.ok or seen.estimate is None or seen.estimate.cut:
        return False
    slot = ctx.structure.slot(slot_id)
    target, tolerances = ctx.layout.slot_pose(slot), ctx.config.tolerances
    estimate = seen.estimate
    check = check_block(
        slot_id, verdict.block, estimate.pose, estimate.tilt, target, slot.block, tolerances
    )
    return check.position_error_m <= tolerances.position - GLANCE_SLACK and (
        check.yaw_error_deg <= tolerances.yaw_deg - GLANCE_TURN
    )


def look_at(
    ctx: Context,
    block: BlockPose,
    slot_id: str,
    view,
    beside,
    recovery: bool,
    then=None,
    build: Build | None = None,
):
    """Look at `slot_id` from `view` for `block` (on the way to `then`, the move that comes
    next, if known; with the `build` believed, also at where the frame shows it otherwise)
    and judge what is seen: (the inspection, the robot's verdict)."""
    slot = ctx.structure.slot(slot_id)
    target = ctx.layout.slot_pose(slot)
    task = Inspect(block.id, slot_id, view, target, slot.block, beside, then, build)
    seen = ctx.do(task, recovery)
    for _ in range(seen.occluded):  # each frame something stood in (a hand): no slot's doing
        ctx.journal.noticed("occluded", None, None, OCCLUSION)
    return seen, judge(slot_id, block.id, seen, target, slot.block, ctx.config.tolerances)


def slot_view(ctx: Context, slot_id: str, yaw: float, also: Sequence[str] = ()) -> Pose:
    """The view straight down at a slot (`inspection_view`), the tool turned by `yaw`, clear
    of the filled slots' blocks and of those of `also`."""
    others = [s for s in dict.fromkeys((*ctx.world.placed, *also)) if s != slot_id]
    return inspection_view(ctx.structure, ctx.layout, ctx.agent.arm, slot_id, others, yaw)


def believed(ctx: Context, *also: tuple[str, Pose, BlockSpec]) -> dict:
    """The build believed: slot -> (pose, size) of each placed block where it was last seen,
    and of each of `also` (slot, pose, size: a block just let go in its slot)."""
    build = ctx.world.build()
    build.update({slot: (pose, spec) for slot, pose, spec in also})
    return build


def patches(ctx: Context, odd: Sequence[Unlike], but: str | None = None) -> dict[str, Unlike]:
    """The first of `odd` for each placed slot (not `but`), leaving out the patches where a
    slot's view found its block in place before (`WorldModel.dismissed`)."""
    out: dict[str, Unlike] = {}
    for u in odd:
        if u.slot != but and not ctx.world.was_dismissed(u.centre, u.z):
            out.setdefault(u.slot, u)
    return out


def verify(
    ctx: Context, suspects: Mapping[str, str], odd: Mapping[str, Unlike] | None = None
) -> bool:
    """Look again at each placed block a frame showed otherwise than believed (`suspects`:
    slot -> what was seen; `odd`: the patches of those that are patches): the blocks
    resting on a covered one taken off first (`take_off`), then each from its slot's view
    (`recheck`). A patch whose slot's block is in place after all is remembered as no placed
    block's (something loose beside the build). Whether any of them, or of those taken off,
    is out of its slot now."""
    world, odd = ctx.world, odd or {}
    slots = [s for s in suspects if s in world.placed]
    if not slots:
        return False
    standing = len(world.placed)
    for slot in slots:
        # a surface higher than believed is something lying there: where it was seen
        patch = odd.get(slot)
        where = (*patch.centre, patch.z) if patch is not None and patch.higher else None
        detail = f"slot {slot}: {suspects[slot]}"
        ctx.journal.noticed("unlike", slot, world.placed[slot].id, detail, where)
    # what rests on one stays where a pick finds no room beside it: the next check tells
    slots = [s for s in slots if s in world.placed and take_off(ctx, above(ctx, s))]
    if slots:
        recheck(ctx, only=slots)
    for slot in slots:
        if slot in world.placed and slot in odd:
            world.dismissed(odd[slot].centre, odd[slot].z)
    return len(world.placed) < standing


def final_check(ctx: Context) -> bool:
    """Before the robot calls the structure built: one view over the whole build
    (`Agent.views`' last), each block nothing rests on judged from it and every frame held
    against the build believed; what it shows otherwise is looked at again (`verify`).
    Whether any block is out of its slot now."""
    world, supports = ctx.world, ctx.structure.supports
    covered = {s for t in world.placed for s in supports[t]}
    tops = [s for s in ctx.structure.ids if s in world.placed and s not in covered]
    view, build = ctx.agent.views()[-1], believed(ctx)
    suspects: dict[str, str] = {}
    odd: dict[str, Unlike] = {}
    for i, slot in enumerate(tops):  # the first from the view, the others from there too
        block = world.placed[slot]
        seen, verdict = look_at(
            ctx, block, slot, view if i == 0 else None, world.obstacles(block), False, build=build
        )
        if seen.failure is not None:
            raise GiveUp(seen.failure)
        if not verdict.ok and not verdict.hidden:
            suspects.setdefault(slot, verdict.reason)
        for s, u in patches(ctx, seen.unlike).items():
            odd.setdefault(s, u)
            suspects.setdefault(s, u.describe())
    return verify(ctx, suspects, odd)


def above(ctx: Context, slot_id: str) -> list[str]:
    """The filled slots whose blocks rest on `slot_id`'s, or on those, highest first."""
    supports, out, due = ctx.structure.supports, set(), [slot_id]
    while due:
        below = due.pop()
        for s, under in supports.items():
            if below in under and s not in out:
                out.add(s)
                due.append(s)
    placed = [s for s in ctx.structure.ids if s in out and s in ctx.world.placed]
    # at one height, the last in the structure's order first
    return sorted(placed[::-1], key=lambda s: -ctx.layout.slot_pose(ctx.structure.slot(s)).z)


def take_off(ctx: Context, slots: Sequence[str]) -> bool:
    """Take the blocks of `slots` (highest first) out of the build and set them aside in the
    pick area, loose again; whether every one came off (a pick whose fingers find no room
    beside the block leaves it, and the rest)."""
    world = ctx.world
    # each set down clear of the blocks known and of those taken off before it (`set_aside`
    # adds each where it went; a block's own place is no other's)
    others = world.known()
    for slot_id in slots:
        block = world.placed[slot_id]
        world.knocked(slot_id)  # it is no longer believed to stand there
        if not set_aside_flat(ctx, block, others):  # left where it was: it stands there still
            world.placed_in(slot_id, block)
            return False
    return True


def recheck(ctx: Context, only: Sequence[str] | None = None) -> None:
    """Look again at every filled slot nothing rests on (a block that fell may have knocked
    the build; a covered block's top cannot be seen), and at every one a knocked block rested
    on, once that block is out of the plan (a fall that moved a block may have moved the one
    under it). A slot whose block is out of tolerance is emptied: its block is loose again,
    for the next look to find. One whose block something unknown rests on (one that fell onto
    it) stays filled: what rests there is looked for and set aside (`recovery.uncover`), once,
    and the slot looked at again (emptied if still hidden). With `only`, just those slots."""
    supports = ctx.structure.supports
    placed = ctx.world.placed
    yaw = ctx.agent.tool_pose().yaw
    # a knocked block is still about the build until a look finds it: every view clears the
    # blocks of the slots filled as the recheck began (lower, the way from one view to the
    # next would sweep through them)
    standing = tuple(placed)
    checked: set[str] = set()
    hidden: list[str] = []
    uncovered = False
    while True:  # a knocked block taken out uncovers the ones it rested on: look at those
        covered = {s for t in placed for s in supports[t]}
        due = [
            s
            for s in placed
            if s not in covered and s not in checked and (only is None or s in only)
        ]
        if not due and hidden and not uncovered:
            uncovered = True
            uncover(ctx, hidden)
            checked -= set(hidden)
            continue
        if not due:
            return
        checked.update(due)
        hidden += _recheck_slots(ctx, due, yaw, standing, uncovered)


def _recheck_slots(
    ctx: Context, slots: Sequence[str], yaw: float, standing: Sequence[str], uncovered: bool
) -> list[str]:
    """Look again at each of `slots` (the views clear the blocks of `standing`): the slots
    whose blocks something unknown rests on, hiding them, until a look for what rests there
    has been made (`uncovered`); after it, one still hidden is emptied as a knocked one is
    (the robot cannot tell where its block is)."""
    world, hidden = ctx.world, []
    for filled_id in slots:
        placed = world.placed[filled_id]
        view = slot_view(ctx, filled_id, yaw, standing)
        beside = [(b.pose, b.spec) for s, b in world.placed.items() if s != filled_id]
        beside += [(b.pose, b.spec) for b in world.loose.values()]
        seen, verdict = look_at(ctx, placed, filled_id, view, beside, True)
        if seen.failure is not None:
            raise GiveUp(seen.failure)
        ctx.journal.verdict(verdict)
        world.judged(verdict)
        if verdict.ok:
            world.in_place(placed, verdict)
        elif verdict.hidden and not uncovered:
            ctx.journal.noticed("covered", filled_id, placed.id, verdict.reason)
            world.hidden(filled_id)
            hidden.append(filled_id)
        else:
            ctx.journal.noticed("knocked", filled_id, placed.id, verdict.reason)
            world.knocked(filled_id)
    return hidden
