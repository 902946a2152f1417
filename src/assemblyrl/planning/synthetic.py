"""Random synthetic scenes for tests and benchmarks that need no simulator."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from assemblyrl.types import Vec3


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
