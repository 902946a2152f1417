"""Perceive -> plan -> execute -> verify: the only place the stages are wired together."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.errors import ConfigError
from assemblyrl.metrics import EpisodeRecord, StepRecord
from assemblyrl.perception import STATE_SOURCES, Perception, VisionConfig
from assemblyrl.planning.costs import TravelCost
from assemblyrl.planning.heuristics import FixedPlanner
from assemblyrl.planning.problem import Plan, SequencingProblem
from assemblyrl.sim.world import Cell, CellLayout, sample_layout
from assemblyrl.skills import Action, SkillParams, Waypoint, pick_place
from assemblyrl.structures.spec import Structure, validate
from assemblyrl.tasks import BlockCheck, Tolerances, check_block, success
from assemblyrl.types import BlockPose, BlockSpec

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
    gui: bool = False
    settle_s: float = SETTLE_SECONDS
    vision: VisionConfig | None = None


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


PLANNERS = {"fixed": FixedPlanner}


def make_plan(
    config: RunConfig, cell: Cell, blocks: Sequence[BlockPose], rng: np.random.Generator
) -> Plan:
    """The configured planner's plan for the estimated scene."""
    if config.planner not in PLANNERS:
        known = ", ".join(sorted(PLANNERS))
        raise ConfigError(f"unknown planner {config.planner!r}; choose one of: {known}")
    home, _ = cell.controller.tool_pose()
    slots = {s.id: config.layout.slot_pose(s) for s in config.structure.slots}
    cost = TravelCost(tuple(home), {b.id: b.pose for b in blocks}, slots, cell.clock.dt)
    problem = build_problem(config.structure, blocks, cost)
    return PLANNERS[config.planner]().plan(problem, rng)


def travel_height(structure: Structure, layout: CellLayout, margin: float = 0.03) -> float:
    """Lowest tool height for moves across the cell: above the finished structure."""
    top = max(slot.position[2] + slot.block.size[2] / 2 for slot in structure.slots)
    return layout.build_origin[2] + top + margin


def execute_step(backend: Manipulator, waypoints: Sequence[Waypoint]) -> tuple[int, str | None]:
    """Run one pick-and-place; returns its timesteps and the first failure, if any."""
    steps = 0
    for waypoint in waypoints:
        if waypoint.action is Action.MOVE:
            result = backend.move_to(waypoint.pose, waypoint.speed, waypoint.label)
        else:
            result = backend.grip(waypoint.width, waypoint.label, waypoint.min_hold)
        steps += result.timesteps
        if not result.ok:
            return steps, result.failure
    return steps, None


def verify(cell: Cell, config: RunConfig) -> tuple[BlockCheck, ...]:
    """Check every slot against the block nearest to it, each block counted once.

    Blocks of one size are interchangeable, so a slot is judged by whichever block of its size
    ended up closest (pairs taken in order of distance), not by the id a plan gave it: the
    vision source's ids name detections, not simulator bodies.
    """
    states = {b: cell.block_state(b) for b in cell.blocks}
    targets = {s.id: config.layout.slot_pose(s) for s in config.structure.slots}
    pairs = sorted(
        (math.dist(states[b][0].position, targets[s.id].position), s.id, b)
        for s in config.structure.slots
        for b in states
        if cell.blocks[b] == s.block
    )
    checks, used_slots, used_blocks = {}, set(), set()
    for _, slot_id, block_id in pairs:
        if slot_id in used_slots or block_id in used_blocks:
            continue
        used_slots.add(slot_id)
        used_blocks.add(block_id)
        actual, tilt = states[block_id]
        slot = config.structure.slot(slot_id)
        checks[slot_id] = check_block(
            slot_id, block_id, actual, tilt, targets[slot_id], slot.block, config.tolerances
        )
    return tuple(checks[s] for s in config.structure.ids if s in checks)


def _set_up(cell: Cell, structure: Structure, layout: CellLayout, rng: np.random.Generator):
    specs = block_ids(structure)
    poses = sample_layout([spec for _, spec in specs], layout, rng)
    for (block_id, spec), pose in zip(specs, poses, strict=True):
        cell.add_block(block_id, spec, pose)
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
    travel_z = travel_height(config.structure, config.layout)
    steps: list[StepRecord] = []
    for block_id, slot_id in plan:
        block = blocks[block_id]
        slot = config.structure.slot(slot_id)
        target = config.layout.slot_pose(slot)
        waypoints = pick_place(
            block_id, block.pose, slot_id, target, block.spec, travel_z, config.skills
        )
        taken, failure = execute_step(backend, waypoints)
        steps.append(StepRecord(block_id, slot_id, taken, failure))
        if failure is not None:
            return steps, failure
        cell.remove_ghost(slot_id)
    return steps, None


def run_episode(config: RunConfig, seed: int, hooks: Hooks | None = None) -> EpisodeRecord:
    """Build the structure once in a fresh simulated cell, from a layout drawn from `seed`.

    Args:
        config: what to build and how.
        seed: seeds the block layout and every random choice of the episode.
        hooks: optional callbacks (video, pictures, overlays).
    """
    hooks = hooks or Hooks()
    rng = np.random.default_rng(seed)
    with Cell(config.robot, gui=config.gui, layout=config.layout) as cell:
        validate(config.structure, cell.arm.model.reach, config.layout.build_origin)
        _set_up(cell, config.structure, config.layout, rng)
        if hooks.on_cell is not None:
            hooks.on_cell(cell)
        backend = SimManipulator(cell)
        start = cell.clock.timesteps
        perception = _perceive(config, cell, backend)
        if hooks.on_perceived is not None:
            hooks.on_perceived(perception)
        plan, steps, failure = (), [], perception.failure
        if failure is None:
            blocks = {b.id: b for b in perception.blocks}
            plan = make_plan(config, cell, list(blocks.values()), rng).steps
            steps, failure = _execute(config, cell, backend, plan, blocks)
        timesteps = cell.clock.timesteps - start
        settle = backend.wait(config.settle_s, "settle before checking").timesteps
        checks = verify(cell, config)
        if hooks.on_done is not None:
            hooks.on_done(cell)
        return EpisodeRecord(
            seed=seed,
            success=failure is None and success(checks, len(config.structure.slots)),
            timesteps=timesteps,
            dt=cell.clock.dt,
            order=tuple(plan),
            steps=tuple(steps),
            blocks=checks,
            failure=failure,
            settle_timesteps=settle,
        )
