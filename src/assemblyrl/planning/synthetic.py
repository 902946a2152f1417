"""Random synthetic scenes for tests and benchmarks that need no simulator."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from assemblyrl.planning.costs import GeometricCost
from assemblyrl.planning.problem import SequencingProblem
from assemblyrl.structures import get_builtin
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockPose, Pose, Vec3
from assemblyrl.workcell import CellLayout


def scatter_blocks(
    block_ids: Sequence[str],
    rng: np.random.Generator | int,
    low: tuple[float, float] = (0.25, -0.35),
    high: tuple[float, float] = (0.55, -0.10),
    z: float = 0.0075,
) -> dict[str, Vec3]:
    """Uniformly random pick positions in an xy rectangle (table height `z`).

    Args:
        block_ids: the blocks to place.
        rng: a Generator, or a seed.
        low: lower xy corner, metres.
        high: upper xy corner, metres.
        z: height of the block centres, metres.

    Returns:
        Block id -> position.
    """
    gen = np.random.default_rng(rng)
    xy = gen.uniform(low, high, size=(len(block_ids), 2))
    return {b: (float(x), float(y), z) for b, (x, y) in zip(block_ids, xy, strict=True)}


#: The Panda's tool position at its home joint angles in the default cell (what the pipeline
#: reads from the arm before its first plan), metres.
PANDA_HOME_TOOL: Vec3 = (0.0384, 0.0, 0.1974)


def scene_problem(structure: str | Structure, rng: np.random.Generator | int) -> SequencingProblem:
    """A structure (or a built-in's name) as the pipeline poses it, its blocks (B1..Bn, one per
    slot, as an episode names them) scattered by `rng` over the default cell's pick area, on the
    geometric cost from the Panda's home tool position: a planning problem with no simulator.
    """
    from assemblyrl.planning.scene import build_problem  # it imports the registry, this module

    built = get_builtin(structure) if isinstance(structure, str) else structure
    layout = CellLayout()
    places = {s.id: layout.slot_pose(s).position for s in built.slots}
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    specs = [(f"B{i + 1}", slot.block) for i, slot in enumerate(built.slots)]
    picks = scatter_blocks(
        [b for b, _ in specs],
        rng,
        low=(cx - sx / 2, cy - sy / 2),
        high=(cx + sx / 2, cy + sy / 2),
        z=built.slots[0].block.size[2] / 2,
    )
    blocks = [BlockPose(b, Pose(*picks[b], 0.0), spec) for b, spec in specs]
    return build_problem(built, blocks, GeometricCost(PANDA_HOME_TOOL, picks, places))
