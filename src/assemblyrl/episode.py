"""One simulated episode: a fresh cell, the closed loop on it, and the scorer's verdict.

This is where the simulator meets the pipeline: the cell, its arm behind the `Manipulator`
protocol (with faults injected if asked), the state source, the learned cost model measured
in the cost lab, and, once the loop is done, the scorer's check of every block from the
simulator's truth. The pipeline itself never sees the simulator.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.errors import ConfigError, PlanningError
from assemblyrl.executor import Carrier, travel_heights
from assemblyrl.feeding import feed_batches
from assemblyrl.metrics import EpisodeRecord, FaultRecord, InspectionRecord, Recovery
from assemblyrl.outputs import cache_dir
from assemblyrl.perception import Perception, StateSource, VisionSource
from assemblyrl.pipeline import COST_AWARE, Assembly, Observers, RunConfig, assemble, check_failure
from assemblyrl.planning.costs import MeasuredCost
from assemblyrl.planning.learned import LearnedCost, shipped_model
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.faults import SYMPTOMS, FaultyManipulator, Injected
from assemblyrl.sim.lab import MoveLab, model_key, scene_key
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.scorer import (
    blocks_short,
    in_place,
    lies_at,
    settle_blocks,
    slot_ok,
    slot_trouble,
    verify,
)
from assemblyrl.sim.truth import TruthSource
from assemblyrl.sim.world import Cell, sample_layout
from assemblyrl.skills import SkillParams, grasp_variant
from assemblyrl.structures.spec import Structure, validate
from assemblyrl.tasks import success
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.validation import require_choice
from assemblyrl.viewpoints import look_views, pick_tiles
from assemblyrl.workcell import CellLayout

#: state source name -> how an episode makes it from its cell and config
STATE_SOURCES: dict[str, Callable[[Cell, RunConfig], StateSource]] = {
    "truth": lambda cell, config: TruthSource(cell),
    "vision": lambda cell, config: VisionSource(_vision(config)),
}


def _vision(config: RunConfig):
    if config.vision is None:
        raise ValueError("the vision state source needs a VisionConfig")
    return config.vision


@dataclass(frozen=True)
class Hooks:
    """Optional callbacks into an episode (video, pictures, overlays); none changes it."""

    on_cell: Callable[[Cell], None] | None = None  # before the arm moves
    on_perceived: Callable[[Perception], None] | None = None  # after each look
    on_done: Callable[[Cell], None] | None = None  # after the check


def block_ids(structure: Structure) -> list[tuple[str, BlockSpec]]:
    """One loose block per slot, named B1..Bn in slot order, of that slot's size."""
    return [(f"B{i + 1}", slot.block) for i, slot in enumerate(structure.slots)]


def batch_blocks(structure: Structure, slots: Sequence[str]) -> list[tuple[str, BlockSpec]]:
    """The loose blocks (`block_ids`) of the slots of one batch, in slot order."""
    wanted = set(slots)
    return [
        (b, spec)
        for (b, spec), slot in zip(block_ids(structure), structure.slots, strict=True)
        if slot.id in wanted
    ]


def layout_blocks(
    structure: Structure,
    layout: CellLayout,
    rng: np.random.Generator,
    slots: Sequence[str] | None = None,
    occupied: Sequence[tuple[Pose, BlockSpec]] = (),
) -> list[BlockPose]:
    """Loose blocks at random poses drawn from `rng`, clear of the `occupied` blocks: one per
    slot of `slots` (None: of every slot; an episode lays out its first batch, `first_batch`).

    Raises:
        ConfigError: they do not fit the pick area.
    """
    specs = block_ids(structure) if slots is None else batch_blocks(structure, slots)
    poses = sample_layout([spec for _, spec in specs], layout, rng, occupied=occupied)
    return [BlockPose(b, pose, spec) for (b, spec), pose in zip(specs, poses, strict=True)]


def first_batch(structure: Structure, layout: CellLayout) -> tuple[str, ...]:
    """The slots whose blocks lie in the pick area when an episode starts (every slot, where
    they all fit)."""
    return feed_batches(structure, layout)[0]


