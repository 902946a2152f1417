"""Perceive -> plan -> execute -> look -> recover: the only place the stages are wired together.

The loop talks to the robot through the `Manipulator` protocol and to its eyes through a
`StateSource`, nothing else: it imports nothing from the simulator, so the same loop drives the
simulated cell and a real arm. It looks at the pick area, plans, and carries the blocks in the
plan's order; after each placement it looks at the block it placed (`StateSource.inspect`: a
glance as the retreat ends, the slot's own view where that does not settle it) and judges it
against its slot with the scorer's own tolerances. When something goes wrong it recovers and
plans again from what it then sees:

- a grasp that closes on nothing, or a block that slips out on the way: look again (the pick
  area, then the area between it and the build) and plan again;
- a block placed out of tolerance, or pushed out of it, that still lies flat: pick it up from
  where it is seen and place it again (nothing rests on it yet), then plan again;
- a block not found where it was placed: look for it again, and plan again;
- a look that finds too few blocks of some size, or a noisy frame: look again.

Blocks lie wherever faults leave them, beside the build too, so each pick is made clear of the
blocks the loop knows of (`assemblyrl.clearance`): the empty fingers' travel ends high enough
over the block that their tips pass over what stands near the way, and the block is gripped
where the open fingers come down clear of its neighbours (one with no such grip waits while
others fill the slots). A block on its side is pushed over only where it lands clear.

A structure whose loose blocks do not all fit the pick area is fed in batches
(`assemblyrl.feeding`): the loop builds the slots of one batch, has a `Feeder` lay the next
batch's blocks in the pick area, looks again, and plans the new batch from there.

Each slot gets `MAX_ATTEMPTS` carries and each search `MAX_LOOKS` looks; past them the episode
fails with the reason. Judging the episode from the simulator's truth is the scorer's job
(`assemblyrl.sim.scorer`), never this loop's.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from assemblyrl.backends.base import Manipulator, first_move, run_waypoints
from assemblyrl.clearance import (
    corners,
    fingers_clear,
    footprint_gap,
    gap,
    overlap_area,
    reach_height,
    top,
)
from assemblyrl.executor import Carrier, travel_heights  # noqa: F401  (travel_heights: API)
from assemblyrl.feeding import Feeder, feed_batches
from assemblyrl.judging import check_failure, judge  # noqa: F401  (check_failure: API)
from assemblyrl.metrics import Recovery, StepRecord, Verdict
from assemblyrl.perception import (
    Clutter,
    Inspection,
    Leaned,
    Perception,
    StateSource,
    VisionConfig,
)
from assemblyrl.planning.costs import SegmentFailure
from assemblyrl.planning.scene import (  # noqa: F401  (build_problem, CostSource: API)
    COST_AWARE,
    CostSource,
    build_problem,
    plan_scene,
)
from assemblyrl.skills import (
    RELEASE,
    SLIDE_HEIGHT,
    Action,
    SkillParams,
    Waypoint,
    grip_yaw,
    push_start,
    set_down,
    slide_along,
    slide_shape,
    tip_over,
    tipped_pose,
)
from assemblyrl.structures.spec import Hand, Structure
from assemblyrl.tasks import Tolerances, check_block
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.viewpoints import (
    clearing_height,
    inspection_view,
    look_views,
    pick_tiles,
    recentred,
)
from assemblyrl.workcell import CellLayout, MotionConfig

SETTLE_SECONDS = 1.0
#: carries into one slot. A budget for faults that come one after another, not a cure for
#: one that repeats: at the benchmark's fault rate (a drop and a nudge each at 0.2, so 0.36 a
#: carry) 5 carries in a row fail on a slot 1 time in 165 (about one wall in 20 is lost so),
#: 8 in a row 1 time in 3,500
MAX_ATTEMPTS = 8
#: a release that stuck opens again this much higher (m): the block drops no further
RELEASE_LIFT = 0.003
#: fingers open this much (m) wider than the block have let go of it
RELEASE_FREE = 0.002
#: searches in a row for a full set of blocks (each the look views and up to MAX_CUT_VIEWS more)
MAX_LOOKS = 4
#: two sightings this close (m) in plan are one block, ...
SAME_BLOCK = 0.015
#: ... if their centres' heights differ by less than this (m): half a course (a block resting
#: on another is a block height, 15 mm or more, above it)
SAME_LEVEL = 0.0075
#: views in one search beyond the look views: views of blocks a frame cut in two
MAX_CUT_VIEWS = 4
#: a block cut by a frame's border this close (m) to a block seen whole is that block
CUT_SEEN = 0.05


@dataclass(frozen=True)
class RunConfig:
    """What one `assemblyrl run` does (every field has the CLI's default)."""

    structure: Structure
    robot: str = "panda"
    state: str = "truth"
    planner: str = "fixed"
    #: the certified planner's budget per plan (s); None: its default
    time_limit: float | None = None
    #: the policy planner's policy file; None: the shipped one
    policy: Path | None = None
    #: the manipulation-cost model cost-aware planners plan on: "measured" in the cost lab
    #: for each scene, or "learned" (predicted from geometry by the shipped model)
    cost: str = "measured"
    tolerances: Tolerances = field(default_factory=Tolerances)
    skills: SkillParams = field(default_factory=SkillParams)
    layout: CellLayout = field(default_factory=CellLayout)
    motion: MotionConfig = field(default_factory=MotionConfig)
    gui: bool = False
    settle_s: float = SETTLE_SECONDS
    vision: VisionConfig | None = None
    #: cost every planner's plan on the learned model (planners that ignore costs included),
    #: so plans can be compared; otherwise only cost-aware planners pay for measuring it
    measure_all: bool = False
    #: the closed loop: look at each block after placing it and recover from what goes wrong
    #: (False: the paper's open loop: one look at the pick area, no checks, no recovery)
    inspect: bool = True
    #: faults injected in simulation (`assemblyrl.faults.FAULT_KINDS`) and their rate
    faults: tuple[str, ...] = ()
    fault_rate: float = 0.0
    #: at most this many faults an episode (None: no limit)
    max_faults: int | None = None


@dataclass(frozen=True)
class Observers:
    """Optional callbacks out of the loop (pictures, ghosts, the scorer's own verdicts);
    none changes what the robot does."""

    on_perceived: Callable[[Perception], None] | None = None
    on_placed: Callable[[str], None] | None = None
    on_inspected: Callable[[Verdict], None] | None = None


@dataclass(frozen=True)
class Assembly:
    """What the loop did.

    Attributes:
        order: the carries that placed a block, as (block id, slot id), in order.
        steps: every action (looks, carries, inspections) with its timesteps.
        failure: why the robot gave up, or None if it believes the structure is built.
        predicted: the first plan's cost on the learned model, where one was used (with
            batches, the sum of each batch's first plan).
        cost_failures: moves that failed while that model was measured.
        verdicts: the robot's verdict on each placement.
        recoveries: what went wrong and was recovered from (or given up on).
        timesteps: control timesteps of every action.
        extra_timesteps: those spent because of a recovery (failed carries, looks again,
            carries again, their inspections).
        batches: how many batches of loose blocks were fed (1: all were there at the start).
    """

    order: tuple[tuple[str, str], ...]
    steps: tuple[StepRecord, ...]
    failure: str | None
    predicted: float | None
    cost_failures: tuple[SegmentFailure, ...]
    verdicts: tuple[Verdict, ...]
    recoveries: tuple[Recovery, ...]
    timesteps: int
    extra_timesteps: int
    batches: int = 1


def assemble(
    config: RunConfig,
    backend: Manipulator,
    source: StateSource,
    rng: np.random.Generator,
    costs: CostSource | None = None,
    observers: Observers | None = None,
    feeder: Feeder | None = None,
) -> Assembly:
    """Build `config.structure` with `backend`, seeing through `source` (see the module).

    Args:
        config: what to build and how.
        backend: the arm.
        source: the robot's eyes.
        rng: every random choice of the planners.
        costs: the learned cost model, for the first plan of each batch of cost-aware
            planners; plans made again after a recovery use the geometric prior (a partly
            built scene is not one the cost lab measured). None: the prior for every plan.
        observers: optional callbacks.
        feeder: lays the next batch of loose blocks in the pick area, where the structure's
            blocks do not all fit it (`feed_batches`).

    Raises:
        ValueError: the structure needs batches and no feeder is given.
    """
    batches = feed_batches(config.structure, config.layout)
    if len(batches) > 1 and feeder is None:
        raise ValueError(f"{config.structure.name} is fed in {len(batches)} batches: no feeder")
    assembler = _Assembler(config, backend, source, rng, costs, observers or Observers())
    return assembler.run(batches, feeder)


@dataclass(frozen=True)
class _Search:
    """What one search saw: the loose blocks, whether a frame was noisy, what is still
    missing, in words ("" if nothing), the blocks seen on a side or leaning, and what stands
    there that no block's face explains."""

    blocks: tuple[BlockPose, ...]
    noisy: bool
    problem: str
    fallen: tuple[BlockPose, ...]
    leaning: tuple[Leaned, ...]
    clutter: tuple[Clutter, ...] = ()

    @property
    def stacked(self) -> tuple[BlockPose, ...]:
        """The loose blocks seen resting on something (another may be hidden under them)."""
        return tuple(b for b in self.blocks if b.pose.z - b.spec.size[2] / 2 > RESTING_ON)


class _Replan(Exception):
    """Something went wrong and was dealt with: plan again from what is now believed."""


class _GiveUp(Exception):
    """The episode cannot go on; the message says why."""


class _Assembler:
    """One run of the loop; its fields are what the robot believes and what it did."""

    def __init__(self, config, backend, source, rng, costs, observers) -> None:
        self.config, self.backend, self.source = config, backend, source
        self.rng, self.costs, self.observers = rng, costs, observers
        self.carrier = Carrier.of(
            config.structure, config.layout, config.skills, backend.base_position
        )
        self.specs = [s.block for s in config.structure.slots]
        self.filled: dict[str, BlockPose] = {}  # slot -> the block seen in it
        self.loose: dict[str, BlockPose] = {}
        self.attempts: Counter[str] = Counter()
        self.order: list[tuple[str, str]] = []
        self.steps: list[StepRecord] = []
        self.verdicts: list[Verdict] = []
        self.recoveries: list[Recovery] = []
        self.looks = 0
        self.predicted: float | None = None
        self.cost_failures: tuple[SegmentFailure, ...] = ()
        #: plans made since the last batch was fed (its first plans on the cost model)
        self.batch_plans = 0
        #: the slots whose blocks have been fed, in how many batches
        self.active: set[str] = set()
        self.fed = 0
        #: where pick descents were blocked (x, y), once for each time
        self.blocked: list[tuple[float, float]] = []
        #: where blocks were slid from (x, y), once for each time
        self.slid: list[tuple[float, float]] = []
        #: where the arm started (home): the cost lab measures first moves from elsewhere
        self.start = backend.tool_pose()

    def run(self, batches: Sequence[Sequence[str]], feeder: Feeder | None) -> Assembly:
        failure = None
        try:
            while len(self.filled) < len(self.config.structure.slots):
                if self.active <= set(self.filled):
                    self._feed(batches[self.fed], feeder if self.fed else None)
                try:
                    self._carry_plan()
                except _Replan:
                    continue
        except _GiveUp as exc:
            failure = str(exc)
        return Assembly(
            tuple(self.order),
            tuple(self.steps),
            failure,
            self.predicted,
            self.cost_failures,
            tuple(self.verdicts),
            tuple(self.recoveries),
            sum(s.timesteps for s in self.steps),
            sum(s.timesteps for s in self.steps if s.recovery),
            max(self.fed, 1),
        )

    def _feed(self, batch: Sequence[str], feeder: Feeder | None) -> None:
        """Have `feeder` lay the blocks of `batch` in the pick area (None: they lie there
        already, at the start), then look for them."""
        if feeder is not None:
            failure = feeder.refill(batch)
            if failure is not None:
                raise _GiveUp(f"refilling the pick area: {failure}")
        self.fed += 1
        self.active |= set(batch)
        self.batch_plans = 0
        self._look(recovery=False)

    @property
    def _standing(self) -> list[tuple[Pose, BlockSpec]]:
        """The placed blocks, as (pose, size): what every move must keep clear of."""
        return [(b.pose, b.spec) for b in self.filled.values()]

    @property
    def _clear_z(self) -> float:
        """A tool height that clears everything around: the highest of the carries' travels."""
        return max(self.carrier.pick_z, *self.carrier.travel_z.values())

    def _release_again(self, block, slot_id, done, waypoints, following) -> None:
        """The fingers stopped short as they opened (a finger pad caught on the block): close
        on the block again and open once more, then retreat as the carry would have; the
        inspection tells whether the block stayed. Fingers that close on nothing find the
        block gone: look for it."""
        self._noticed("release blocked", slot_id, block.id, done.failure)
        grasp, release, retreat = waypoints[3], done.failed_at, waypoints[-1]
        regrip = self.backend.grip(0.0, f"grip block {block.id} again", grasp.min_hold)
        steps, failure = regrip.timesteps, regrip.failure
        if regrip.ok:  # open again from a little higher: the pads leave the block's edges
            here = self.backend.tool_pose()
            up = Pose(here.x, here.y, here.z + RELEASE_LIFT, here.yaw)
            lifted = self.backend.move(Waypoint(Action.MOVE, f"lift block {block.id} a little", up))
            opened = self.backend.grip(release.width, f"{RELEASE} {block.id} again")
            steps += lifted.timesteps + opened.timesteps
            failure = lifted.failure or opened.failure
            free = min(block.spec.size[:2]) + RELEASE_FREE
            if lifted.ok and not opened.ok and (opened.width or 0.0) >= free:
                # short of the width asked for, but clear of the block: go on, and let the
                # inspection tell whether it stayed
                self._noticed("release blocked", slot_id, block.id, opened.failure)
                failure = None
        if failure is None:
            left = run_waypoints(self.backend, [retreat], following)
            steps, failure = steps + left.timesteps, left.failure
        self._record(StepRecord(block.id, slot_id, steps, failure, "carry", True))
        if not regrip.ok:
            self._noticed("missing", slot_id, block.id, regrip.failure)
            self._rise(slot_id, block.id)
            self._look(recovery=True)
            raise _Replan
        if failure is not None and regrip.ok and not lifted.ok:
            raise _GiveUp(failure)
        if failure is not None:
            # caught again: rise from it all the same (it comes along, or falls back); where
            # it is and what it knocked the next looks tell
            self._noticed("release blocked", slot_id, block.id, failure)
            self._rise(slot_id, block.id)
            self._recheck()
            self._look(recovery=True)
            raise _Replan

    def _rise(self, slot_id: str, block_id: str) -> None:
        """Straight up from wherever a carry stopped to the height the robot looks from, so
        the travel to look is free of what is below."""
        here = self.backend.tool_pose()
        height = look_views(self.config.layout, self.backend)[0].z
        if here.z >= height:
            return
        up = Waypoint(Action.MOVE, "rise to look again", Pose(here.x, here.y, height, here.yaw))
        moved = self.backend.move(up)
        self._record(StepRecord(block_id, slot_id, moved.timesteps, moved.failure, "look", True))
        if not moved.ok:
            raise _GiveUp(moved.failure)

    # -- bookkeeping -------------------------------------------------------------------------

    def _record(self, step: StepRecord) -> None:
        self.steps.append(step)

    def _noticed(self, trigger: str, slot: str | None, block: str | None, detail: str) -> None:
        now = sum(s.timesteps for s in self.steps)
        self.recoveries.append(Recovery(trigger, slot, block, " ".join(detail.split()), now))

    # -- looking for loose blocks ------------------------------------------------------------

    def _look(self, recovery: bool) -> None:
        """Look until every empty slot has a loose block of its size (or give up); blocks seen
        on a side are pushed over, blocks seen leaning set down flat, and the robot looks
        again."""
        problem = ""
        looks = MAX_LOOKS if self.config.inspect else 1
        for attempt in range(looks):
            search = self._search(recovery or attempt > 0)
            problem = search.problem
            awkward = search.fallen or search.leaning or search.stacked or search.clutter
            if problem and awkward and attempt + 1 < looks and self.config.inspect:
                self._straighten(search)
                continue
            if search.noisy and attempt + 1 < looks:
                self._noticed("noisy image", None, None, "a frame was noisier than a camera's")
                continue
            if not problem:
                self.loose = {b.id: b for b in search.blocks}
                return
            self._noticed("too few blocks", None, None, problem)
        raise _GiveUp(f"after {looks} looks {problem}" if looks > 1 else problem)

    def _search(self, recovery: bool) -> _Search:
        """One search: the look views in turn until the empty slots' blocks are all seen, then
        views centred on blocks a frame cut in two (not on blocks seen whole)."""
        seen: list[BlockPose] = []
        fallen: list[BlockPose] = []
        leaning: list[Leaned] = []
        clutter: list[Clutter] = []
        noisy, problem, unreachable = False, "", []
        views = list(look_views(self.config.layout, self.backend))
        tiles = len(pick_tiles(self.config.layout, self.backend))
        if not self.config.inspect:  # the paper's one look (at each part of a large area)
            views = views[:tiles]
        cuts: list[tuple[float, float]] = []  # where blocks were cut, in the order seen
        for _ in range(len(views) + MAX_CUT_VIEWS):
            cuts = [xy for xy in cuts if not _near(xy, [b.pose.position[:2] for b in seen])]
            if views:
                view = views.pop(0)
                tiles -= 1  # the views of the pick area still to come
            elif cuts:
                view = recentred(view, cuts.pop(0), self.backend.mount)
            else:
                break
            perception = self._look_once(view, recovery)
            if perception.failure is not None:  # that view cannot be had: the others may do
                unreachable.append(
                    f"no look from ({view.x:.2f}, {view.y:.2f}): {perception.failure}"
                )
                continue
            noisy |= perception.noisy
            seen += [b for b in self._loose_in(perception) if not _seen(b, seen)]
            fallen += [b for b in perception.fallen if not _seen(b, fallen)]
            leaning += [
                b for b in perception.leaning if not _seen(b.block, [x.block for x in leaning])
            ]
            clutter += [
                c
                for c in perception.clutter
                if not _near(c.top.position[:2], [x.top.position[:2] for x in clutter])
            ]
            problem = self._shortfall(seen, perception)
            if not problem:
                break
            if self.config.inspect:
                cuts += [xy for xy in perception.cut if not _near(xy, cuts)]
            # the search goes on past the views of the pick area: the robot has noticed
            if tiles <= 0 and (views or cuts):
                self._noticed("too few blocks", None, None, problem)
        if problem and unreachable:
            problem += "; " + "; ".join(unreachable)
        if not seen and unreachable:
            problem = "; ".join(unreachable)
        # what one view could not explain, another may have seen as a block
        explained = [b.pose.position[:2] for b in (*seen, *fallen, *(x.block for x in leaning))]
        clutter = [c for c in clutter if not _near(c.top.position[:2], explained)]
        return _Search(tuple(seen), noisy, problem, tuple(fallen), tuple(leaning), tuple(clutter))

    def _straighten(self, search: _Search) -> None:
        """Make the awkward blocks of a search pickable, then it looks again: each leaning one
        is picked up and set down flat where there is room, as is each one resting on another
        (which may hide a block the search is short of); each one on a side is pushed over,
        or, with no room beside it, slid along clear of the build it lies against or set down
        on its side where there is room (the next look pushes it over); and what no block's
        face explains, standing higher than a flat block (one on an end, propped, leaning
        steeply), is gripped at its top and let go over a clear spot, to fall flat or on a
        side."""
        others = [(b.pose, b.spec) for b in (*self.filled.values(), *search.blocks)]
        others += [(b.pose, b.spec) for b in search.fallen]
        others += [(b.block.pose, b.block.spec) for b in search.leaning]
        for thing in search.clutter:
            self._clear_clutter(thing, others)
        for block in search.stacked:
            detail = f"block {block.id} rests on another, {block.pose.z * 1000:.0f} mm up"
            self._noticed("stacked", None, block.id, detail)
            self._set_aside_flat(block, others)
        for leaned in search.leaning:
            block, tilt = leaned.block, leaned.tilt
            length, width = max(block.spec.size[:2]), min(block.spec.size[:2])
            height = block.spec.size[2]
            below = length / 2 * math.sin(tilt) + height / 2 * math.cos(tilt)
            self._noticed(
                "leaning",
                None,
                block.id,
                f"block {block.id} leans, tilted {math.degrees(tilt):.0f}°",
            )
            self._set_aside(block, width, below, others)
        self._push_over(search.fallen, others)

    def _clear_clutter(self, thing: Clutter, others: list[tuple[Pose, BlockSpec]]) -> None:
        """Grip `thing` (`Clutter`) across its top, where the open fingers come down clear of
        the placed blocks, lift it as high as the longest block hangs and let it go over a
        clear spot (from that high it falls over)."""
        x, y = thing.top.x, thing.top.y
        where = f"at ({x:.3f}, {y:.3f}), {thing.top.z * 1000:.0f} mm high"
        length = max(max(spec.size[:2]) for spec in self.specs)
        grip = Pose(x, y, thing.top.z - CLUTTER_GRIP, thing.top.yaw)
        tool = Pose(x, y, grip.z + self.config.skills.grasp_above_center, grip.yaw)
        opening = thing.width + self.config.skills.pregrasp_margin
        standing = self._standing
        if not fingers_clear(tool, opening, self.backend.hand, standing):
            detail = f"something no block explains {where}, with no room to grip it"
            self._noticed("clutter", None, None, detail)
            return
        self._noticed("clutter", None, None, f"something no block explains {where}")
        # a spot with room for it to fall over whichever way: a block's length all round
        spec = BlockSpec((2 * length, thing.width, min(s.size[2] for s in self.specs)))
        # it may hang from the fingers by its whole length once lifted; let go with its
        # lowest point half a length up, it falls over rather than stand on its end
        below = max(grip.z - thing.bottom, length)
        block = BlockPose("clutter", grip, spec)
        self._set_aside(block, thing.width, below, others, lift=length, drop=length / 2)

    def _set_aside(
        self,
        block: BlockPose,
        grip_width: float,
        below_centre: float,
        others: list[tuple[Pose, BlockSpec]],
        lift: float = 0.0,
        drop: float = 0.0,
    ) -> None:
        """Pick `block` up across `grip_width` and let it go low where none of `others` lies
        (`skills.set_down`), and add it there to `others`; `below_centre` is how far its
        lowest point is below its centre; it travels `lift` (m) higher than the usual
        clearing height and is let go `drop` (m) higher than low."""
        clear, yaw = self._clear_z + lift, grip_yaw(block.pose.yaw, math.pi)  # as set_down
        # where the arm reaches at the travel's height: one set down on its side is pushed
        # over there next, and near the arm's base the rise from it takes a joint past its limit
        spot = _free_spot(
            self.config.layout,
            block,
            others,
            lambda xy: self.backend.reaches(Pose(*xy, clear, yaw)),
        )
        if spot is None:
            self._noticed(
                "no room", None, block.id, f"no room in the pick area for block {block.id}"
            )
            return
        grasp_z = block.pose.z + self.config.skills.grasp_above_center
        below_tool = self.config.skills.grasp_above_center + below_centre
        waypoints = set_down(
            block.id,
            block.pose,
            grip_width,
            grasp_z,
            below_tool + drop,
            spot,
            clear,
            self.config.skills,
        )
        done = run_waypoints(self.backend, waypoints)
        self._record(StepRecord(block.id, "", done.timesteps, done.failure, "carry", True))
        if done.failure is not None and done.failed_at is waypoints[SET_DOWN_DESCENT]:
            # the open fingers came down on something beside it: leave it, for the next
            # look to see it, perhaps otherwise
            self._noticed("blocked", None, block.id, done.failure)
            self._rise("", block.id)
            return
        down = (Pose(*spot, block.spec.size[2] / 2, block.pose.yaw), block.spec)
        if done.failure is not None and done.failed_at is waypoints[SET_DOWN_RELEASE]:
            # a finger caught on it as they opened, low over the table: open once more if
            # they still pinch it, then rise from it; the next look sees where it is
            self._noticed("release blocked", None, block.id, done.failure)
            if self.backend.gripper_width() < grip_width + RELEASE_FREE:
                release = waypoints[SET_DOWN_RELEASE]
                opened = self.backend.grip(release.width, f"{release.label} again")
                self._record(
                    StepRecord(block.id, "", opened.timesteps, opened.failure, "carry", True)
                )
            self._rise("", block.id)
            others.append(down)
            return
        if done.failure is not None and not done.lost_hold:
            raise _GiveUp(done.failure)
        if done.lost_hold:  # it fell on the way aside: the next look finds it where it lies
            self._noticed("dropped", None, block.id, done.failure)
        others.append(down)

    def _set_aside_flat(self, block: BlockPose, others: list[tuple[Pose, BlockSpec]]) -> None:
        """`_set_aside` for a block lying flat: gripped across its width, its bottom half its
        height down."""
        self._set_aside(block, min(block.spec.size[:2]), block.spec.size[2] / 2, others)

    def _push_over(self, fallen: Sequence[BlockPose], others: list[tuple[Pose, BlockSpec]]) -> None:
        """Push each block seen lying on a side over onto a broad face (`skills.tip_over`),
        from a side where the fingers come down clear of the blocks known to stand, it
        lands clear of every block known (`_push_room`: pushed toward the build, it would
        knock it) and the arm reaches every pose of the push; with no such side, slide it
        along clear of the build it lies against (`_slide_lying_clear`) or, where it can be
        gripped or there is no way, set it down on its side where there is room."""
        clear = self._clear_z
        known = self._standing
        for block in fallen:
            # a block on its side on top of something (fallen onto the build) is not pushed:
            # it would fall on
            on_table = block.pose.z <= min(block.spec.size[:2]) / 2 + ON_TABLE
            sides = (1, -1) if on_table else ()
            loose = [o for o in others if o not in known and not same_place(o[0], block.pose)]
            depth = self.backend.fingertip_depth
            pushes = {
                side: tip_over(
                    block.id, block.pose, block.spec, side, depth, clear, self.config.skills
                )
                for side in sides
                if _push_room(block, side, known, loose)
            }
            # and where the arm reaches every pose of the push (near its base, the rise from
            # the block can take a joint past its limit)
            free = [
                side
                for side, waypoints in pushes.items()
                if all(self.backend.reaches(w.pose) for w in waypoints if w.pose is not None)
            ]
            if not free:
                if not on_table:
                    why = f"on something, {block.pose.z * 1000:.0f} mm up"
                elif pushes:
                    why = "where the arm cannot push it over"
                else:
                    why = "with no room beside it to push it over"
                detail = f"block {block.id} lies on a side, {why}"
                self._noticed("fallen", None, block.id, detail)
                slid = self._slide_lying_clear(block, known, others) if on_table else None
                if slid is not None:  # the next look sees it in the open, to push over
                    others.append((slid, block.spec))
                    continue
                # gripped across its thickness; its lowest point is half its width down
                width, thickness = min(block.spec.size[:2]), block.spec.size[2]
                self._set_aside(block, thickness, width / 2, others)
                continue
            self._noticed("fallen", None, block.id, f"block {block.id} lies on a side")
            waypoints = pushes[free[0]]
            done = run_waypoints(self.backend, waypoints)
            self._record(StepRecord(block.id, "", done.timesteps, done.failure, "carry", True))
            if done.failure is not None and done.failed_at in waypoints[PUSH_DESCENT:-1]:
                # the closed fingers came down on something, or the push stopped short: up,
                # and the next look tells where it is
                self._noticed("blocked", None, block.id, done.failure)
                self._rise("", block.id)
            elif done.failure is not None:
                raise _GiveUp(done.failure)
            others.append((tipped_pose(block.pose, block.spec, free[0]), block.spec))

    def _slide_flat_clear(self, block: BlockPose, slot_id: str) -> bool:
        """Slide a flat block the open fingers cannot come down to, clear of the standing
        blocks it lies against, where there is a way (`_slide_plan`), at most `MAX_SLIDES`
        times; whether it was slid."""
        on_table = block.pose.z <= block.spec.size[2] / 2 + ON_TABLE
        if not on_table or self._in_slots(block) or self._graspable(block, [slot_id]):
            return False  # one on the build, or in a slot's place, is gripped as it is
        standing = self._standing
        plan = _slide_plan(
            block,
            standing,
            self._obstacles(block),
            self.backend.hand,
            self._clear_z,
            self.backend.reaches,
            on_side=False,
        )
        return plan is not None and self._slide(block, plan, on_side=False) is not None

    def _slide_lying_clear(self, block: BlockPose, standing, others) -> Pose | None:
        """Slide a block on its side along its length until it is clear of the standing blocks
        it lies against, where the open fingers cannot come down beside it to set it aside
        and there is a way (`_slide_plan`), at most `MAX_SLIDES` times; where it was slid to,
        or None."""
        skills, hand = self.config.skills, self.backend.hand
        grasp_z = block.pose.z + skills.grasp_above_center  # as `_set_aside` grips it
        grasp = Pose(*block.pose.position[:2], grasp_z, block.pose.yaw)
        opening = block.spec.size[2] + skills.pregrasp_margin  # across its thickness
        if fingers_clear(grasp, opening, hand, standing):
            return None  # it can be gripped where it lies
        plan = _slide_plan(block, standing, others, hand, self._clear_z, self.backend.reaches)
        return None if plan is None else self._slide(block, plan, on_side=True)

    def _slide(self, block: BlockPose, plan: SlidePlan, on_side: bool) -> Pose | None:
        """Carry out a `_slide_plan`, if the block has been slid fewer than `MAX_SLIDES` times
        where it lies now; where it ends, or None."""
        here = block.pose.position[:2]
        if sum(math.dist(here, xy) < SAME_BLOCK for xy in self.slid) >= MAX_SLIDES:
            return None
        where = "on its side" if on_side else "flat"
        detail = (
            f"block {block.id}, {where}, slid {plan.distance * 1000:.0f} mm along, "
            "clear of the build"
        )
        self._noticed("cramped", None, block.id, detail)
        done = run_waypoints(self.backend, list(plan.waypoints))
        self._record(StepRecord(block.id, "", done.timesteps, done.failure, "carry", True))
        self.slid.append(here)
        if done.failure is not None and done.failed_at is plan.waypoints[SLIDE_DESCENT]:
            # the closed fingers came down on something: up, and the next look tells
            self._noticed("blocked", None, block.id, done.failure)
            self._rise("", block.id)
            return block.pose
        if done.failure is not None and done.failed_at is plan.waypoints[SLIDE_DESCENT + 1]:
            # the push stopped short (the block, or the fingers, met something): up, and the
            # next look tells where it went
            self._noticed("blocked", None, block.id, done.failure)
            self._rise("", block.id)
            return plan.end
        if done.failure is not None:
            raise _GiveUp(done.failure)
        return plan.end

    def _look_once(self, view: Pose, recovery: bool) -> Perception:
        self.looks += 1
        known = self._standing
        perception = self.source.look(self.backend, view, self.specs, known)
        self._record(StepRecord("", "", perception.timesteps, perception.failure, "look", recovery))
        if self.observers.on_perceived is not None:
            self.observers.on_perceived(perception)
        return perception

    def _loose_in(self, perception: Perception) -> list[BlockPose]:
        """The blocks a look saw that are not where placed blocks are believed to be, named
        after the look (detection ids repeat from one look to the next)."""
        believed = list(self.filled.values())
        loose = [
            b for b in perception.blocks if not any(same_place(b.pose, p.pose) for p in believed)
        ]
        if self.looks == 1 or self.source.stable_ids:
            return loose
        return [BlockPose(f"{b.id}/{self.looks}", b.pose, b.spec) for b in loose]

    def _shortfall(self, seen: Sequence[BlockPose], perception: Perception) -> str:
        """Which empty slots have no loose block of their size, in words ("" if none)."""
        need = Counter(
            s.block
            for s in self.config.structure.slots
            if s.id in self.active and s.id not in self.filled
        )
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

    # -- carrying ----------------------------------------------------------------------------

    def _carry_plan(self) -> None:
        """Plan the empty slots with the loose blocks and carry the plan out (first, a block
        still in an empty slot, out of tolerance, goes back into it: nothing else fits there)."""
        remaining = [
            s for s in self.config.structure.ids if s in self.active and s not in self.filled
        ]
        supports = self.config.structure.supports
        for slot_id in remaining:
            squatter = self._in_slot(slot_id)
            if squatter is None or any(s not in self.filled for s in supports[slot_id]):
                continue
            detail = f"block {squatter.id} lies partly in empty slot {slot_id}"
            self._noticed("in slot", slot_id, squatter.id, detail)
            if squatter.spec == self.config.structure.slot(slot_id).block:
                self._place(self.loose.pop(squatter.id), slot_id, None)
            else:  # of another size: out of the way, then look again
                others = [(b.pose, b.spec) for b in (*self.filled.values(), *self.loose.values())]
                self._set_aside_flat(squatter, others)
                self._look(recovery=True)
            return
        tool = self.backend.tool_pose()
        costs = self.costs if self.batch_plans == 0 else None
        moved = not _at_rest_at(tool, self.start)
        plan, problem = plan_scene(
            self.config, self._pickable(remaining), self.rng, tool, costs, remaining, moved
        )
        if (
            self.batch_plans == 0
            and costs is not None
            and self.config.planner
            in COST_AWARE | ({self.config.planner} if self.config.measure_all else set())
        ):
            self.predicted = round(plan.cost + (self.predicted or 0.0), 3)
            self.cost_failures += tuple(getattr(problem.cost, "failures", ()))
        self.batch_plans += 1
        steps = list(plan.steps)
        for i, (block_id, slot_id) in enumerate(steps):
            after = steps[i + 1] if i + 1 < len(steps) else None
            self._place(self.loose.pop(block_id), slot_id, after)

    def _blocked_at(self, block: BlockPose) -> int:
        """How often a pick descent was blocked where `block` lies."""
        here = block.pose.position[:2]
        return sum(math.dist(xy, here) < SAME_BLOCK for xy in self.blocked)

    def _pickable(self, remaining: Sequence[str]) -> list[BlockPose]:
        """The loose blocks to plan with: those no descent was blocked at and the open fingers
        can come down to clear of the blocks beside them, if they are enough for the empty
        slots (picking them may free the others); else those no descent was blocked at, if
        enough; else all."""
        loose = list(self.loose.values())
        need = Counter(self.config.structure.slot(s).block for s in remaining)
        unblocked = [b for b in loose if not self._blocked_at(b)]
        clear = [b for b in unblocked if self._graspable(b, remaining)]
        for choice in (clear, unblocked):
            have = Counter(b.spec for b in choice)
            if all(have[spec] >= n for spec, n in need.items()):
                return choice
        return loose

    def _grasp_offsets(self, block: BlockPose) -> list[float]:
        """Where along its long axis to grip `block`, in the order to try: at its centre, then
        a quarter of its length from the centre either way, then a third (the fingers still
        wholly on it: for a block lying turned against the build, its far end); where a
        descent was blocked at it, first a quarter away from the nearest block known beside it
        (the other way on each try after)."""
        length = max(block.spec.size[:2])
        quarter, third = GRASP_SHIFT * length, GRASP_FAR * length
        tries = self._blocked_at(block)
        if not tries:
            return [0.0, quarter, -quarter, third, -third]
        axis = np.array([math.cos(block.pose.yaw), math.sin(block.pose.yaw)])
        here = np.asarray(block.pose.position[:2])
        others = [b.pose.position[:2] for b in (*self.filled.values(), *self.loose.values())]
        others = [xy for xy in others if math.dist(xy, here) > SAME_BLOCK]
        side = 1.0
        if others:
            nearest = min(others, key=lambda xy: math.dist(xy, here))
            side = -1.0 if float((np.asarray(nearest) - here) @ axis) > 0 else 1.0
        if tries % 2 == 0:
            side = -side
        return [side * quarter, -side * quarter, side * third, -side * third, 0.0]

    def _obstacles(self, block: BlockPose, also=()) -> list[tuple[Pose, BlockSpec]]:
        """The blocks known besides `block`: those placed, the other loose ones and `also`."""
        known = (*self.filled.values(), *self.loose.values())
        return [(b.pose, b.spec) for b in known if b.id != block.id] + list(also)

    def _waypoints(self, block: BlockPose, slot_id: str, start: Pose, also=()) -> list[Waypoint]:
        """The carry of `block` into `slot_id` with the tool at `start`: gripped at the first
        of `_grasp_offsets` where the open fingers come down clear of the blocks known beside
        it (`clearance.fingers_clear`; else the first clear of the placed ones, else the
        first), and reached no lower than
        clears the blocks known near the way there (`clearance.reach_height`); `also`: blocks
        about to be there, ``(pose, spec)``."""
        others = self._obstacles(block, also)
        offsets = self._grasp_offsets(block)
        standing = self._standing
        # where none is clear of every block, the first clear of the placed ones
        offset = next(
            (o for o in offsets if self._fingers_clear(block, slot_id, o, others)),
            next(
                (o for o in offsets if self._fingers_clear(block, slot_id, o, standing)),
                offsets[0],
            ),
        )
        pick = self.carrier.waypoints(block, slot_id, offset)[DESCENT].pose
        reach = reach_height(start, pick, others, self.backend.fingertip_depth)
        waypoints = self.carrier.waypoints(block, slot_id, offset, reach)
        if reach > 0.0 and not self.backend.reaches(waypoints[1].pose):
            # the arm cannot be sent there (far out, the arm cannot rise as high): the plain
            # approach, as before there was anything in the way
            return self.carrier.waypoints(block, slot_id, offset)
        return waypoints

    def _on_build(self, waypoints: Sequence[Waypoint]) -> bool:
        """Whether a carry's open fingers come down on a placed block."""
        return not self._clear_of(waypoints, self._standing)

    def _fingers_clear(self, block: BlockPose, slot_id: str, offset: float, others) -> bool:
        return self._clear_of(self.carrier.waypoints(block, slot_id, offset), others)

    def _clear_of(self, waypoints: Sequence[Waypoint], others) -> bool:
        """Whether a carry's open fingers come down to its grasp clear of `others`."""
        grasp, opening = waypoints[DESCENT].pose, waypoints[0].width
        return fingers_clear(grasp, opening, self.backend.hand, others)

    def _graspable(self, block: BlockPose, slots: Sequence[str], also=()) -> bool:
        """Whether the open fingers can come down to `block` clear of the blocks known beside
        it (and `also`), gripping it at any of `_grasp_offsets`, for a slot of its size among
        `slots` (the grip's line is the block's, whichever slot)."""
        slot = next((s for s in slots if self.config.structure.slot(s).block == block.spec), None)
        if slot is None:
            return True
        others = self._obstacles(block, also)
        return any(self._fingers_clear(block, slot, o, others) for o in self._grasp_offsets(block))

    def _in_slots(self, block: BlockPose) -> bool:
        """Whether `block`'s footprint overlaps any slot's (on any layer)."""
        return any(self._lies_in(block, slot) for slot in self.config.structure.slots)

    def _in_slot(self, slot_id: str) -> BlockPose | None:
        """A loose block lying partly in an empty slot's place, on its layer (a knocked one,
        or one that fell there): it must go before anything can be placed there."""
        slot = self.config.structure.slot(slot_id)
        z = self.config.layout.slot_pose(slot).z
        return next(
            (
                b
                for b in self.loose.values()
                if abs(b.pose.z - z) <= SAME_BLOCK and self._lies_in(b, slot)
            ),
            None,
        )

    def _lies_in(self, block: BlockPose, slot) -> bool:
        """Whether `block`'s footprint overlaps `slot`'s place by more than `IN_SLOT_AREA`."""
        place = corners(self.config.layout.slot_pose(slot), slot.block)
        return overlap_area(place, corners(block.pose, block.spec)) > IN_SLOT_AREA

    def _place(self, block: BlockPose, slot_id: str, after: tuple[str, str] | None) -> None:
        """Carry `block` into `slot_id` and look at it; carry it again while it lies flat
        out of tolerance. Raises `_Replan` after any recovery."""
        recovered = False
        while True:
            if self.attempts[slot_id] >= MAX_ATTEMPTS:
                mine = [r.detail for r in self.recoveries if r.slot == slot_id]
                last = mine[-1] if mine else "no reason"
                raise _GiveUp(f"slot {slot_id}: {MAX_ATTEMPTS} carries failed; the last: {last}")
            again = recovered or self.attempts[slot_id] > 0
            self.attempts[slot_id] += 1
            seen = self._carry(block, slot_id, after, again)
            if seen is None:
                if recovered:
                    raise _Replan
                return
            block, recovered = seen, True

    def _carry(self, block, slot_id, after, again: bool) -> BlockPose | None:
        """One carry and its inspection: None if the block is in its slot, or the block as
        now seen, to carry again."""
        if self.config.inspect and self._slide_flat_clear(block, slot_id):
            self.attempts[slot_id] -= 1  # no carry into the slot was made
            self._look(recovery=True)  # where it is now, and the others
            raise _Replan
        waypoints = self._waypoints(block, slot_id, self.backend.tool_pose())
        # a block the open fingers can only come down to on the build is picked all the same
        # when the slots need it: what the fingers knock, a look at the build tells, after it
        knocks = self.config.inspect and self._on_build(waypoints)
        if knocks:
            after = None  # the arm stops after the retreat, to look
        if self.config.inspect:
            waypoints[-1] = self._clearing_retreat(waypoints[-1], slot_id)
        # the retreat goes on into the next carry, as without looking: the first look at the
        # block is a glance as the retreat ends; the view is for when that does not settle it
        placed = (self.config.layout.slot_pose(self.config.structure.slot(slot_id)), block.spec)
        following = self._following(after, waypoints[-1].pose, placed)
        done = run_waypoints(self.backend, waypoints, following)
        failed = done.failure is not None
        # a carry whose block is placed all the same (a blocked release) was no waste
        wasted = failed and not _blocked_release(done.failed_at)
        self._record(
            StepRecord(block.id, slot_id, done.timesteps, done.failure, "carry", again or wasted)
        )
        if failed and not self.config.inspect:
            raise _GiveUp(done.failure)
        if failed and _blocked_release(done.failed_at):
            self._release_again(block, slot_id, done, waypoints, following)
        elif failed and done.failed_at is waypoints[DESCENT] and not done.lost_hold:
            # the open fingers came down on something beside the block: rise, look again, and
            # take the others first, or grip this one nearer its other end
            self._noticed("blocked", slot_id, block.id, done.failure)
            self.blocked.append(block.pose.position[:2])
            self._rise(slot_id, block.id)
            if knocks:
                self._recheck()
            self._look(recovery=True)
            raise _Replan
        elif failed:
            if not done.lost_hold:
                raise _GiveUp(done.failure)
            trigger = "empty grasp" if done.failed_at.action is Action.GRIP else "dropped"
            self._noticed(trigger, slot_id, block.id, done.failure)
            self._rise(slot_id, block.id)
            if trigger == "dropped" or knocks:  # it may have fallen on the build, or the
                self._recheck()  # fingers knocked it
            self._look(recovery=True)
            raise _Replan
        self.order.append((block.id, slot_id))
        if self.observers.on_placed is not None:
            self.observers.on_placed(slot_id)
        if not self.config.inspect:
            self.filled[slot_id] = block
            return None
        # the tool keeps the yaw it released at: the wrist need not turn to look
        seen = self._inspect(block, slot_id, waypoints[-1].pose.yaw, again, after, placed)
        if knocks:
            standing = len(self.filled)
            self._noticed(
                "cramped", slot_id, block.id, f"block {block.id} was gripped beside the build"
            )
            self._recheck()
            if len(self.filled) < standing:  # knocked: where those blocks are now, and replan
                self._look(recovery=True)
                raise _Replan
        return seen

    def _following(self, after, retreat: Pose, placed) -> Waypoint | None:
        """The move the retreat (to `retreat`) from a slot blends into: the first move of the
        next carry, `after` (the glance at the block is taken as the retreat ends), if its
        block is still loose, with the block just `placed` (pose, spec) in its slot; else
        none (the arm stops)."""
        block = self.loose.get(after[0]) if after else None
        if block is None or not self._graspable(block, [after[1]], [placed]):
            return None  # none, or one slid clear first (`_slide_flat_clear`)
        return first_move(self._waypoints(block, after[1], retreat, [placed]))

    def _clearing_retreat(self, retreat: Waypoint, slot_id: str) -> Waypoint:
        """The retreat from a slot, straight up until the tool clears every block top that
        stands by `INSPECT_CLEARANCE` (the height the slot's view would have): the glance is
        taken there, and the free travel to the next block leaves from there (from lower, a
        joint-space travel can cut down through the courses below; the view's rise used to
        keep it clear)."""
        slots = (*self.filled, slot_id)
        clear = clearing_height(self.config.structure, self.config.layout, slots)
        pose = retreat.pose
        if pose.z >= clear:
            return retreat
        return replace(retreat, pose=Pose(pose.x, pose.y, clear, pose.yaw))

    def _slot_view(self, slot_id: str, yaw: float, also: Sequence[str] = ()) -> Pose:
        """The view straight down at a slot (`inspection_view`), the tool turned by `yaw`,
        clear of the filled slots' blocks and of those of `also`."""
        others = [s for s in dict.fromkeys((*self.filled, *also)) if s != slot_id]
        layout = self.config.layout
        return inspection_view(self.config.structure, layout, self.backend, slot_id, others, yaw)

    def _inspect(self, block, slot_id: str, yaw: float, again: bool, after=None, placed=None):
        """Judge a block just placed: from a glance at the end of the retreat (no move), or,
        where that does not show the block whole and in tolerance, from the slot's view (the
        tool at `yaw`), which frames it with `SEARCH_MARGIN` around, passing it on the way to
        the next carry, `after` (with the block just `placed` in its slot), if there is one."""
        # the blocks known around it, placed or loose: their top faces are not its
        beside = [(b.pose, b.spec) for b in (*self.filled.values(), *self.loose.values())]
        seen, verdict = self._look_at(block, slot_id, None, beside, again)
        if seen.failure is None and not self._settles(seen, verdict, slot_id):
            # a block seen out of place is a fault's doing (or a false alarm): looking again
            # is recovery; one the glance could not make out is the price of glancing
            wrong = seen.estimate is not None and not seen.estimate.cut and not verdict.ok
            view = self._slot_view(slot_id, yaw)
            then = self._following(after, view, placed)  # that carry as it leaves the view
            seen, verdict = self._look_at(block, slot_id, view, beside, again or wrong, then)
        self._verdict(verdict)
        if seen.failure is not None:
            raise _GiveUp(seen.failure)
        if verdict.ok:
            self.filled[slot_id] = BlockPose(block.id, verdict.pose, block.spec)
            return None
        lies_flat = verdict.whole and verdict.tilt <= math.radians(self.config.tolerances.tilt_deg)
        if lies_flat:
            self._noticed("misplaced", slot_id, block.id, verdict.reason)
            return BlockPose(block.id, verdict.pose, block.spec)
        self._noticed("missing", slot_id, block.id, verdict.reason)
        self._recheck()  # where it went, it may have knocked others
        self._look(recovery=True)
        raise _Replan

    def _settles(self, seen: Inspection, verdict: Verdict, slot_id: str) -> bool:
        """Whether a glance settles a block: its face made out, within the tolerances by
        `GLANCE_SLACK` and `GLANCE_TURN` to spare (a glance sees part of the face, and what it
        makes of it may be off by a little)."""
        if not verdict.ok or seen.estimate is None or seen.estimate.cut:
            return False
        slot = self.config.structure.slot(slot_id)
        target, tolerances = self.config.layout.slot_pose(slot), self.config.tolerances
        estimate = seen.estimate
        check = check_block(
            slot_id, verdict.block, estimate.pose, estimate.tilt, target, slot.block, tolerances
        )
        return check.position_error_m <= tolerances.position - GLANCE_SLACK and (
            check.yaw_error_deg <= tolerances.yaw_deg - GLANCE_TURN
        )

    def _look_at(self, block: BlockPose, slot_id: str, view, beside, recovery: bool, then=None):
        """Look at `slot_id` from `view` for `block` (on the way to `then`, the move that
        comes next, if known) and judge what is seen: (the inspection, the robot's verdict)."""
        slot = self.config.structure.slot(slot_id)
        target = self.config.layout.slot_pose(slot)
        seen = self.source.inspect(self.backend, view, target, slot.block, beside, then)
        self._record(
            StepRecord(block.id, slot_id, seen.timesteps, seen.failure, "inspect", recovery)
        )
        return seen, judge(slot_id, block.id, seen, target, slot.block, self.config.tolerances)

    def _verdict(self, verdict: Verdict) -> None:
        self.verdicts.append(verdict)
        if self.observers.on_inspected is not None:
            self.observers.on_inspected(verdict)

    def _recheck(self) -> None:
        """Look again at every filled slot nothing rests on (a block that fell may have
        knocked the build; a covered block's top cannot be seen), and at every one a knocked
        block rested on, once that block is out of the plan (a fall that moved a block may
        have moved the one under it). A slot whose block is out of tolerance is emptied: its
        block is loose again, for the next look to find. One whose block something unknown
        rests on (one that fell onto it) stays filled: what rests there is looked for and set
        aside (`_uncover`), once, and the slot looked at again (emptied if still hidden)."""
        supports = self.config.structure.supports
        yaw = self.backend.tool_pose().yaw
        # a knocked block is still about the build until a look finds it: every view clears
        # the blocks of the slots filled as the recheck began (lower, the way from one view to
        # the next would sweep through them)
        standing = tuple(self.filled)
        checked: set[str] = set()
        hidden: list[str] = []
        uncovered = False
        while True:  # a knocked block taken out uncovers the ones it rested on: look at those
            covered = {s for t in self.filled for s in supports[t]}
            due = [s for s in self.filled if s not in covered and s not in checked]
            if not due and hidden and not uncovered:
                uncovered = True
                self._uncover(hidden)
                checked -= set(hidden)
                continue
            if not due:
                return
            checked.update(due)
            hidden += self._recheck_slots(due, yaw, standing, uncovered)

    def _recheck_slots(
        self, slots: Sequence[str], yaw: float, standing: Sequence[str], uncovered: bool
    ) -> list[str]:
        """Look again at each of `slots` (the views clear the blocks of `standing`): the
        slots whose blocks something unknown rests on, hiding them, until a look for what
        rests there has been made (`uncovered`); after it, one still hidden is emptied as a
        knocked one is (the robot cannot tell where its block is)."""
        hidden = []
        for filled_id in slots:
            placed = self.filled[filled_id]
            view = self._slot_view(filled_id, yaw, standing)
            beside = [(b.pose, b.spec) for s, b in self.filled.items() if s != filled_id]
            beside += [(b.pose, b.spec) for b in self.loose.values()]
            seen, verdict = self._look_at(placed, filled_id, view, beside, True)
            if seen.failure is not None:
                raise _GiveUp(seen.failure)
            self._verdict(verdict)
            if verdict.ok:
                self.filled[filled_id] = BlockPose(placed.id, verdict.pose, placed.spec)
            elif verdict.hidden and not uncovered:
                self._noticed("covered", filled_id, placed.id, verdict.reason)
                hidden.append(filled_id)
            else:
                self._noticed("knocked", filled_id, placed.id, verdict.reason)
                del self.filled[filled_id]
        return hidden

    def _top(self, slot) -> float:
        """The height of the top of `slot`'s block, placed, less `SAME_LEVEL`."""
        return self.config.layout.slot_pose(slot).z + slot.block.size[2] / 2 - SAME_LEVEL

    def _uncover(self, hidden: Sequence[str]) -> None:
        """Look at the build from over it and set aside each loose block seen lying on one
        of the `hidden` slots' blocks (over its footprint, its bottom at its top), flat or
        on a side (gripped across its thickness, as `_push_over` sets one down)."""
        view = look_views(self.config.layout, self.backend)[-1]  # the one over the build
        perception = self._look_once(view, recovery=True)
        if perception.failure is not None:
            return  # the looks again at the slots tell
        slots = [self.config.structure.slot(s) for s in hidden]
        others = [(b.pose, b.spec) for b in (*self.filled.values(), *self.loose.values())]

        def on_hidden(block: BlockPose, height: float) -> bool:
            bottom = block.pose.z - height / 2
            return any(self._lies_in(block, slot) and bottom >= self._top(slot) for slot in slots)

        for block in self._loose_in(perception):
            if on_hidden(block, block.spec.size[2]):
                detail = f"block {block.id} rests on the build, {block.pose.z * 1000:.0f} mm up"
                self._noticed("stacked", None, block.id, detail)
                self._set_aside_flat(block, others)
        for block in perception.fallen:
            width, thickness = min(block.spec.size[:2]), block.spec.size[2]
            if on_hidden(block, width):
                detail = (
                    f"block {block.id} lies on a side on the build, {block.pose.z * 1000:.0f} mm up"
                )
                self._noticed("fallen", None, block.id, detail)
                self._set_aside(block, thickness, width / 2, others)


#: a block lying on a side whose centre is this much (m) above half its width rests on
#: something
ON_TABLE = 0.005
#: a glance at a block just placed settles it only within the position and yaw tolerances
#: by this much (m, degrees) to spare; a block nearer their edge is looked at from its view
GLANCE_SLACK = 0.003
GLANCE_TURN = 2.0
#: the descent to a block `skills.set_down` picks up where it lies, and the opening that lets
#: it go
SET_DOWN_DESCENT = 2
SET_DOWN_RELEASE = 7
#: the closed fingers' descent behind a block `skills.slide_along` slides (the push follows)
SLIDE_DESCENT = 2
#: the closed fingers' descent beside a block `skills.tip_over` pushes over (the push follows)
PUSH_DESCENT = 2
#: the pick-and-place's descent to the block (`skills.pick_place`)
DESCENT = 2
#: clutter is gripped this far (m) below its top
CLUTTER_GRIP = 0.01
#: a grip moved off a block's centre: this fraction of its length, then this (the Panda's
#: 22 mm fingers then span 14-36 mm of a Jenga block's 37.5 mm half)
GRASP_SHIFT = 0.25
GRASP_FAR = 1 / 3


def _blocked_release(waypoint: Waypoint | None) -> bool:
    """The failed action was the release (the grip that opens and waits, holding nothing)."""
    return (
        waypoint is not None
        and waypoint.action is Action.GRIP
        and waypoint.min_hold is None
        and waypoint.wait
    )


#: closed fingers coming down to push need this much room (m) from any standing block's side
PUSH_ROOM = 0.02


def _room(point: tuple[float, float], known: Sequence[tuple[Pose, BlockSpec]]) -> bool:
    """No known block's footprint comes within `PUSH_ROOM` of `point`."""
    return all(gap(point, pose, spec) >= PUSH_ROOM for pose, spec in known)


def _push_room(block: BlockPose, side: int, standing, loose=()) -> bool:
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


#: a block on its side is slid along until its end is this far (m) past the standing blocks
#: it lay against, ...
SLIDE_ROOM = 0.03
#: ... if that is at most this far (m)
SLIDE_MAX = 0.25
#: standing blocks this close (m) to a block on its side are what it lies against
SLIDE_NEAR = 0.03
#: a block lying in one place is slid at most this often (then gripped or set aside as it is)
MAX_SLIDES = 2
#: the closed fingers come down behind it this far (m) from every standing block at least
#: (they come down beside what it lies against, as close as it lies)
SLIDE_FINGER_ROOM = 0.001


@dataclass(frozen=True)
class SlidePlan:
    """A slide `_slide_plan` chose: which way along the block's length, how far (m), which
    way across it the fingers overhang (away from what it lies against), and its waypoints
    (`skills.slide_along`)."""

    direction: int
    distance: float
    away: tuple[float, float]
    waypoints: tuple[Waypoint, ...]
    #: where the block lies once slid
    end: Pose


def _slide_plan(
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


#: a block pushed over lands this far (m) from every loose block
LAND_ROOM = 0.005


#: a loose block whose footprint overlaps an empty slot's by more than this (m²) lies in it
IN_SLOT_AREA = 1e-5
#: a loose block whose bottom is this far (m) above the table rests on something
RESTING_ON = 0.005
#: a block set aside goes where its centre is this far (m) from every other block's, beyond
#: the two blocks' half lengths
ASIDE_CLEARANCE = 0.015
#: candidate spots for it, on a grid this fine (m) over the pick area
ASIDE_GRID = 0.01


def _free_spot(
    layout: CellLayout,
    block: BlockPose,
    others: Sequence[tuple[Pose, BlockSpec]],
    reaches: Callable[[tuple[float, float]], bool] = lambda xy: True,
) -> tuple[float, float] | None:
    """The point of the pick area farthest from every other block that the arm `reaches`, if
    it is far enough that `block` set down there, at any yaw, touches none (None otherwise)."""
    half = max(block.spec.size[:2]) / 2
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    xs = np.arange(cx - sx / 2 + half, cx + sx / 2 - half + 1e-9, ASIDE_GRID)
    ys = np.arange(cy - sy / 2 + half, cy + sy / 2 - half + 1e-9, ASIDE_GRID)
    spots = []
    for x in xs:
        for y in ys:
            gap = min(
                (
                    math.dist((x, y), pose.position[:2]) - half - max(spec.size[:2]) / 2
                    for pose, spec in others
                    if math.dist(pose.position[:2], block.pose.position[:2]) > SAME_BLOCK
                ),
                default=math.inf,
            )
            if gap >= ASIDE_CLEARANCE:
                spots.append((gap, (float(x), float(y))))
    spots.sort(key=lambda spot: -spot[0])
    return next((xy for _, xy in spots if reaches(xy)), None)


def _near(xy: tuple[float, float], others) -> bool:
    return any(math.dist(xy, other) < CUT_SEEN for other in others)


def _seen(block: BlockPose, seen: Sequence[BlockPose]) -> bool:
    return any(same_place(block.pose, other.pose) for other in seen)


def _at_rest_at(a: Pose, b: Pose) -> bool:
    """Two tool poses the cost lab need not tell apart (within 2 mm and half a degree)."""
    turn = abs(math.remainder(a.yaw - b.yaw, math.tau))
    return math.dist(a.position, b.position) < 0.002 and turn < math.radians(0.5)


def same_place(a: Pose, b: Pose) -> bool:
    """Two sightings of one block (or a sighting of a block where one is believed to be)."""
    return math.dist(a.position[:2], b.position[:2]) < SAME_BLOCK and abs(a.z - b.z) < SAME_LEVEL
