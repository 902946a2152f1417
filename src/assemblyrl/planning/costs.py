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
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from assemblyrl.errors import PlanningError, warn
from assemblyrl.inputs import quote, read_input_file, show_path
from assemblyrl.outputs import atomic_write_json
from assemblyrl.planning.problem import HOME
from assemblyrl.types import Vec3

LOG = logging.getLogger(__name__)

#: Control timestep of the simulation (25 Hz).
CONTROL_DT = 1.0 / 25.0
#: Timesteps charged on top of what a failed segment took, so planners avoid it. A penalty,
#: not a measurement: it is never written to the cache.
FAILURE_PENALTY = 1000
#: Layout of the cost cache file; bump it when the file's fields change. (What a measurement
#: means is versioned by the measurer, in the key it gives the cache.)
CACHE_VERSION = 2
#: Plausible timesteps of one measured segment (fractional: measured to the physics step, a
#: twentieth of a control step): every segment takes at least a physics step, and a million
#: (11 hours) is no measurement; a cached value outside is a damaged cache.
SEGMENT_TIMESTEPS = (0.05, 1_000_000)
#: A scene's cache is a few kilobytes; anything this large is not one.
MAX_CACHE_BYTES = 64 << 20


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
#: how many "|"-separated parts each segment's table key has (see `MeasuredCost.__call__`)
_KEY_PARTS = {"reach": 3, "pick": 2, "carry": 2, "place": 1}


@dataclass(frozen=True)
class SegmentFailure:
    """A move that could not be carried out while measuring costs.

    Attributes:
        segment: "reach", "pick", "carry" or "place" (or "pick_place" for a whole move).
        key: what was moved where, as the cost table names it ("home|B1|0", "B1|s2", ...).
        reason: why it failed, as the backend reported it.
    """

    segment: str
    key: str
    reason: str


class MeasurementFailed(Exception):
    """Raised by a `SegmentMeasurer` whose segment could not be carried out.

    Attributes:
        reason: why, on one line.
        timesteps: what the attempt took before it failed.
        root: the failure it comes from (`reason` itself, unless the segment could not start
            because an earlier move failed).
    """

    def __init__(self, reason: str, timesteps: float = 0, root: str | None = None) -> None:
        super().__init__(reason)
        self.reason = " ".join(reason.split())
        self.timesteps = timesteps
        self.root = self.reason if root is None else root


