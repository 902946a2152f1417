"""The loop: look → plan → act → inspect → recover → replan, until the structure is built.

    ┌──────────────┐   every empty slot has a block   ┌──────┐
    │ look (search)│ ───────────────────────────────▶ │ plan │
    └──────────────┘                                  └──┬───┘
       ▲     ▲ too few, awkward: straighten, look again  │ (block, slot) in order
       │     └───────────────────────┐                   ▼
       │ batch built: feed the next  │  ┌─────────────────────────────┐
       │                             └──│ act: carry b → s (an agent) │
       │                                └──────────────┬──────────────┘
       │      out of place, lying flat: carry it again │
       │         ┌─────────────────────────────────────┤
       │         │                                     ▼
       │         │               ┌─────────────────────────────────────┐
       └─────────┴── replan ◀────│ inspect s; recover what went wrong  │
                                 └─────────────────────────────────────┘

Each box is a stage of its own: `search` (looking for loose blocks), `carrying` (the waypoints
of a carry, clear of what is known), `inspection` (the look at each placed block, the recheck
of the build) and `recovery` (one module per recovery). They share the world model
(`world.WorldModel`: what the robot believes, changed only by perception and by the outcomes of
actions) and hand *tasks* (`tasks`) to an *agent* (`agent.Agent`: an arm with its own
`Manipulator`, eyes, reach and pick area). The loop imports nothing from the simulator, so the
same loop drives the simulated cell and a real arm; judging the episode from the simulator's
truth is the scorer's job (`assemblyrl.sim.scorer`), never this loop's.

Each slot gets `LoopSettings.max_attempts` carries and each search `max_looks` looks; past them
the episode fails with the reason. A structure whose loose blocks do not all fit the pick area
is fed in batches (`assemblyrl.feeding`): the loop builds the slots of one batch, has a
`Feeder` lay the next batch's blocks in the pick area, looks again, and plans from there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.executor import Carrier
from assemblyrl.feeding import Feeder, feed_batches
from assemblyrl.loop import carrying
from assemblyrl.loop.agent import Agent
from assemblyrl.loop.config import RunConfig
from assemblyrl.loop.context import Context
from assemblyrl.loop.inspection import REPLAN, final_check, inspect, recheck
from assemblyrl.loop.journal import Assembly, GiveUp, Journal, Observers
from assemblyrl.loop.recovery.held import let_go_if_held
from assemblyrl.loop.recovery.release import blocked_release, release_again
from assemblyrl.loop.recovery.set_aside import set_aside_flat
from assemblyrl.loop.recovery.slide import slide_flat_clear
from assemblyrl.loop.recovery.slot_taken import slot_taken
from assemblyrl.loop.search import look
from assemblyrl.loop.tasks import Carry
from assemblyrl.loop.world import WorldModel
from assemblyrl.perception import StateSource
from assemblyrl.planning.scene import COST_AWARE, CostSource, plan_scene
from assemblyrl.skills import Action
from assemblyrl.types import BlockPose, Pose

#: the whole build is checked this many times at most before the robot calls it done (each
#: check that finds a block out of its slot has it built again, and checks once more)
FINAL_CHECKS = 3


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
    carrier = Carrier.of(
        config.structure, config.layout, config.skills, backend.base_position, backend.hand.hang
    )
    agent = Agent(backend, source, carrier, config.layout)
    world = WorldModel(config.structure, config.layout, agents=(agent.name,))
    ctx = Context(config, world, Journal(observers or Observers()), agent)
    return Loop(ctx, rng, costs).run(batches, feeder)


class Loop:
    """One run of the loop (see the module): the plan, the batches fed, and the state machine
    that turns them into tasks."""

    def __init__(self, ctx: Context, rng: np.random.Generator, costs: CostSource | None):
        self.ctx, self.rng, self.costs = ctx, rng, costs
        #: plans made since the last batch was fed (its first plan is on the cost model)
        self.batch_plans = 0
        #: batches fed so far
        self.fed = 0

    def run(self, batches: Sequence[Sequence[str]], feeder: Feeder | None) -> Assembly:
        """Look, plan, carry, inspect and recover until every slot is believed filled, or the
        robot gives up."""
        world, failure, checks = self.ctx.world, None, 0
        try:
            while True:
                while len(world.placed) < len(self.ctx.structure.slots):
                    if world.active <= set(world.placed):
                        self.feed(batches[self.fed], feeder if self.fed else None)
                    self.plan_and_carry()
                if not self.ctx.config.inspect or checks == FINAL_CHECKS:
                    break
                checks += 1
                if not final_check(self.ctx):
                    break
                look(self.ctx, recovery=True)  # where the blocks out of place are now
        except GiveUp as exc:
            failure = str(exc)
        return self.ctx.journal.assembly(failure, max(self.fed, 1))

    def feed(self, batch: Sequence[str], feeder: Feeder | None) -> None:
        """Have `feeder` lay the blocks of `batch` in the pick area (None: they lie there
        already, at the start), then look for them."""
        if feeder is not None:
            failure = feeder.refill(batch)
            if failure is not None:
                raise GiveUp(f"refilling the pick area: {failure}")
        self.fed += 1
        self.ctx.world.fed(batch)
        self.batch_plans = 0
        look(self.ctx, recovery=False)

    # -- plan ------------------------------------------------------------------------------

    def plan_and_carry(self) -> None:
        """Plan the empty slots with the loose blocks and carry the plan out, up to the first
        recovery (then the loop plans again); first, a block still in an empty slot, out of
        tolerance, goes back into it (nothing else fits there)."""
        ctx, world = self.ctx, self.ctx.world
        remaining = world.empty(ctx.structure)
        if self.squatter(remaining):
            return
        tool = ctx.agent.tool_pose()
        costs = self.costs if self.batch_plans == 0 else None
        moved = not _at_rest_at(tool, ctx.agent.start)
        pickable = carrying.pickable(ctx, remaining)
        plan, problem = plan_scene(ctx.config, pickable, self.rng, tool, costs, remaining, moved)
        measured = COST_AWARE | ({ctx.config.planner} if ctx.config.measure_all else set())
        if self.batch_plans == 0 and costs is not None and ctx.config.planner in measured:
            journal = ctx.journal
            journal.predicted = round(plan.cost + (journal.predicted or 0.0), 3)
            journal.cost_failures += tuple(getattr(problem.cost, "failures", ()))
        self.batch_plans += 1
        steps = list(plan.steps)
        for i, (block_id, slot_id) in enumerate(steps):
            after = steps[i + 1] if i + 1 < len(steps) else None
            if not self.place(world.taken(block_id), slot_id, after):
                return

    def squatter(self, remaining: Sequence[str]) -> bool:
        """Deal with a loose block lying partly in an empty slot whose supports stand, if
        there is one: carried into it if of its size, else set aside (and look again).
        Whether there was one."""
        ctx, world = self.ctx, self.ctx.world
        supports = ctx.structure.supports
        for slot_id in remaining:
            squatter = world.in_slot(slot_id)
            if squatter is None or any(s not in world.placed for s in supports[slot_id]):
                continue
            detail = f"block {squatter.id} lies partly in empty slot {slot_id}"
            ctx.journal.noticed("in slot", slot_id, squatter.id, detail, squatter.pose.position)
            if squatter.spec == ctx.structure.slot(slot_id).block:
                self.place(world.taken(squatter.id), slot_id, None)
            else:  # of another size: out of the way, then look again
                set_aside_flat(ctx, squatter, world.known())
                look(ctx, recovery=True)
            return True
        return False

    # -- act and inspect -----------------------------------------------------------------------

    def place(self, block: BlockPose, slot_id: str, after: tuple[str, str] | None) -> bool:
        """Carry `block` into `slot_id` and look at it; carry it again while it lies flat out
        of tolerance. Whether the plan goes on (False after any recovery: plan again)."""
        ctx, recovered = self.ctx, False
        limit = ctx.settings.max_attempts
        while True:
            if ctx.world.attempts[slot_id] >= limit:
                last = ctx.journal.last_reason(slot_id)
                raise GiveUp(f"slot {slot_id}: {limit} carries failed; the last: {last}")
            again = recovered or ctx.world.attempts[slot_id] > 0
            ctx.world.carrying(slot_id)
            seen = self.carry(block, slot_id, after, again)
            if seen is REPLAN:
                return False
            if seen is None:
                return not recovered
            block, recovered = seen, True

    def carry(self, block: BlockPose, slot_id: str, after, again: bool) -> BlockPose | str | None:
        """One carry and its inspection: None if the block is in its slot, the block as now
        seen, to carry again, or `REPLAN`."""
        ctx, world, inspecting = self.ctx, self.ctx.world, self.ctx.config.inspect
        if inspecting and slide_flat_clear(ctx, block, slot_id):
            world.not_carried(slot_id)  # no carry into the slot was made
            look(ctx, recovery=True)  # where it is now, and the others
            return REPLAN
        waypoints = carrying.carry_waypoints(ctx, block, slot_id, ctx.agent.tool_pose())
        # a block the open fingers can only come down to on the build is picked all the same
        # when the slots need it: what the fingers knock, a look at the build tells, after it
        knocks = inspecting and carrying.on_build(ctx, waypoints)
        if knocks:
            after = None  # the arm stops after the retreat, to look
        if inspecting:
            waypoints[-1] = carrying.clearing_retreat(ctx, waypoints[-1], slot_id)
        # the retreat goes on into the next carry, as without looking: the first look at the
        # block is a glance as the retreat ends; the view is for when that does not settle it
        placed = (ctx.layout.slot_pose(ctx.structure.slot(slot_id)), block.spec)
        task = Carry(
            block, slot_id, waypoints, carrying.following(ctx, after, waypoints[-1].pose, placed)
        )
        world.grasped(ctx.agent.name, block.id)
        done = ctx.agent.do(task)
        world.grasped(ctx.agent.name, None)
        # a carry whose block is placed all the same (a blocked release) was no waste
        failed = done.failure is not None
        wasted = failed and not blocked_release(done.failed_at)
        ctx.record(task, done.timesteps, done.failure, again or wasted)
        if failed and not inspecting:
            raise GiveUp(done.failure)
        if failed and blocked_release(done.failed_at):
            if release_again(ctx, task, done):
                return REPLAN
        elif failed:
            return self.carry_failed(task, done, knocks)
        ctx.journal.placed(block.id, slot_id)
        if not inspecting:
            world.placed_in(slot_id, block)
            return None
        # the tool keeps the yaw it released at: the wrist need not turn to look
        seen = inspect(ctx, block, slot_id, waypoints[-1].pose.yaw, again, after, placed)
        if seen is REPLAN or not knocks:
            return seen
        standing = len(world.placed)
        detail = f"block {block.id} was gripped beside the build"
        ctx.journal.noticed("cramped", slot_id, block.id, detail)
        recheck(ctx)
        if len(world.placed) < standing:  # knocked: where those blocks are now, and replan
            look(ctx, recovery=True)
            return REPLAN
        return seen

    def carry_failed(self, task: Carry, done, knocks: bool) -> str:
        """A carry that failed before its release: recover, and plan again (`REPLAN`)."""
        ctx, block, slot_id = self.ctx, task.block, task.slot
        if done.failed_at is task.waypoints[carrying.DESCENT] and not done.lost_hold:
            # the open fingers came down on something beside the block: rise, look again, and
            # take the others first, or grip this one nearer its other end
            ctx.journal.noticed("blocked", slot_id, block.id, done.failure)
            ctx.world.descent_blocked(block.pose.position[:2])
            ctx.rise(slot_id, block.id)
            if knocks:
                recheck(ctx)
            look(ctx, recovery=True)
            return REPLAN
        if let_go_if_held(ctx, task.waypoints[0], done):
            look(ctx, recovery=True)
            return REPLAN
        taken = slot_taken(ctx, task, done)
        if taken is not None:  # the block put aside: what lies in the slot?
            if taken.dropped or knocks:  # it fell on its way over the build, or the fingers
                recheck(ctx)  # knocked it
            look(ctx, recovery=True, first=(taken.view,))
            return REPLAN
        if not done.lost_hold:
            raise GiveUp(done.failure)
        trigger = "empty grasp" if done.failed_at.action is Action.GRIP else "dropped"
        ctx.journal.noticed(trigger, slot_id, block.id, done.failure)
        ctx.rise(slot_id, block.id)
        if trigger == "dropped" or knocks:  # it may have fallen on the build, or the
            recheck(ctx)  # fingers knocked it
        look(ctx, recovery=True)
        return REPLAN


def _at_rest_at(a: Pose, b: Pose) -> bool:
    """Two tool poses the cost lab need not tell apart (within 2 mm and half a degree)."""
    turn = abs(math.remainder(a.yaw - b.yaw, math.tau))
    return math.dist(a.position, b.position) < 0.002 and turn < math.radians(0.5)
