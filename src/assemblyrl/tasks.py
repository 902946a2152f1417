"""Success predicates, checked block by block, and the episode's reward.

A block is placed when its centre is within a distance of its slot's centre, its yaw within an
angle of the slot's yaw modulo the block's symmetry, and it still stands (its z axis within an
angle of the vertical, either way up: a box upside down stands as well). An episode succeeds
only if every slot's block passes; no aggregate norm. `goal_success` is the same test on goal
vectors, vectorised, for the low-level environments' hindsight replay.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from assemblyrl.types import BlockSpec, Pose, wrap_angle


@dataclass(frozen=True)
class Tolerances:
    """Per-block success tolerances (metres and degrees).

    A block is placed within 5 mm and 5 degrees of its slot's yaw (a fifth of a 25 mm block's
    width; the median placement is off by under 1 mm), tilted at most 10 degrees; a user may
    loosen them (`--tolerance-mm`, `--tolerance-deg`), and every report says which were used.
    """

    position: float = 0.005
    yaw_deg: float = 5.0
    tilt_deg: float = 10.0


#: the tolerances of `run` (and the real arm's run) unless loosened, in the units of their options
DEFAULT_TOLERANCE_MM = Tolerances().position * 1000
DEFAULT_TOLERANCE_DEG = Tolerances().yaw_deg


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


def greedy_match(distance: np.ndarray) -> np.ndarray:
    """Pair slots with blocks nearest first, each block and slot used once.

    The pair closest of all is taken, then the closest of the rest, and so on: how the scorer
    judges a slot by the block that ended up nearest to it. Vectorised over leading axes, so
    hindsight replay can judge thousands of relabelled goals at once.

    Args:
        distance: (..., slots, blocks) distances; inf where a block cannot fill a slot.

    Returns:
        (..., slots) the index of each slot's block, -1 where none was left for it.
    """
    d = np.array(distance, dtype=float)
    *batch, n_slots, n_blocks = d.shape
    flat = d.reshape(-1, n_slots, n_blocks)
    rows = np.arange(flat.shape[0])
    match = np.full((flat.shape[0], n_slots), -1)
    for _ in range(min(n_slots, n_blocks)):
        slot, block = np.divmod(flat.reshape(len(rows), -1).argmin(axis=1), n_blocks)
        found = np.isfinite(flat[rows, slot, block])
        match[rows[found], slot[found]] = block[found]
        flat[rows, slot, :] = np.inf
        flat[rows, :, block] = np.inf
    return match.reshape(*batch, n_slots)


#: a block's goal: centre x, y, z (m), cos and sin of its yaw times 2 pi / its yaw symmetry
#: (so turns that look the same encode the same), and cos(tilt) (1 when standing upright)
GOAL_FIELDS = 6


def block_goal(pose: Pose, tilt: float, spec: BlockSpec) -> np.ndarray:
    """One block's pose as a goal vector (see `GOAL_FIELDS`)."""
    turn = pose.yaw * 2 * math.pi / spec.yaw_symmetry
    return np.array([pose.x, pose.y, pose.z, math.cos(turn), math.sin(turn), math.cos(tilt)])


def goal_success(
    achieved: np.ndarray,
    desired: np.ndarray,
    fits: np.ndarray,
    symmetry: np.ndarray,
    tolerances: Tolerances,
) -> np.ndarray:
    """`success` of `check_block` on goal vectors, vectorised: the scorer's test for HER.

    Each slot is judged by the block nearest to it among those that fit it (`greedy_match`);
    every slot must hold a block within the position and yaw tolerances, standing.

    Args:
        achieved: (..., blocks * GOAL_FIELDS) the blocks' goal vectors.
        desired: (..., slots * GOAL_FIELDS) the slots' goal vectors (a standing block's).
        fits: (slots, blocks) True where a block has the slot's size and mass.
        symmetry: (slots,) each slot's block yaw symmetry (rad).
        tolerances: the per-block tolerances.

    Returns:
        (...) True where the structure is complete.
    """
    n_slots, n_blocks = fits.shape
    blocks = np.asarray(achieved, dtype=float).reshape(*np.shape(achieved)[:-1], n_blocks, -1)
    slots = np.asarray(desired, dtype=float).reshape(*np.shape(desired)[:-1], n_slots, -1)
    gap = slots[..., :, None, :3] - blocks[..., None, :, :3]
    distance = np.where(fits, np.linalg.norm(gap, axis=-1), np.inf)
    match = greedy_match(distance)
    chosen = np.take_along_axis(blocks, np.maximum(match, 0)[..., None], axis=-2)
    error = np.take_along_axis(distance, np.maximum(match, 0)[..., None], axis=-1)[..., 0]
    ca, sa, cd, sd = chosen[..., 3], chosen[..., 4], slots[..., 3], slots[..., 4]
    turn = np.arctan2(sa * cd - ca * sd, ca * cd + sa * sd)
    yaw_error = np.degrees(np.abs(turn) * symmetry / (2 * math.pi))
    tilt = np.degrees(np.arccos(np.clip(chosen[..., 5], -1.0, 1.0)))
    ok = (
        (match >= 0)
        & (error <= tolerances.position)
        & (yaw_error <= tolerances.yaw_deg)
        & (tilt <= tolerances.tilt_deg)
    )
    return ok.all(axis=-1)