#: the stream refills draw from, beside the episode's seed
REFILL_STREAM = 0xFEED


def refill_layouts(structure: Structure, layout: CellLayout, seed: int) -> list[list[BlockPose]]:
    """The loose blocks of each later batch of episode `seed`, as its refills lay them on an
    empty pick area (a run's refill draws around any block still lying there)."""
    rng = np.random.default_rng([seed, REFILL_STREAM])
    batches = feed_batches(structure, layout)[1:]
    return [layout_blocks(structure, layout, rng, batch) for batch in batches]


class CellFeeder:
    """The simulator's refill of the pick area: the blocks of a batch laid at random where no
    block lies (as a person would put them down), from their own stream of the episode's
    seed.

    Args:
        cell: the simulated cell.
        structure: what is built (which blocks a batch brings).
        seed: the episode's seed.
    """

    def __init__(self, cell: Cell, structure: Structure, seed: int) -> None:
        self.cell, self.structure = cell, structure
        self.rng = np.random.default_rng([seed, REFILL_STREAM])

    def refill(self, slots: Sequence[str]) -> str | None:
        """Lay the blocks of `slots` in the pick area; why not, if they do not fit."""
        cell = self.cell
        (cx, cy), (sx, sy) = cell.layout.pick_center, cell.layout.pick_size
        lying = []
        for block, spec in cell.blocks.items():
            pose = cell.block_state(block)[0]
            reach = max(spec.size[:2]) / 2  # a block whose outline may reach into the area
            if abs(pose.x - cx) <= sx / 2 + reach and abs(pose.y - cy) <= sy / 2 + reach:
                lying.append((pose, spec))
        try:
            blocks = layout_blocks(self.structure, cell.layout, self.rng, slots, lying)
        except ConfigError as exc:
            return str(exc)
        for block in blocks:
            cell.add_block(block.id, block.spec, block.pose)
        return None


def check_layouts(structure: Structure, layout: CellLayout, seeds: Sequence[int]) -> None:
    """Refuse, before any episode, seeds whose loose blocks cannot be laid out.

    Each episode draws its layout first from a generator seeded with its seed, so drawing it
    here (microseconds to milliseconds) tells exactly whether that episode could start. The
    later batches of a structure fed in batches are drawn on an empty pick area (where the
    episode's refills draw around any block still lying there).

    Raises:
        ConfigError: naming the first seed whose blocks do not fit.
    """
    first = first_batch(structure, layout)
    for seed in seeds:
        try:
            layout_blocks(structure, layout, np.random.default_rng(seed), first)
            refill_layouts(structure, layout, seed)
        except ConfigError as exc:
            raise ConfigError(f"seed {seed}: {exc}") from None


def set_up_cell(cell: Cell, structure: Structure, blocks: Sequence[BlockPose]) -> None:
    """Put the loose blocks and the slots' ghosts into a fresh cell."""
    for block in blocks:
        cell.add_block(block.id, block.spec, block.pose)
    for slot in structure.slots:
        cell.add_ghost(slot)


def arm_base(robot: str) -> tuple[float, ...]:
    """Where a registered arm's base stands (yaws are chosen relative to it)."""
    return ARMS[robot].model().base_position


def scene_costs(
    config: RunConfig, blocks: Sequence[BlockPose], start: Pose | None = None
) -> MeasuredCost:
    """The learned manipulation cost of a scene: segments measured in simulation, cached.

    The lab that measures them builds the scene as the robot believes it to be (the estimated
    block poses), so the model is what the robot can learn, not what only the simulator knows;
    its first moves start where the arm is when it plans (`start`, a tool pose at rest; None:
    home, where an episode starts).
    """
    slots = config.structure.slots
    key = scene_key(config.robot, config.layout, slots, blocks, config.skills, config.motion, start)
    travel_z = travel_heights(config.structure, config.layout, config.skills)

    def lab() -> MoveLab:
        return MoveLab(
            config.robot,
            config.layout,
            slots,
            blocks,
            travel_z,
            config.skills,
            config.motion,
            start,
        )

    by_id = {b.id: b for b in blocks}

    def grasp(block: str, slot: str) -> int:
        b, target = by_id[block], config.layout.slot_pose(config.structure.slot(slot))
        symmetry, yaws = b.spec.yaw_symmetry, config.skills.yaw_range
        return grasp_variant(b.pose, target, symmetry, yaws, arm_base(config.robot))

    return MeasuredCost.cached(cache_dir() / f"costs-{config.robot}-{key}.json", lab, grasp)


