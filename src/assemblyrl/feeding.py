"""Feeding the loose blocks in batches, when a structure's blocks do not all fit the pick area.

A structure of 18 blocks needs about 0.09 m² of table for its loose blocks (with room for the
fingers between them), more than the default pick area holds. Its slots are then cut, in
bottom-up order, into batches whose blocks do fit: the blocks of the first batch lie in the
pick area when the episode starts; once the robot has filled that batch's slots, a `Feeder`
lays the next batch's blocks there (a person at a real cell, the simulator in simulation) and
the robot looks again. Every batch is a bottom-up prefix of what is left, so its slots can be
built with the blocks it brings.

Pure arithmetic on the structure and the layout: nothing here moves or sees.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Protocol

from assemblyrl.errors import ConfigError
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockSpec
from assemblyrl.workcell import CellLayout

#: Random sequential placement rarely packs boxes denser than this (the jamming density of
#: random sequential adsorption of squares is about 0.55): a layout needing more is refused
#: at once instead of after thousands of failed draws.
MAX_PICK_DENSITY = 0.6
#: how densely a batch fills the pick area once a structure needs several: below the jamming
#: density, so a refill around a stray block still finds room
FEED_DENSITY = 0.5


class Feeder(Protocol):
    """Who puts the next batch of loose blocks into the pick area."""

    def refill(self, slots: Sequence[str]) -> str | None:
        """Lay one loose block for each of `slots` (of that slot's size) in the pick area.

        Returns:
            Why that could not be done, or None once the blocks lie there.
        """
        ...


def footprint(spec: BlockSpec, clearance: float) -> float:
    """Table area (m²) a loose block takes, with `clearance` around it for the fingers."""
    return (spec.size[0] + clearance) * (spec.size[1] + clearance)


def pick_area_m2(layout: CellLayout) -> float:
    """The pick area's size (m²)."""
    return layout.pick_size[0] * layout.pick_size[1]


def feed_batches(structure: Structure, layout: CellLayout) -> tuple[tuple[str, ...], ...]:
    """The structure's slots in batches whose loose blocks fit the pick area together.

    One batch (every slot, in bottom-up order) when all the blocks fit at `MAX_PICK_DENSITY`;
    otherwise the fewest batches of at most `FEED_DENSITY` of the area each, of balanced
    size, each a run of the bottom-up order.

    Raises:
        ConfigError: a single block does not fit the pick area.
    """
    order = structure.bottom_up_order()
    need = {s: footprint(structure.slot(s).block, layout.clearance) for s in order}
    area = pick_area_m2(layout)
    if sum(need.values()) <= MAX_PICK_DENSITY * area:
        return (order,)
    capacity = FEED_DENSITY * area
    if max(need.values()) > capacity:
        big = max(need, key=need.__getitem__)
        raise ConfigError(
            f"the block of slot {big!r} does not fit the {layout.pick_size[0]:.2f} x "
            f"{layout.pick_size[1]:.2f} m pick area; use a larger one (--pick-area)"
        )
    total = sum(need.values())
    for count in range(math.ceil(total / capacity), len(order) + 1):
        batches = _split(order, need, count)
        if all(sum(need[s] for s in batch) <= capacity for batch in batches):
            return batches
    raise AssertionError("one block per batch always fits")  # pragma: no cover


def _split(order: Sequence[str], need: dict[str, float], count: int) -> tuple[tuple[str, ...], ...]:
    """`order` cut into `count` runs, each cut where the area so far is nearest k/count of
    the whole."""
    total = sum(need.values())
    cuts, so_far, k = [], 0.0, 1
    for i, slot in enumerate(order[:-1]):
        before, so_far = so_far, so_far + need[slot]
        target = k * total / count
        if k < count and so_far >= target - 1e-12:
            cuts.append(i + 1 if so_far - target <= target - before else i)
            k += 1
    bounds = [0, *sorted(set(c for c in cuts if c > 0)), len(order)]
    return tuple(tuple(order[a:b]) for a, b in itertools.pairwise(bounds) if b > a)
