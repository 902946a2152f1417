"""Success predicates, checked block by block, and the episode's reward.

A block is placed when its centre is within a distance of its slot's centre, its yaw within an
angle of the slot's yaw modulo the block's symmetry, and it still stands (its z axis within an
angle of world z). An episode succeeds only if every slot's block passes; no aggregate norm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from assemblyrl.types import BlockSpec, Pose, wrap_angle


@dataclass(frozen=True)
class Tolerances:
    """Per-block success tolerances (metres and degrees)."""

    position: float = 0.01
    yaw_deg: float = 10.0
    tilt_deg: float = 10.0


@dataclass(frozen=True)
class BlockCheck:
    """How one block ended up against its slot."""

    slot: str
    block: str
    position_error_m: float
    yaw_error_deg: float
    tilt_deg: float
    standing: bool
    ok: bool


def check_block(
    slot_id: str,
    block_id: str,
    actual: Pose,
    tilt: float,
    target: Pose,
    spec: BlockSpec,
    tolerances: Tolerances,
) -> BlockCheck:
    """Compare a block's pose (and tilt, rad) with its slot's target pose."""
    error = math.dist(actual.position, target.position)
    yaw_error = abs(math.degrees(wrap_angle(actual.yaw - target.yaw, spec.yaw_symmetry)))
    tilt_deg = math.degrees(tilt)
    standing = tilt_deg <= tolerances.tilt_deg
    ok = standing and error <= tolerances.position and yaw_error <= tolerances.yaw_deg
    return BlockCheck(slot_id, block_id, error, yaw_error, tilt_deg, standing, ok)


def success(checks: Sequence[BlockCheck], n_slots: int) -> bool:
    """True if every one of the structure's `n_slots` slots holds a block that passes."""
    return len({c.slot for c in checks if c.ok}) == n_slots and all(c.ok for c in checks)


def reward(timesteps: int) -> float:
    """-1 per control timestep, as the paper's low-level environments count it."""
    return -float(timesteps)
