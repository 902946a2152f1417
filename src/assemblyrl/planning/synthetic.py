"""A synthetic geometric pick-and-place cost, for tests, benchmarks and runs without a simulator.

The arm moves in straight lines at a constant speed, from its location to the block and from
the block to the slot, plus a fixed overhead for grasping, lifting and releasing. Durations are
rounded up to whole control timesteps, as a simulator counts them, so ties between plans occur.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from assemblyrl.planning.problem import HOME
from assemblyrl.types import Vec3

#: Control timestep of the simulation (25 Hz).
CONTROL_DT = 1.0 / 25.0


@dataclass(frozen=True, eq=False)
class GeometricCost:
    """Pick-and-place duration in control timesteps from straight-line travel.

    Attributes:
        home: gripper position before the first pick, metres.
        picks: block id -> pick position, metres.
        places: slot id -> place position, metres.
        speed: gripper speed, metres per second.
        overhead: grasp, lift and release time per pick-and-place, seconds.
        dt: control timestep, seconds.
    """

    home: Vec3
    picks: Mapping[str, Vec3]
    places: Mapping[str, Vec3]
    speed: float = 0.25
    overhead: float = 1.0
    dt: float = CONTROL_DT

    def __call__(self, location: str, block: str, slot: str) -> float:
        start = self.home if location == HOME else self.places[location]
        pick, place = self.picks[block], self.places[slot]
        seconds = (math.dist(start, pick) + math.dist(pick, place)) / self.speed + self.overhead
        return float(math.ceil(seconds / self.dt - 1e-9))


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
