"""`assemblyrl/Sequencing-v0` on a simulated scene: a structure, a robot, a layout, a cost source.

Every reset lays the loose blocks out anew from the environment's generator, as Gymnasium
expects of `reset(seed=...)`: `reset(seed=S)` gives the layout of `assemblyrl run --seed S`,
the same seed the same layout, a reset without a seed the next layout of the generator.

Cost sources:
    model: the learned manipulation cost (segments measured in PyBullet as each layout first
        uses them, cached on disk per layout); an episode on a layout measured costs
        microseconds, so learners can afford thousands (a learner that wants one scene resets
        with the same seed).
    simulation: every action is executed in PyBullet, in a fresh cell each episode; the reward
        is minus the control timesteps the pick-and-place really took.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding

from assemblyrl.backends.base import run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.envs.sequencing import SequencingEnv
from assemblyrl.episode import arm_base, first_batch, layout_blocks, scene_costs, set_up_cell
from assemblyrl.errors import ConfigError, warn
from assemblyrl.executor import Carrier
from assemblyrl.feeding import feed_batches
from assemblyrl.pipeline import RunConfig, build_problem
from assemblyrl.planning.costs import FAILURE_PENALTY, MeasuredCost, SegmentFailure
from assemblyrl.planning.problem import SequencingProblem
from assemblyrl.sim.world import Cell
from assemblyrl.structures import StructureSpec, resolve_structure
from assemblyrl.types import BlockPose
from assemblyrl.validation import require_seed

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

    def lay_out(self, blocks) -> None:
        """Where the next episode's loose blocks lie."""
        self.blocks = {b.id: b for b in blocks}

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


class SceneLayouts:
    """Sequencing-v0's problem factory: every reset lays the loose blocks out anew, drawn from
    the environment's generator, and costs that layout.

    `reset(seed=S)` seeds that generator, so it lays out the blocks of `assemblyrl run --seed
    S`; a reset without a seed draws the next layout from it. The `model` source measures a
    layout's segments as they are first used (cached on disk per layout) and keeps the current
    layout's model while the layout repeats; the `simulation` source executes in a fresh cell
    each episode (`LiveScene`).
    """

    def __init__(self, config: RunConfig, cost_source: str) -> None:
        self.config = config
        self.source = cost_source
        self.blocks: tuple[BlockPose, ...] = ()
        self._problem: SequencingProblem | None = None
        self._cost: MeasuredCost | None = None
        self._live: LiveScene | None = None

    def __call__(self, rng: np.random.Generator) -> SequencingProblem:
        structure, layout = self.config.structure, self.config.layout
        blocks = tuple(layout_blocks(structure, layout, rng, first_batch(structure, layout)))
        if self.source == "simulation":
            self.blocks = blocks
            if self._live is None:
                self._live = LiveScene(self.config, blocks)
            self._live.lay_out(blocks)
            return self._live(rng)
        if self._problem is None or blocks != self.blocks:
            self.close()
            self._cost = scene_costs(self.config, blocks)
            self._problem = build_problem(structure, list(blocks), self._cost)
            self.blocks = blocks
        return self._problem

    @property
    def failures(self) -> tuple[SegmentFailure, ...]:
        """The moves that failed in the current layout's cost lab (`model`) or in every
        episode so far (`simulation`)."""
        source = self._live if self.source == "simulation" else self._cost
        return () if source is None else source.failures

    def close(self) -> None:
        for resource in (self._cost, self._live):
            if resource is not None:
                resource.close()
        self._cost = None


class SceneSequencingEnv(SequencingEnv):
    """`SequencingEnv` over a scene's layouts (`SceneLayouts`); `reset(seed=S)` lays the blocks
    out as episode S of `assemblyrl run` does. `info["layout"]` (at reset) and `blocks` tell
    where they lie."""

    def __init__(self, scenes: SceneLayouts, seed: int | None = None, **kwargs) -> None:
        self.scenes = scenes
        # the spaces come from a first problem: the layout `seed` gives, as the first reset
        # without a seed lays it out again (the generator is seeded anew after)
        self._np_random, self._np_random_seed = seeding.np_random(seed)
        drawn = self._np_random_seed  # seed None: the entropy drawn, to lay out the same again
        super().__init__(scenes, **kwargs)
        self._np_random, self._np_random_seed = seeding.np_random(drawn)

    @property
    def blocks(self) -> tuple[BlockPose, ...]:
        """The loose blocks of the current layout, as they lay at reset."""
        return self.scenes.blocks

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        info["layout"] = {b.id: (b.pose.x, b.pose.y, b.pose.yaw) for b in self.blocks}
        return obs, info

    def close(self) -> None:
        self.scenes.close()
        super().close()


def make_sequencing_env(
    structure: StructureSpec = "tower",
    robot: str = "panda",
    seed: int | None = 0,
    cost_source: str = "model",
    max_steps: int | None = None,
    invalid_penalty: float = INVALID_PENALTY,
    render_mode: str | None = None,
) -> SequencingEnv:
    """The sequencing environment of a structure's scene; each reset lays the loose blocks out
    anew (`SceneLayouts`): `reset(seed=S)` as `assemblyrl run --seed S` does.

    Args:
        structure: a Structure, a built-in name (`tower`, `wall:3x4`, ...) or a file.
        robot: a registered robot.
        seed: seeds the environment's generator until a reset is given a seed: the first
            reset without one lays out the blocks of episode `seed` (None: a random layout).
        cost_source: `model` or `simulation` (see the module docstring).
        max_steps, invalid_penalty, render_mode: as `SequencingEnv`.
    """
    if cost_source not in COST_SOURCES:
        raise ConfigError(f"unknown cost source {cost_source!r}; choose one of: model, simulation")
    structure = resolve_structure(structure)
    config = RunConfig(structure, robot=robot, state="truth")
    batches = feed_batches(structure, config.layout)
    if len(batches) > 1:
        raise ConfigError(
            f"the {len(structure.slots)} blocks of {structure.name} do not fit the pick area at "
            f"once (they come in {len(batches)} batches): the environment is one scene"
        )
    if seed is not None:
        require_seed("seed", seed)
    return SceneSequencingEnv(
        SceneLayouts(config, cost_source),
        seed,
        max_steps=max_steps,
        invalid_penalty=invalid_penalty,
        render_mode=render_mode,
    )