#: the manipulation-cost models `--cost` chooses from
COSTS = ("measured", "learned")


def require_cost(
    cost: str | None, robot: str, motion: MotionConfig, planner: str | None = None
) -> str:
    """The cost model `cost` names (None: "measured"), checked before any work: one there is
    for `robot` and `motion`, and, when `planner` is given and `cost` was chosen, one that
    planner plans on.

    Raises:
        ConfigError: an unknown model, a cost model chosen for a planner that ignores costs,
            or no learned model fitted for this arm and motion.
    """
    if cost is None:
        return "measured"
    require_choice("cost model", cost, COSTS)
    if planner is not None and planner not in COST_AWARE:
        raise ConfigError(
            f"--cost applies to the cost-aware planners ({', '.join(sorted(COST_AWARE))}); "
            f"{planner!r} ignores costs"
        )
    if cost == "learned":
        try:
            shipped_model(robot, model_key(robot, SkillParams(), motion))
        except PlanningError as exc:
            raise ConfigError(str(exc)) from None
    return cost


@functools.cache
def home_tool_pose(robot: str) -> Pose:
    """Where an arm's tool is at its home joints (where every episode starts)."""
    with Cell(robot) as cell:
        return SimManipulator(cell).tool_pose()


@functools.cache
def observation_tool_pose(robot: str, layout: CellLayout) -> Pose:
    """Where an arm's tool is once it has looked at the whole pick area from the observation
    pose (the last of the views tiling it), where a vision run plans a refilled batch."""
    with Cell(robot, layout=layout) as cell:
        backend = SimManipulator(cell)
        return look_views(layout, backend)[len(pick_tiles(layout, backend)) - 1]


def cost_model(config: RunConfig, blocks: Sequence[BlockPose], start: Pose | None = None):
    """The cost model `config.cost` names for a scene, the arm first leaving `start` (None:
    home): measured in the cost lab (`scene_costs`), or predicted by the learned model."""
    if config.cost == "measured":
        return scene_costs(config, blocks, start)
    key = model_key(config.robot, config.skills, config.motion)
    carrier = Carrier.of(config.structure, config.layout, config.skills, arm_base(config.robot))
    start = home_tool_pose(config.robot) if start is None else start
    return LearnedCost(shipped_model(config.robot, key), carrier, blocks, start)


#: the depth sensor's noise is its own stream of the episode's seed
DEPTH_STREAM = 0xDE97


