"""`assemblyrl/Sequencing-v0` on a simulated scene: a structure, a robot, a layout, a cost source.

Cost sources:
    model: the learned manipulation cost (segments measured in PyBullet once per scene, cached
        on disk); an episode costs microseconds, so learners can afford thousands.
    simulation: every action is executed in PyBullet, in a fresh cell each episode; the reward
        is minus the control timesteps the pick-and-place really took.
"""

from __future__ import annotations

import numpy as np

from assemblyrl.backends.base import run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.envs.sequencing import SequencingEnv
from assemblyrl.episode import arm_base, layout_blocks, scene_costs, set_up_cell
from assemblyrl.errors import ConfigError, warn
from assemblyrl.executor import Carrier
from assemblyrl.feeding import feed_batches
from assemblyrl.pipeline import RunConfig, build_problem
from assemblyrl.planning.costs import FAILURE_PENALTY, MeasuredCost, SegmentFailure
from assemblyrl.planning.problem import SequencingProblem
from assemblyrl.sim.world import Cell
from assemblyrl.structures import Structure, resolve_structure

COST_SOURCES = ("model", "simulation")
#: a masked action costs more than any pick-and-place in the cell (~45-70 timesteps)
INVALID_PENALTY = 300.0


class LiveScene:
    """Problem factory for the `simulation` source: each episode executes in a fresh cell.

    The cost of an action is its pick-and-place carried out now, from wherever the arm is, so
    the problem it makes must only be stepped in order, as the environment does. A move that
    fails costs what it took plus `FAILURE_PENALTY`; it is warned about and kept in `failures`
    (segment "pick_place", key "location|block|slot").
    """

    def __init__(self, config: RunConfig, blocks) -> None:
        self.config = config
        self.blocks = {b.id: b for b in blocks}
        self.cell: Cell | None = None
        base = arm_base(config.robot)
        self.carrier = Carrier.of(config.structure, config.layout, config.skills, base)
        self._failures: list[SegmentFailure] = []

    @property
    def failures(self) -> tuple[SegmentFailure, ...]:
        """Every pick-and-place that failed, over all episodes so far."""
        return tuple(self._failures)

    def __call__(self, rng: np.random.Generator) -> SequencingProblem:
        self.close()
        self.cell = Cell(self.config.robot, layout=self.config.layout, motion=self.config.motion)
        set_up_cell(self.cell, self.config.structure, list(self.blocks.values()))
        return build_problem(self.config.structure, list(self.blocks.values()), self._execute)

    def _execute(self, location: str, block: str, slot: str) -> float:
        waypoints = self.carrier.waypoints(self.blocks[block], slot)
        # the next action is not chosen yet: the retreat leaves moving, as the cost lab's does
        # (its speed does not depend on where the arm goes next)
        done = run_waypoints(SimManipulator(self.cell), waypoints, waypoints[1])
        steps, failure = done.timesteps, done.failure
        if failure is None:
            return float(steps)
        record = SegmentFailure(
            "pick_place", f"{location}|{block}|{slot}", " ".join(failure.split())
        )
        self._failures.append(record)
        warn(
            f"pick_place {record.key} failed in simulation ({record.reason}); it is charged "
            f"{steps + FAILURE_PENALTY} timesteps as a penalty"
        )
        return float(steps + FAILURE_PENALTY)

    def close(self) -> None:
        if self.cell is not None:
            self.cell.close()
            self.cell = None


class SceneSequencingEnv(SequencingEnv):
    """`SequencingEnv` that also releases its simulator when closed."""

    def __init__(self, problem, resource, **kwargs) -> None:
        super().__init__(problem, **kwargs)
        self._resource = resource

    def close(self) -> None:
        self._resource.close()
        super().close()


def make_sequencing_env(
    structure: str | Structure = "tower",
    robot: str = "panda",
    seed: int = 0,
    cost_source: str = "model",
    max_steps: int | None = None,
    invalid_penalty: float = INVALID_PENALTY,
    render_mode: str | None = None,
) -> SequencingEnv:
    """The sequencing environment of episode `seed`'s layout (as `assemblyrl run` lays it out).

    Args:
        structure: a Structure, a built-in name (`tower`, `wall:3x4`, ...) or a file.
        robot: a registered robot.
        seed: the layout of the loose blocks.
        cost_source: `model` or `simulation` (see the module docstring).
        max_steps, invalid_penalty, render_mode: as `SequencingEnv`.
    """
    if cost_source not in COST_SOURCES:
        raise ConfigError(f"unknown cost source {cost_source!r}; choose one of: model, simulation")
    if isinstance(structure, str):
        structure = resolve_structure(structure)
    config = RunConfig(structure, robot=robot, state="truth")
    batches = feed_batches(structure, config.layout)
    if len(batches) > 1:
        raise ConfigError(
            f"the {len(structure.slots)} blocks of {structure.name} do not fit the pick area at "
            f"once (they come in {len(batches)} batches): the environment is one scene"
        )
    blocks = layout_blocks(structure, config.layout, np.random.default_rng(seed))
    kwargs = {
        "max_steps": max_steps,
        "invalid_penalty": invalid_penalty,
        "render_mode": render_mode,
    }
    if cost_source == "model":
        cost: MeasuredCost = scene_costs(config, blocks)
        return SceneSequencingEnv(build_problem(structure, blocks, cost), cost, **kwargs)
    live = LiveScene(config, blocks)
    return SceneSequencingEnv(live, live, **kwargs)