class SegmentMeasurer(Protocol):
    """Measures one segment by executing it (in simulation), in control timesteps.

    Reaching and picking a block depend on the slot it goes to only through the grasp (which
    of the block's symmetric grasps the skill uses), so they are measured once per grasp.
    """

    def reach(self, location: str, block: str, slot: str) -> float:
        """From `location` (HOME or a slot, after its retreat) to above `block`, opening.

        Each method raises `MeasurementFailed` if its segment cannot be carried out.
        """
        ...

    def pick(self, block: str, slot: str) -> float:
        """Descend to `block`, grasp it (as for `slot`), lift it."""
        ...

    def carry(self, block: str, slot: str) -> float:
        """From above `block`, holding it, to above `slot`."""
        ...

    def place(self, slot: str) -> float:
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

    A segment that fails is charged what it took plus `FAILURE_PENALTY`, so planners avoid
    it; it is kept in `failures` (and warned about), never in the tables or the cache.
    """

    def __init__(
        self,
        measurer_factory: Callable[[], SegmentMeasurer] | None,
        grasp: Callable[[str, str], int] = lambda block, slot: 0,
        tables: Mapping[str, Mapping[str, int]] | None = None,
        path: Path | None = None,
        key: str | None = None,
    ) -> None:
        self._factory = measurer_factory
        self._grasp = grasp
        self._measurer: SegmentMeasurer | None = None
        self.tables = {name: dict((tables or {}).get(name, {})) for name in SEGMENTS}
        self.path = path
        #: what the cache was measured for (stored in it, checked when it is read)
        self.key = key if key is not None or path is None else path.stem
        self.measured = 0
        self._penalties: dict[tuple[str, str], int] = {}
        self._failures: list[SegmentFailure] = []

    @property
    def failures(self) -> tuple[SegmentFailure, ...]:
        """The segments that failed when measured, in the order they were tried."""
        return tuple(self._failures)

    @classmethod
    def cached(
        cls,
        path: Path,
        measurer_factory: Callable[[], SegmentMeasurer],
        grasp: Callable[[str, str], int] = lambda block, slot: 0,
        key: str | None = None,
    ) -> MeasuredCost:
        """The model saved at `path` if there is a valid one, else an empty one saving there.

        Args:
            path: the cache file.
            measurer_factory: makes the measurer (a simulator) when a segment is missing.
            grasp: which symmetric grasp carrying a block to a slot uses.
            key: what the costs are measured for (scene and code version); a cache
                saved for another key is stale. Default: the file name's stem.

        A cache that is damaged, of another version or for another key is measured again,
        with a one-line `AssemblyWarning` naming the file.
        """
        model = cls(measurer_factory, grasp, None, path, key)
        tables = _read_cache(path, model.key)
        if tables is not None:
            model.tables = {name: dict(tables[name]) for name in SEGMENTS}
        return model

    def _segment(self, name: str, key: tuple, *args: str) -> float:
        table = self.tables[name]
        joined = "|".join(str(k) for k in key)
        if joined in table:
            return table[joined]
        if (name, joined) in self._penalties:
            return self._penalties[name, joined]
        if self._factory is None:
            raise KeyError(f"{name} {key} was never measured and no simulator is attached")
        if self._measurer is None:
            self._measurer = self._factory()
        try:
            steps = round(float(getattr(self._measurer, name)(*args)), 3)
        except MeasurementFailed as exc:
            return self._failed(name, joined, exc)
        table[joined] = steps
        self.measured += 1
        LOG.debug("cost lab: %s %s took %s timesteps", name, joined, steps)
        return steps

    def _failed(self, name: str, joined: str, exc: MeasurementFailed) -> float:
        penalty = round(float(exc.timesteps), 3) + FAILURE_PENALTY
        self._penalties[name, joined] = penalty
        self._failures.append(SegmentFailure(name, joined, exc.reason))
        # every move after a failed one fails too: counted as one warning, by the first failure
        warn(
            f"{name} {joined} failed in the cost lab ({exc.reason}); planners are charged "
            f"{penalty} timesteps for it as a penalty, and it is not cached",
            gist=f"moves that failed in the cost lab from one failure ({exc.root}); each is "
            "charged a penalty, none is cached",
        )
        return penalty

    def __call__(self, location: str, block: str, slot: str) -> float:
        g = self._grasp(block, slot)
        return float(
            self._segment("reach", (location, block, g), location, block, slot)
            + self._segment("pick", (block, g), block, slot)
            + self._segment("carry", (block, slot), block, slot)
            + self._segment("place", (slot,), slot)
        )

    def save(self) -> Path | None:
        """Write the tables to `path` (if any and if anything new was measured).

        A cache that cannot be written is warned about, not an error: the costs measured are
        still used, only not kept for the next run.
        """
        if self.path is None or self.measured == 0:
            return None
        data = {"version": CACHE_VERSION, "meta": {"key": self.key}, "segments": self.tables}
        try:
            return atomic_write_json(self.path, data)
        except OSError as exc:
            warn(
                f"{show_path(self.path)}: cannot write the cost cache "
                f"({exc.strerror or exc}); the costs measured are used in this run only"
            )
            return None

    def close(self) -> None:
        """Save, and let the measurer (a simulator) go."""
        self.save()
        closer = getattr(self._measurer, "close", None)
        if closer is not None:
            closer()
        self._measurer = None


def _read_cache(path: Path, key: str | None) -> dict | None:
    """The tables of a valid cache for `key`; None (with a warning if one was there) if not."""
    if not path.exists() and not path.is_symlink():
        return None
    name = show_path(path)
    try:
        data = json.loads(read_input_file(path, "cost cache", PlanningError, MAX_CACHE_BYTES))
        problem = _cache_problem(data, key)
    except PlanningError as exc:
        problem = str(exc).removeprefix(f"{name}: ")
    except (UnicodeDecodeError, RecursionError, ValueError):  # JSONDecodeError is a ValueError
        problem = "not valid JSON"
    if problem is None:
        return data["segments"]
    warn(
        f"{name}: rebuilt the manipulation-cost cache, which was unusable ({problem}); it is "
        "only a cache, safe to delete"
    )
    return None


def _cache_problem(data: object, key: str | None) -> str | None:
    """What is wrong with a parsed cache file (None if nothing)."""
    if not isinstance(data, dict) or "segments" not in data:
        return "not a cost cache"
    version = data.get("version")
    if type(version) is not int or version != CACHE_VERSION:  # type: True == 1 in Python
        return f"version {quote(version)}, expected {CACHE_VERSION}"
    stored = data["meta"].get("key") if isinstance(data.get("meta"), dict) else None
    if stored != key:
        return f"measured for {quote(stored)}, not for {quote(key)}"
    segments = data["segments"]
    if not isinstance(segments, dict) or sorted(segments) != sorted(SEGMENTS):
        return f"its segments are not {', '.join(SEGMENTS)}"
    for name, table in segments.items():
        if not isinstance(table, dict):
            return f"segment {name!r} is {quote(table)}, not a table"
        for entry, value in table.items():
            if not isinstance(entry, str) or len(entry.split("|")) != _KEY_PARTS[name]:
                return f"{name} has an entry named {quote(entry)}"
            low, high = SEGMENT_TIMESTEPS
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if not number or not low <= value <= high:  # nan and inf compare False
                return (
                    f"{name} {quote(entry)} is {quote(value)}, not a number of timesteps "
                    f"from {low} to {high}"
                )
    return None
