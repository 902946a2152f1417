"""The sequencing problem of a scene and the configured planner's plan for it.

What the pipeline plans with: the loose blocks as the robot sees them, the slots still empty,
and a cost (the learned model measured in the cost lab, or a geometric prior).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from assemblyrl.planning.costs import GeometricCost
from assemblyrl.planning.problem import CostFn, Plan, SequencingProblem
from assemblyrl.planning.registry import make_planner, planner_settings
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockPose, Pose

if TYPE_CHECKING:
    from assemblyrl.pipeline import RunConfig

#: planners whose plans depend on the cost get the measured model; the others a geometric prior
COST_AWARE = frozenset({"optimal", "certified", "qlearning", "greedy", "policy"})

#: the learned cost model of a scene's loose blocks, measured with the arm starting at a tool
#: pose (None: at home, where an episode starts): what `assemble` is given to plan with
CostSource = Callable[[Sequence[BlockPose], Pose | None], CostFn]


def build_problem(
    structure: Structure,
    blocks: Sequence[BlockPose],
    cost,
    remaining: Sequence[str] | None = None,
) -> SequencingProblem:
    """The sequencing problem of a scene: blocks fit the slots of their own size and mass.

    Args:
        remaining: the slots still to fill (None: all); slots already filled are no one's
            predecessors any more.
    """
    left = set(structure.ids if remaining is None else remaining)
    order = [s for s in structure.bottom_up_order() if s in left]
    return SequencingProblem.build(
        order,
        {s: [p for p in structure.predecessors(s) if p in left] for s in order},
        [b.id for b in blocks],
        [
            (b.id, s.id)
            for b in blocks
            for s in structure.slots
            if s.id in left and b.spec == s.block
        ],
        cost,
    )


def plan_scene(
    config: RunConfig,
    blocks: Sequence[BlockPose],
    rng: np.random.Generator,
    tool: Pose | None = None,
    costs: CostSource | None = None,
    remaining: Sequence[str] | None = None,
    moved: bool = False,
) -> tuple[Plan, SequencingProblem]:
    """The configured planner's plan for a scene, and the problem it was made on.

    Cost-aware planners (and every planner with `measure_all`, and any plan made without
    `tool`) plan on `costs`, the learned model, measured from `tool` where the arm has `moved`
    from home (a vision run plans at the observation pose) and from home otherwise; the
    others, and any plan made without `costs`, on the geometric prior from `tool` (the tool
    pose now).
    """
    wanted = config.planner in COST_AWARE or config.measure_all or tool is None
    measured = costs is not None and wanted
    if measured:
        cost = costs(blocks, tool if moved else None)
    else:
        if tool is None:
            raise ValueError("a plan without the learned cost model needs the tool pose")
        slots = {s.id: config.layout.slot_pose(s).position for s in config.structure.slots}
        cost = GeometricCost(tool.position, {b.id: b.pose.position for b in blocks}, slots)
    problem = build_problem(config.structure, blocks, cost, remaining)
    try:
        # the problem lists slots bottom-up, which is the `fixed` planner's order
        settings = planner_settings(config.planner, config.time_limit, config.policy)
        planner = make_planner(config.planner, **settings)
        return planner.plan(problem, rng), problem
    finally:
        close = getattr(cost, "close", None)
        if close is not None:
            close()