def run_episode(config: RunConfig, seed: int, hooks: Hooks | None = None) -> EpisodeRecord:
    """Build the structure once in a fresh simulated cell, from a layout drawn from `seed`.

    Args:
        config: what to build and how.
        seed: seeds the block layout, the planners and the faults (each its own stream).
        hooks: optional callbacks (video, pictures, overlays).
    """
    hooks = hooks or Hooks()
    rng = np.random.default_rng(seed)
    cell = Cell(
        config.robot,
        gui=config.gui,
        layout=config.layout,
        motion=config.motion,
        depth=config.depth,
        depth_seed=[seed, DEPTH_STREAM],
    )
    with cell:
        model = cell.arm.model
        validate(
            config.structure, model.reach, config.layout.build_origin, model.hand(), config.skills
        )
        first = first_batch(config.structure, config.layout)
        set_up_cell(
            cell, config.structure, layout_blocks(config.structure, config.layout, rng, first)
        )
        if hooks.on_cell is not None:
            hooks.on_cell(cell)
        backend = _backend(cell, config, seed)
        truths: list[tuple[bool, int]] = []

        def judged(verdict) -> None:  # the scorer's verdict at the same moment
            ok = slot_ok(cell, config.structure, config.layout, config.tolerances, verdict.slot)
            truths.append((ok, cell.clock.timesteps - start))

        confirmed: list[bool | None] = []

        def claimed(recovery) -> None:  # the scorer's truth on the claim, then
            filled = SLOT_CLAIMS.get(recovery.trigger)
            judged = recovery.slot is not None and filled is not None
            args = (cell, config.structure, config.layout, config.tolerances)
            if recovery.trigger in COUNT_CLAIMS:
                confirmed.append(blocks_short(*args) is not None)
                return
            if not judged and recovery.where is None:
                confirmed.append(None)
                return
            trouble = judged and slot_trouble(*args, recovery.slot, filled) is not None
            # the point is looked at only where the slot's truth did not confirm the claim
            seen = (
                not trouble
                and recovery.where is not None
                and lies_at(*args, recovery.where) is not None
            )
            confirmed.append(trouble or seen)

        observers = Observers(
            on_perceived=hooks.on_perceived,
            on_placed=cell.remove_ghost,
            on_inspected=judged,
            on_noticed=claimed,
        )
        measured = config.planner in COST_AWARE or config.measure_all
        costs = (lambda blocks, start: cost_model(config, blocks, start)) if measured else None
        start = cell.clock.timesteps
        source = STATE_SOURCES[config.state](cell, config)
        feeder = CellFeeder(cell, config.structure, seed)
        done = assemble(config, backend, source, rng, costs, observers, feeder)
        timesteps = cell.clock.timesteps - start
        settle, unsettled = settle_blocks(cell, config.settle_s)
        checks = verify(cell, config.structure, config.layout, config.tolerances)
        # when the robot believes it is done, the check of the blocks at rest is the only
        # judge left (a block still moving is not judged where it happens to be)
        failure = (
            done.failure or unsettled or check_failure(checks, config.structure, config.tolerances)
        )
        if hooks.on_done is not None:
            hooks.on_done(cell)
        built = failure is None and success(checks, len(config.structure.slots))
        injected = getattr(backend, "injected", ())
        inspections = _inspections(done, truths)
        recoveries = tuple(
            replace(r, confirmed=c) for r, c in zip(done.recoveries, confirmed, strict=True)
        )
        faults, unexplained = fault_records(injected, recoveries, inspections, start, built)
        return EpisodeRecord(
            seed=seed,
            success=built,
            timesteps=timesteps,
            dt=cell.clock.dt,
            order=done.order,
            steps=done.steps,
            blocks=checks,
            failure=failure,
            settle_timesteps=settle,
            predicted_timesteps=done.predicted,
            cost_failures=tuple(f"{f.segment} {f.key}: {f.reason}" for f in done.cost_failures),
            inspections=inspections,
            recoveries=recoveries,
            faults=faults,
            unexplained=unexplained,
            extra_timesteps=done.extra_timesteps,
            batches=done.batches,
        )


def _backend(cell: Cell, config: RunConfig, seed: int) -> SimManipulator:
    if not config.faults or config.fault_rate <= 0:
        return SimManipulator(cell)
    # its own stream: the same seed lays out the same blocks with faults and without
    rng = np.random.default_rng([seed, 0xFA17])
    person = np.random.default_rng([seed, 0xFA17, 1])  # a person in the cell: their own stream
    specs = tuple(dict.fromkeys(slot.block for slot in config.structure.slots))
    return FaultyManipulator(
        cell,
        config.faults,
        config.fault_rate,
        rng,
        config.max_faults,
        person,
        specs,
        # a person moves, takes or drops onto the blocks standing in the build now
        standing=lambda: in_place(cell, config.structure, config.layout, config.tolerances),
    )


def _inspections(done: Assembly, truths) -> tuple[InspectionRecord, ...]:
    return tuple(
        InspectionRecord(v.slot, v.block, v.ok, truth, v.reason, at, v.hidden)
        for v, (truth, at) in zip(done.verdicts, truths, strict=True)
    )


