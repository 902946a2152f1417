"""Perceive -> plan -> execute -> verify: the only place the stages are wired together."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from assemblyrl.backends.base import Manipulator, first_move, run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.errors import ConfigError
from assemblyrl.metrics import EpisodeRecord, StepRecord
from assemblyrl.outputs import cache_dir
from assemblyrl.perception import STATE_SOURCES, Perception, VisionConfig
from assemblyrl.planning.costs import GeometricCost, MeasuredCost, SegmentFailure
from assemblyrl.planning.problem import Plan, SequencingProblem
from assemblyrl.planning.registry import make_planner
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.lab import MoveLab, scene_key
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.world import Cell, CellLayout, sample_layout
from assemblyrl.skills import SkillParams, grasp_variant, pick_height, pick_place
from assemblyrl.structures.geometry import top_z
from assemblyrl.structures.spec import Structure, validate
from assemblyrl.tasks import BlockCheck, Tolerances, check_block, greedy_match, success
from assemblyrl.types import BlockPose, BlockSpec, Vec3

SETTLE_SECONDS = 1.0


@dataclass(frozen=True)
class RunConfig:
    """What one `assemblyrl run` does (every field has the CLI's default)."""

    structure: Structure
    robot: str = "panda"
    state: str = "truth"
    planner: str = "fixed"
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


@dataclass(frozen=True)
class Hooks:
    """Optional callbacks into an episode (video, pictures, overlays); none changes it."""

    on_cell: Callable[[Cell], None] | None = None  # before the arm moves
    on_perceived: Callable[[Perception], None] | None = None  # after the state estimate
    on_done: Callable[[Cell], None] | None = None  # after the check


def block_ids(structure: Structure) -> list[tuple[str, BlockSpec]]:
    """One loose block per slot, named B1..Bn in slot order, of that slot's size."""
    return [(f"B{i + 1}", slot.block) for i, slot in enumerate(structure.slots)]


def build_problem(structure: Structure, blocks: Sequence[BlockPose], cost) -> SequencingProblem:
    """The sequencing problem of a scene: blocks fit the slots of their own size and mass."""
    order = structure.bottom_up_order()
    return SequencingProblem.build(
        order,
        {slot_id: structure.predecessors(slot_id) for slot_id in order},
        [b.id for b in blocks],
        [(b.id, s.id) for b in blocks for s in structure.slots if b.spec == s.block],
        cost,
    )


#: planners whose plans depend on the cost get the measured model; the others a geometric prior
COST_AWARE = frozenset({"optimal", "qlearning", "greedy"})


def scene_costs(config: RunConfig, blocks: Sequence[BlockPose]) -> MeasuredCost:
    """The learned manipulation cost of a scene: segments measured in simulation, cached.

    The lab that measures them builds the scene as the robot believes it to be (the estimated
    block poses), so the model is what the robot can learn, not what only the simulator knows.
    """
    slots = config.structure.slots
    key = scene_key(config.robot, config.layout, slots, blocks, config.skills, config.motion)
    travel_z = travel_heights(config.structure, config.layout, config.skills)

    def lab() -> MoveLab:
        return MoveLab(
            config.robot, config.layout, slots, blocks, travel_z, config.skills, config.motion
        )

    by_id = {b.id: b for b in blocks}

    def grasp(block: str, slot: str) -> int:
        b, target = by_id[block], config.layout.slot_pose(config.structure.slot(slot))
        symmetry, yaws = b.spec.yaw_symmetry, config.skills.yaw_range
        return grasp_variant(b.pose, target, symmetry, yaws, arm_base(config.robot))

    return MeasuredCost.cached(cache_dir() / f"costs-{config.robot}-{key}.json", lab, grasp)


def plan_scene(
    config: RunConfig,
    blocks: Sequence[BlockPose],
    rng: np.random.Generator,
    home: Vec3 | None = None,
) -> tuple[Plan, SequencingProblem]:
    """The configured planner's plan for a scene, and the problem it was made on.

    `home` (the tool position at the start) is needed only by the geometric prior.
    """
    if config.planner in COST_AWARE or config.measure_all or home is None:
        cost = scene_costs(config, blocks)
    else:
        slots = {s.id: config.layout.slot_pose(s).position for s in config.structure.slots}
        cost = GeometricCost(home, {b.id: b.pose.position for b in blocks}, slots)
    problem = build_problem(config.structure, blocks, cost)
    try:
        # the problem lists slots bottom-up, which is the `fixed` planner's order
        planner = make_planner(config.planner)
        return planner.plan(problem, rng), problem
    finally:
        if isinstance(cost, MeasuredCost):
            cost.close()


def arm_base(robot: str) -> tuple[float, ...]:
    """Where a registered arm's base stands (yaws are chosen relative to it)."""
    return ARMS[robot].model().base_position


def travel_heights(
    structure: Structure, layout: CellLayout, skills: SkillParams
) -> dict[str, float]:
    """For each slot, the tool height its travel ends at before coming down to it.

    The block carried there clears, by the approach height, every block that can already
    stand when it comes: any slot but those that rest on it (directly or not) or are declared
    after it. Whatever order a plan takes, nothing standing is higher.
    """
    heights = {}
    for slot in structure.slots:
        later = structure.successors(slot.id)
        standing = [s for s in structure.slots if s.id != slot.id and s.id not in later]
        top = max((top_z(s) for s in standing), default=0.0)
        hang = skills.grasp_above_center + slot.block.size[2] / 2
        heights[slot.id] = layout.build_origin[2] + top + hang + skills.approach_height
    return heights


#: the blocks are at rest for the check when none moves faster than this (m/s, rad/s) ...
REST_SPEED, REST_TURN = 0.002, 0.02
REST_STEPS = 3  # ... for this many control steps in a row


def settle_blocks(cell: Cell, most_seconds: float) -> int:
    """Wait until the blocks are measured at rest (or `most_seconds` pass) before the check;
    returns the control steps waited. The scorer's wait: the assembly is over by then."""
    cell.controller.stop()
    steps, still = 0, 0
    limit = math.ceil(most_seconds / cell.clock.dt - 1e-9)
    while steps < limit and still < REST_STEPS:
        cell.clock.tick()
        steps += 1
        still = still + 1 if cell.blocks_at_rest(REST_SPEED, REST_TURN) else 0
    return steps


def verify(cell: Cell, config: RunConfig) -> tuple[BlockCheck, ...]:
    """Check every slot against the block nearest to it, each block counted once.

    Blocks of one size are interchangeable, so a slot is judged by whichever block of its size
    ended up closest (pairs taken in order of distance), not by the id a plan gave it: the
    vision source's ids name detections, not simulator bodies.
    """
    states = {b: cell.block_state(b) for b in cell.blocks}
    slots, blocks = config.structure.slots, list(states)
    targets = [config.layout.slot_pose(s) for s in slots]
    distance = np.array(
        [
            [
                math.dist(states[b][0].position, target.position)
                if cell.blocks[b] == slot.block
                else math.inf
                for b in blocks
            ]
            for slot, target in zip(slots, targets, strict=True)
        ]
    )
    checks = {}
    for slot, target, index in zip(slots, targets, greedy_match(distance), strict=True):
        if index >= 0:
            actual, tilt = states[blocks[index]]
            checks[slot.id] = check_block(
                slot.id, blocks[index], actual, tilt, target, slot.block, config.tolerances
            )
    return tuple(checks[s] for s in config.structure.ids if s in checks)


def check_failure(
    checks: Sequence[BlockCheck], structure: Structure, tolerances: Tolerances
) -> str | None:
    """Why the blocks fail the check, slot by slot (the first in full), or None if they pass.

    Args:
        checks: `verify`'s checks.
        structure: the structure they were checked against (a slot without a check had no
            block of its size left for it).
        tolerances: the tolerances the checks used.
    """
    by_slot = {c.slot: c for c in checks}
    failed = [s for s in structure.ids if s not in by_slot or not by_slot[s].ok]
    if not failed:
        return None
    first = failed[0]
    if first in by_slot:
        reason = _slot_failure(by_slot[first], tolerances)
    else:
        reason = f"slot {first}: no block of its size near it"
    if len(failed) > 1:
        more = len(failed) - 1
        reason += f"; {more} more slot{'s' * (more > 1)} failed the check: {', '.join(failed[1:])}"
    return reason


def _slot_failure(check: BlockCheck, tolerances: Tolerances) -> str:
    problems = []
    if check.position_error_m > tolerances.position:
        problems.append(
            f"ended {_mm(check.position_error_m)} from its slot "
            f"(tolerance {_mm(tolerances.position)})"
        )
    if check.yaw_error_deg > tolerances.yaw_deg:
        problems.append(
            f"turned {check.yaw_error_deg:.1f}° from the slot's yaw "
            f"(tolerance {tolerances.yaw_deg:.1f}°)"
        )
    if not check.standing:
        problems.append(
            f"not standing (tilt {check.tilt_deg:.0f}°, tolerance {tolerances.tilt_deg:.1f}°)"
        )
    if not problems:  # a measurement that compares with nothing (nan) still fails
        problems.append(
            f"failed the check ({_mm(check.position_error_m)} from its slot, "
            f"{check.yaw_error_deg:.1f}° yaw error, tilt {check.tilt_deg:.0f}°)"
        )
    return f"slot {check.slot}: block {check.block} " + ", ".join(problems)


def _mm(metres: float) -> str:
    # one decimal, more where that would print a small tolerance or error as 0.0
    return f"{metres * 1000:.{1 if abs(metres) >= 1e-4 else 3}f} mm"


def layout_blocks(
    structure: Structure, layout: CellLayout, rng: np.random.Generator
) -> list[BlockPose]:
    """The loose blocks of an episode: one per slot, at random poses drawn from `rng`."""
    specs = block_ids(structure)
    poses = sample_layout([spec for _, spec in specs], layout, rng)
    return [BlockPose(b, pose, spec) for (b, spec), pose in zip(specs, poses, strict=True)]


def check_layouts(structure: Structure, layout: CellLayout, seeds: Sequence[int]) -> None:
    """Refuse, before any episode, seeds whose loose blocks cannot be laid out.

    Each episode draws its layout first from a generator seeded with its seed, so drawing it
    here (microseconds to milliseconds) tells exactly whether that episode could start.

    Raises:
        ConfigError: naming the first seed whose blocks do not fit.
    """
    for seed in seeds:
        try:
            layout_blocks(structure, layout, np.random.default_rng(seed))
        except ConfigError as exc:
            raise ConfigError(f"seed {seed}: {exc}") from None


def set_up_cell(cell: Cell, structure: Structure, blocks: Sequence[BlockPose]) -> None:
    """Put the loose blocks and the slots' ghosts into a fresh cell."""
    for block in blocks:
        cell.add_block(block.id, block.spec, block.pose)
    for slot in structure.slots:
        cell.add_ghost(slot)


def _perceive(config: RunConfig, cell: Cell, backend: Manipulator) -> Perception:
    perception = STATE_SOURCES[config.state](
        cell, backend, [s.block for s in config.structure.slots], config.vision
    )
    needed, found = len(config.structure.slots), len(perception.blocks)
    if perception.failure is None and found < needed:
        reasons = ""
        if perception.detections is not None and perception.detections.rejected:
            reasons = "; rejected: " + "; ".join(r.reason for r in perception.detections.rejected)
        failure = f"{config.state} found {found} blocks, the structure needs {needed}{reasons}"
        return replace(perception, failure=failure)
    return perception


def _execute(config: RunConfig, cell: Cell, backend: Manipulator, plan, blocks):
    """Carry out the plan's pick-and-places; each blends into the next one's first move."""
    travel_z = travel_heights(config.structure, config.layout, config.skills)
    pick_z = pick_height([slot.block for slot in config.structure.slots], config.skills)

    def waypoints(block_id: str, slot_id: str):
        block, slot = blocks[block_id], config.structure.slot(slot_id)
        target = config.layout.slot_pose(slot)
        return pick_place(
            block_id,
            block.pose,
            slot_id,
            target,
            block.spec,
            travel_z[slot_id],
            config.skills,
            arm_base(config.robot),
            pick_z,
        )

    carries = [waypoints(block_id, slot_id) for block_id, slot_id in plan]
    steps: list[StepRecord] = []
    for i, (block_id, slot_id) in enumerate(plan):
        following = first_move(carries[i + 1]) if i + 1 < len(carries) else None
        taken, failure = run_waypoints(backend, carries[i], following)
        steps.append(StepRecord(block_id, slot_id, taken, failure))
        if failure is not None:
            return steps, failure
        cell.remove_ghost(slot_id)
    return steps, None


@dataclass(frozen=True)
class _Carried:
    """What planning and executing one perceived scene did."""

    plan: tuple[tuple[str, str], ...] = ()
    steps: tuple[StepRecord, ...] = ()
    failure: str | None = None
    predicted: float | None = None
    cost_failures: tuple[SegmentFailure, ...] = ()


def _plan_and_execute(config, cell: Cell, backend: Manipulator, perception, rng) -> _Carried:
    if perception.failure is not None:
        return _Carried(failure=perception.failure)
    blocks = {b.id: b for b in perception.blocks}
    home = tuple(cell.controller.tool_pose()[0])
    planned, problem = plan_scene(config, list(blocks.values()), rng, home)
    measured = config.planner in COST_AWARE or config.measure_all
    steps, failure = _execute(config, cell, backend, planned.steps, blocks)
    return _Carried(
        tuple(planned.steps),
        tuple(steps),
        failure,
        round(planned.cost, 3) if measured else None,
        getattr(problem.cost, "failures", ()),
    )


def run_episode(config: RunConfig, seed: int, hooks: Hooks | None = None) -> EpisodeRecord:
    """Build the structure once in a fresh simulated cell, from a layout drawn from `seed`.

    Args:
        config: what to build and how.
        seed: seeds the block layout and every random choice of the episode.
        hooks: optional callbacks (video, pictures, overlays).
    """
    hooks = hooks or Hooks()
    rng = np.random.default_rng(seed)
    with Cell(config.robot, gui=config.gui, layout=config.layout, motion=config.motion) as cell:
        model = cell.arm.model
        validate(
            config.structure, model.reach, config.layout.build_origin, model.hand(), config.skills
        )
        set_up_cell(cell, config.structure, layout_blocks(config.structure, config.layout, rng))
        if hooks.on_cell is not None:
            hooks.on_cell(cell)
        backend = SimManipulator(cell)
        start = cell.clock.timesteps
        perception = _perceive(config, cell, backend)
        if hooks.on_perceived is not None:
            hooks.on_perceived(perception)
        done = _plan_and_execute(config, cell, backend, perception, rng)
        timesteps = cell.clock.timesteps - start
        settle = settle_blocks(cell, config.settle_s)
        checks = verify(cell, config)
        # when every action reported success, the check of the blocks is the only judge left
        failure = done.failure or check_failure(checks, config.structure, config.tolerances)
        if hooks.on_done is not None:
            hooks.on_done(cell)
        return EpisodeRecord(
            seed=seed,
            success=failure is None and success(checks, len(config.structure.slots)),
            timesteps=timesteps,
            dt=cell.clock.dt,
            order=done.plan,
            steps=done.steps,
            blocks=checks,
            failure=failure,
            settle_timesteps=settle,
            predicted_timesteps=done.predicted,
            cost_failures=tuple(f"{f.segment} {f.key}: {f.reason}" for f in done.cost_failures),
        )
