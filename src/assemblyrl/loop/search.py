"""Looking for loose blocks: the look views in turn until every empty slot has a loose block
of its size, views of blocks a frame cut in two, and looks again (after straightening what lies
awkwardly) until the search is complete or its budget is spent."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from assemblyrl.faults import CANNOT_FINISH
from assemblyrl.loop.context import Context
from assemblyrl.loop.journal import GiveUp
from assemblyrl.loop.recovery.straighten import straighten
from assemblyrl.loop.tasks import Look
from assemblyrl.loop.world import Sighting, same_place
from assemblyrl.perception import Clutter, Leaned, Perception
from assemblyrl.types import BlockPose, Pose
from assemblyrl.viewpoints import recentred
from assemblyrl.vision.build_check import Unlike

#: a block cut by a frame's border this close (m) to a block seen whole is that block
CUT_SEEN = 0.05
#: a loose block whose bottom is this far (m) above the table rests on something
RESTING_ON = 0.005


#: this many whole searches in a row that come short by the same blocks: the blocks are not
#: in the cell, and the structure cannot be finished (one or two may be a detector's misses:
#: a block left out of one frame in five is left out of three searches in a row 1 time in 125)
CANNOT_FINISH_SEARCHES = 3


@dataclass(frozen=True)
class Search:
    """What one search saw (`sighting`), whether a frame was noisy, what is still missing, in
    words ("" if nothing), and whether it saw everything: every view had, every block a
    frame cut looked at again (`whole`)."""

    sighting: Sighting
    noisy: bool
    problem: str
    whole: bool = True
    #: what the frames showed otherwise than the build believed
    unlike: Sequence[Unlike] = ()

    @property
    def awkward(self) -> bool:
        """It saw blocks that cannot be picked as they lie, or things no block explains."""
        seen = self.sighting
        return bool(seen.fallen or seen.leaning or seen.stacked or seen.clutter)


def look(ctx: Context, recovery: bool, first: Sequence[Pose] = ()) -> None:
    """Look until every empty slot has a loose block of its size (or give up); blocks seen
    lying awkwardly are straightened (`recovery.straighten`), and the robot looks again.
    Each search looks from `first` before the pick area (over a slot found taken, or one a
    block placed in did not stay in: what lies there, and what is left there once what lay
    awkwardly there is straightened). Searches
    that come short of blocks lost from the build have those picked where they were placed
    (`recovery.dismantle`: a heap no look makes out may hold them), and look again."""
    from assemblyrl.loop.recovery.dismantle import dismantle  # (it imports this module)

    while True:
        try:
            return _look(ctx, recovery, first)
        except _Short as short:
            if not dismantle(ctx):
                ctx.journal.noticed("cannot finish", None, None, short.problem)
                raise GiveUp(str(short)) from None
        recovery, first = True, ()


class _Short(Exception):
    """The searches came short (`CANNOT_FINISH`), by `problem`."""

    def __init__(self, message: str, problem: str):
        super().__init__(message)
        self.problem = problem


def _look(ctx: Context, recovery: bool, first: Sequence[Pose]) -> None:
    problem = ""
    looks = ctx.settings.max_looks if ctx.config.inspect else 1
    # the last search saw blocks lying awkwardly: straightened, one more look (at most as
    # many more as `max_looks`: a block straightened may be one of those still short)
    more = ctx.settings.max_looks if ctx.config.inspect else 0
    short: list[str] = []  # the blocks the whole searches in a row came short by
    checked: set[str] = set()  # placed slots looked at again for what a frame showed
    attempt = -1
    while attempt + 1 < looks:
        attempt += 1
        # each search looks from `first` first: what was straightened there may have left
        # another thing to see there
        found = search(ctx, recovery or attempt > 0, first)
        problem = found.problem
        if problem and found.unlike and ctx.config.inspect and attempt + 1 < looks:
            # blocks short, and a placed block seen elsewhere than believed (it may be the
            # one short, painted out where it is believed): look at it, then search again
            from assemblyrl.loop.inspection import patches, verify  # (it imports this module)

            odd = {s: u for s, u in patches(ctx, found.unlike).items() if s not in checked}
            checked |= set(odd)
            if odd and verify(ctx, {s: u.describe() for s, u in odd.items()}, odd):
                short = []
                continue
        # what they came short by: the blocks, not what the frames' rejects were (a speck the
        # sensor's noise makes comes and goes)
        needs = problem.split("; ")[0]
        short = [*short, needs] if problem and found.whole and not found.awkward else []
        if len(short) >= CANNOT_FINISH_SEARCHES and len(set(short)) == 1:
            raise _Short(
                f"{CANNOT_FINISH}: {problem}, in {len(short)} searches "
                "of the whole pick area in a row",
                problem,
            )
        if problem and found.awkward and ctx.config.inspect and (attempt + 1 < looks or more):
            if attempt + 1 == looks:
                looks, more = looks + 1, more - 1
            ctx.world.sighted(found.sighting)
            straighten(ctx)
            continue
        if found.noisy and attempt + 1 < looks:
            ctx.journal.noticed("noisy image", None, None, "a frame was noisier than a camera's")
            continue
        if not problem:
            ctx.world.found(found.sighting.blocks)
            return
        ctx.journal.noticed("too few blocks", None, None, problem)
    if not ctx.config.inspect:  # the paper's open loop: one look, no conclusions drawn
        raise GiveUp(problem)
    raise _Short(f"{CANNOT_FINISH}: after {looks} looks {problem}", problem)


def search(ctx: Context, recovery: bool, first: Sequence[Pose] = ()) -> Search:
    """One search: the views `first`, the views of the pick area, then views centred on
    blocks a frame cut in two (not on blocks seen whole), then the views beyond the pick
    area (where a dropped or knocked block lands), until the empty slots' blocks are all
    seen. Going beyond the pick area is the robot noticing blocks are short ("too few
    blocks"); looking at a block cut in two is not."""
    seen: list[BlockPose] = []
    fallen: list[BlockPose] = []
    leaning: list[Leaned] = []
    clutter: list[Clutter] = []
    noisy, problem, unreachable = False, "", []
    odd: list[Unlike] = []
    cuts_left = False
    views = list(ctx.agent.views())
    tiles = ctx.agent.tiles()
    if not ctx.config.inspect:  # the paper's one look (at each part of a large area)
        views = views[:tiles]
    views, tiles = [*first, *views], tiles + len(first)
    cuts: list[tuple[float, float]] = []  # where blocks were cut, in the order seen
    beyond = False  # whether the search has gone on past the pick area
    for _ in range(len(views) + ctx.settings.max_cut_views):
        cuts = [xy for xy in cuts if not _near(xy, [b.pose.position[:2] for b in seen])]
        if views and tiles > 0:
            view = views.pop(0)
            tiles -= 1  # the views of the pick area still to come
        elif cuts:  # a block a frame cut in two, looked at whole (the pick area's tiles
            # cut some at their borders in the ordinary course)
            view = recentred(view, cuts.pop(0), ctx.agent.arm.mount)
        elif views:
            if not beyond:  # blocks short after the whole pick area: the robot has noticed
                ctx.journal.noticed("too few blocks", None, None, problem)
                beyond = True
            view = views.pop(0)
        else:
            break
        perception = look_once(ctx, view, recovery)
        if perception.failure is not None:  # that view cannot be had: the others may do
            unreachable.append(f"no look from ({view.x:.2f}, {view.y:.2f}): {perception.failure}")
            continue
        noisy |= perception.noisy
        odd += perception.unlike
        seen += [b for b in loose_in(ctx, perception) if not _seen(b, seen)]
        fallen += [b for b in perception.fallen if not _seen(b, fallen)]
        leaning += [b for b in perception.leaning if not _seen(b.block, [x.block for x in leaning])]
        clutter += [
            c
            for c in perception.clutter
            if not _near(c.top.position[:2], [x.top.position[:2] for x in clutter])
        ]
        problem = shortfall(ctx, seen, perception)
        if not problem:
            break
        if ctx.config.inspect:
            cuts += [xy for xy in perception.cut if not _near(xy, cuts)]
    else:  # the view budget ran out: some views, or blocks cut in two, were not looked at
        cuts_left = bool(views or cuts)
    if problem and unreachable:
        problem += "; " + "; ".join(unreachable)
    if not seen and unreachable:
        problem = "; ".join(unreachable)
    # what one view could not explain, another may have seen as a block
    explained = [b.pose.position[:2] for b in (*seen, *fallen, *(x.block for x in leaning))]
    clutter = [c for c in clutter if not _near(c.top.position[:2], explained)]
    stacked = tuple(b for b in seen if b.pose.z - b.spec.size[2] / 2 > RESTING_ON)
    sighting = Sighting(tuple(seen), tuple(fallen), tuple(leaning), stacked, tuple(clutter))
    return Search(sighting, noisy, problem, not (unreachable or cuts_left), tuple(odd))


def over_slot(ctx: Context, slot_id: str) -> Pose:
    """The first search view moved over `slot_id`, at its height and yaw (loose blocks are
    located through the calibration made there): where a search looks first for what lies in
    or beside a slot a block could not be put in (`look`'s `first`)."""
    target = ctx.layout.slot_pose(ctx.structure.slot(slot_id))
    return recentred(ctx.agent.views()[0], (target.x, target.y), ctx.agent.arm.mount)


def look_once(ctx: Context, view: Pose, recovery: bool) -> Perception:
    """One look from `view`, leaving out the placed blocks."""
    ctx.journal.looks += 1
    perception = ctx.do(Look(view, ctx.specs, ctx.world.standing, ctx.world.build()), recovery)
    for _ in range(perception.occluded):  # each frame something stood in
        ctx.journal.noticed("occluded", None, None, OCCLUSION)
    ctx.journal.perceived(perception)
    return perception


#: what the robot notices of a frame something stood in
OCCLUSION = "something stood between the camera and the scene: the frame taken again"


def loose_in(ctx: Context, perception: Perception) -> list[BlockPose]:
    """The blocks a look saw that are not where placed blocks are believed to be, named
    after the look (detection ids repeat from one look to the next)."""
    believed = list(ctx.world.placed.values())
    loose = [b for b in perception.blocks if not any(same_place(b.pose, p.pose) for p in believed)]
    looks = ctx.journal.looks
    if looks == 1 or ctx.agent.eyes.stable_ids:
        return loose
    return [BlockPose(f"{b.id}/{looks}", b.pose, b.spec) for b in loose]


def shortfall(ctx: Context, seen: Sequence[BlockPose], perception: Perception) -> str:
    """Which empty slots have no loose block of its size, in words ("" if none)."""
    need = Counter(ctx.structure.slot(s).block for s in ctx.world.empty(ctx.structure))
    have = Counter(b.spec for b in seen)
    short = [
        f"{n - have[spec]} of size {spec.size_mm}" for spec, n in need.items() if have[spec] < n
    ]
    if not short:
        return ""
    words = f"the empty slots need {', '.join(short)} more than were seen"
    if perception.unmatched:
        words += "; unmatched: " + "; ".join(perception.unmatched)
    if perception.detections is not None and perception.detections.rejected:
        words += "; rejected: " + "; ".join(r.reason for r in perception.detections.rejected)
    return words


def _near(xy: tuple[float, float], others) -> bool:
    return any(math.dist(xy, other) < CUT_SEEN for other in others)


def _seen(block: BlockPose, seen: Sequence[BlockPose]) -> bool:
    return any(same_place(block.pose, other.pose) for other in seen)
