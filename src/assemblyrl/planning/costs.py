"""Manipulation-cost models: how many control timesteps a pick-and-place takes.

`MeasuredCost` is the paper's learned cost: every segment of a pick-and-place (reach the block,
pick it, carry it, place it) measured by executing it in the simulator, once, then reused and
cached on disk per scene. `GeometricCost` is a transparent prior from straight-line
distances at a constant speed plus a fixed overhead, rounded up to whole control timesteps as a
simulator counts them: it needs no physics, and the planners that ignore costs (fixed, random)
are given it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from assemblyrl.outputs import atomic_write_json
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


#: the four segments of a pick-and-place, in execution order
SEGMENTS = ("reach", "pick", "carry", "place")


class SegmentMeasurer(Protocol):
    """Measures one segment by executing it (in simulation), in control timesteps.

    Reaching and picking a block depend on the slot it goes to only through the grasp (which
    of the block's symmetric grasps the skill uses), so they are measured once per grasp.
    """

    def reach(self, location: str, block: str, slot: str) -> int:
        """From `location` (HOME or a slot, after its retreat) to above `block`, opening."""
        ...

    def pick(self, block: str, slot: str) -> int:
        """Descend to `block`, grasp it (as for `slot`), lift it."""
        ...

    def carry(self, block: str, slot: str) -> int:
        """From above `block`, holding it, to above `slot`."""
        ...

    def place(self, slot: str) -> int:
        """Lower into `slot`, release, retreat."""
        ...


class MeasuredCost:
    """Manipulation cost learned from moves executed in simulation.

    cost(location, block, slot) = reach(location, block, g) + pick(block, g)
    + carry(block, slot) + place(slot), where g = grasp(block, slot) is which of the block's
    symmetric grasps the move uses. Each segment is measured once, on first use, by executing
    it (`measurer`), then kept in a table; `save` writes the table so later runs on the same
    scene reuse it. A scene of n blocks has at most 2 (n + 1) n + 2 n + n^2 + n segments,
    against (n + 1) n^2 whole pick-and-places.
    """

    def __init__(
        self,
        measurer_factory: Callable[[], SegmentMeasurer] | None,
        grasp: Callable[[str, str], int] = lambda block, slot: 0,
        tables: Mapping[str, Mapping[str, int]] | None = None,
        path: Path | None = None,
    ) -> None:
        self._factory = measurer_factory
        self._grasp = grasp
        self._measurer: SegmentMeasurer | None = None
        self.tables = {name: dict((tables or {}).get(name, {})) for name in SEGMENTS}
        self.path = path
        self.measured = 0

    @classmethod
    def cached(
        cls,
        path: Path,
        measurer_factory: Callable[[], SegmentMeasurer],
        grasp: Callable[[str, str], int] = lambda block, slot: 0,
    ) -> MeasuredCost:
        """The model saved at `path` if there is one, else an empty one that will save there."""
        tables = None
        if path.exists():
            try:
                tables = json.loads(path.read_text())["segments"]
            except (OSError, ValueError, KeyError):
                tables = None  # a damaged cache is measured again, not trusted
        return cls(measurer_factory, grasp, tables, path)

    def _segment(self, name: str, key: tuple, *args: str) -> int:
        table = self.tables[name]
        joined = "|".join(str(k) for k in key)
        if joined not in table:
            if self._factory is None:
                raise KeyError(f"{name} {key} was never measured and no simulator is attached")
            if self._measurer is None:
                self._measurer = self._factory()
            table[joined] = int(getattr(self._measurer, name)(*args))
            self.measured += 1
        return table[joined]

    def __call__(self, location: str, block: str, slot: str) -> float:
        g = self._grasp(block, slot)
        return float(
            self._segment("reach", (location, block, g), location, block, slot)
            + self._segment("pick", (block, g), block, slot)
            + self._segment("carry", (block, slot), block, slot)
            + self._segment("place", (slot,), slot)
        )

    def save(self) -> Path | None:
        """Write the tables to `path` (if any and if anything new was measured)."""
        if self.path is None or self.measured == 0:
            return None
        return atomic_write_json(self.path, {"segments": self.tables})

    def close(self) -> None:
        """Save, and let the measurer (a simulator) go."""
        self.save()
        closer = getattr(self._measurer, "close", None)
        if closer is not None:
            closer()
        self._measurer = None
