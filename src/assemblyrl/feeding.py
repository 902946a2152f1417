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
#: how densely a batch may fill the pick area: below the jamming density (measured on the
#: default area: 9 default blocks, 46 %, laid out for 40 seeds of 40; 10 blocks, 51 %, for
#: 1 of 10 within 20 draws), so every batch can be laid out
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

    One batch (every slot, in bottom-up order) when all the blocks take at most
    `FEED_DENSITY` of the area; otherwise the fewest batches of at most that each, each a run
    of the bottom-up order, with the largest batch as small as it can be (so they are
    balanced).

    Raises:
        ConfigError: a single block does not fit the pick area.
    """
    order = structure.bottom_up_order()
    need = {s: footprint(structure.slot(s).block, layout.clearance) for s in order}
    capacity = FEED_DENSITY * pick_area_m2(layout)
    if sum(need.values()) <= capacity:
        return (order,)
    if max(need.values()) > capacity:
        big = max(need, key=need.__getitem__)
        raise ConfigError(
            f"the block of slot {big!r} does not fit the {layout.pick_size[0]:.2f} x "
            f"{layout.pick_size[1]:.2f} m pick area; use a larger one (--pick-area)"
        )
    # the fewest batches: fill each as far as it goes; then the smallest largest batch that
    # still needs no more of them (bisection on it), so the batches come out balanced
    count = len(_fill(order, need, capacity))
    low, high = max(need.values()), capacity
    for _ in range(60):
        middle = (low + high) / 2
        if len(_fill(order, need, middle)) <= count:
            high = middle
        else:
            low = middle
    return _fill(order, need, high)


def _fill(
    order: Sequence[str], need: dict[str, float], capacity: float
) -> tuple[tuple[str, ...], ...]:
    """`order` cut into runs, each as long as its blocks stay within `capacity` (m²)."""
    batches: list[list[str]] = [[]]
    filled = 0.0
    for slot in order:
        if batches[-1] and filled + need[slot] > capacity:
            batches.append([])
            filled = 0.0
        batches[-1].append(slot)
        filled += need[slot]
    return tuple(tuple(b) for b in batches)