#: the robot's claims about a slot the scorer can check (`sim.scorer.slot_trouble`), each
#: with whether it is about a placed block (True) or about an empty slot (False)
SLOT_CLAIMS = {
    "misplaced": True,
    "missing": True,
    "knocked": True,
    "covered": True,
    "unlike": True,
    "in slot": False,
    "slot taken": False,
}
#: the robot's claims that the cell holds too few blocks for the empty slots, which the
#: scorer can count (`sim.scorer.blocks_short`)
COUNT_CLAIMS = frozenset({"too few blocks", "cannot finish"})
#: faults that can leave their block within tolerance, so that nothing is wrong to notice
MAYBE_HARMLESS = frozenset({"slip", "nudge"})
#: a fault is noticed only by a symptom this many timesteps after it at most (a look again
#: after a drop rechecks every placed block within about 100)
NOTICE_WINDOW = 300


def explains(fault: Injected, recovery: Recovery, start: int) -> bool:
    """Whether `recovery` is the robot noticing `fault`: a symptom of its kind, within
    `NOTICE_WINDOW` after it, about the same slot, or one of the slots an added block came to
    rest on (a fault about a frame, or a block carried to no slot, is noticed by a symptom
    about no slot)."""
    at = fault.at_timestep - start
    return (
        recovery.trigger in SYMPTOMS[fault.kind]
        and at <= recovery.at_timestep <= at + NOTICE_WINDOW
        and recovery.slot in fault.concerns
    )


def fault_records(
    injected: Sequence[Injected],
    noticed: Sequence[Recovery],
    inspections: Sequence[InspectionRecord],
    start: int,
    built: bool,
) -> tuple[tuple[FaultRecord, ...], tuple[Recovery, ...]]:
    """Each injected fault with what the robot noticed of it, and the noticings no effective
    fault explains.

    A fault is noticed by the first noticing that `explains` it and no earlier fault has
    taken (none for a fault that had no effect). A slip or nudge is effective if the scorer's
    check at the next inspection failed. Its recovery time: from the fault until the robot and
    the scorer next agree its slot holds a block in tolerance.
    """
    taken: set[int] = set()
    records = []
    for fault in injected:
        at = fault.at_timestep - start
        effective = fault.effective
        if fault.kind in MAYBE_HARMLESS:
            after = next((i for i in inspections if i.at_timestep >= at), None)
            effective = after is None or not after.truth_ok
        # a fault that changed nothing has nothing to be noticed by: it takes no symptom
        match = (
            next(
                (i for i, r in enumerate(noticed) if i not in taken and explains(fault, r, start)),
                None,
            )
            if effective
            else None
        )
        if match is not None:
            taken.add(match)
        trigger = noticed[match].trigger if match is not None else None
        detected = match is not None
        settled = next(
            (
                i.at_timestep
                for i in inspections
                if fault.slot is not None
                and i.slot == fault.slot
                and i.at_timestep >= at
                and i.robot_ok
                and i.truth_ok
            ),
            None,
        )
        records.append(
            FaultRecord(
                fault.kind,
                at,
                fault.detail,
                effective,
                detected,
                trigger,
                built and detected,
                block=fault.block,
                slot=fault.slot,
                slots=fault.slots,
                noticed_after=noticed[match].at_timestep - at if detected else None,
                recovered_after=settled - at if detected and settled is not None else None,
            )
        )
    effective = [f for f, record in zip(injected, records, strict=True) if record.effective]
    explained = set()
    for fault in effective:
        explained |= consequences(fault, noticed, start)
    unexplained = tuple(r for i, r in enumerate(noticed) if i not in explained)
    return tuple(records), unexplained


def consequences(fault: Injected, noticed: Sequence[Recovery], start: int) -> set[int]:
    """The noticings `fault` explains: every symptom of its kind about its slot, or about
    none (the looks for loose blocks a block taken away leaves short), each within
    `NOTICE_WINDOW` of the fault or of the last one it explains (a block taken away leaves
    every search after it short)."""
    last, out = fault.at_timestep - start, set()
    for i, r in enumerate(noticed):
        if r.at_timestep < fault.at_timestep - start:
            continue
        if r.at_timestep > last + NOTICE_WINDOW:
            break
        if r.trigger in SYMPTOMS[fault.kind] and r.slot in (*fault.concerns, None):
            out.add(i)
            last = r.at_timestep
    return out
