"""Structures: target slots, which slot rests on which, order constraints, and validation.

The build frame is aligned with the world axes, z = 0 is the table surface, and a slot's
position is the centre of the block that fills it. Which slots support which is derived from
the geometry; `validate` proves a structure can be built one block at a time with every block
statically resting on the table or on blocks already placed, and, given the robot's `Hand`,
that its gripper can hold every block and release it without hitting its neighbours.
"""

from __future__ import annotations

import heapq
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from types import MappingProxyType

import numpy as np

from assemblyrl.errors import StructureError
from assemblyrl.skills import SkillParams
from assemblyrl.structures import checks, geometry
from assemblyrl.structures.geometry import CONTACT_TOLERANCE, MIN_CONTACT_AREA
from assemblyrl.types import Reach, Slot, Vec3


@dataclass(frozen=True)
class Hand:
    """What a robot's parallel gripper can do, as structure validation needs it (m, kg).

    The fingers close along the tool's y axis; each is modelled as a box that widens upwards
    (`finger_thickness` at the tip plus `finger_taper` per metre above it), which bounds the
    real, tapered finger from outside.

    Attributes:
        stroke: largest opening between the fingers.
        payload: heaviest block the grip carries without slipping (with a safety margin).
        fingertip_depth: how far the fingertips reach below the tool point.
        finger_inset: how far a finger's inner face lies inside half the commanded opening.
        finger_thickness: a finger's extent along the closing direction at its tip.
        finger_taper: thickness the finger gains per metre above its tip.
        finger_width: a finger's extent across the closing direction (along the tool's x).
        hang: how far (m) a held block's lowest edge may hang below where the grasp put it
            (a block the fingers let roll a little in a fast travel).
    """

    stroke: float
    payload: float
    fingertip_depth: float
    finger_inset: float
    finger_thickness: float
    finger_taper: float
    finger_width: float
    hang: float = 0.0

    def thickness(self, height: float) -> float:
        """A finger's thickness `height` metres above its tip (the tip's, below it)."""
        return self.finger_thickness + self.finger_taper * max(height, 0.0)


@dataclass(frozen=True)
class Structure:
    """A set of target slots and the order constraints between them.

    Attributes:
        name: a short name used in messages and reports.
        slots: the target slots, in file order (that order breaks ties in `bottom_up_order`).
        after: declared extra constraints as (later_slot_id, earlier_slot_id) pairs, on top
            of the support constraints derived from geometry.
    """

    name: str
    slots: tuple[Slot, ...]
    after: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        # Accept lists from callers; the dataclass stays hashable and immutable.
        object.__setattr__(self, "slots", tuple(self.slots))
        object.__setattr__(self, "after", tuple(tuple(pair) for pair in self.after))

    @property
    def ids(self) -> tuple[str, ...]:
        """Slot ids in file order."""
        return tuple(slot.id for slot in self.slots)

    @cached_property
    def _by_id(self) -> Mapping[str, Slot]:
        return MappingProxyType({slot.id: slot for slot in self.slots})

    def slot(self, slot_id: str) -> Slot:
        """The slot with this id.

        Raises:
            StructureError: if there is none.
        """
        try:
            return self._by_id[slot_id]
        except KeyError:
            known = ", ".join(self.ids)
            raise StructureError(
                f"structure '{self.name}' has no slot '{slot_id}'; its slots are: {known}"
            ) from None

    @cached_property
    def contacts(self) -> Mapping[str, Mapping[str, np.ndarray]]:
        """For each slot, the contact polygon (xy, m) with each slot it rests on."""
        result = {}
        for upper in self.slots:
            result[upper.id] = MappingProxyType(
                {lower.id: region for lower, region in _contacts_under(upper, self.slots)}
            )
        return MappingProxyType(result)

    @cached_property
    def supports(self) -> Mapping[str, frozenset[str]]:
        """For each slot, the ids of the slots directly under it (empty on the table)."""
        return MappingProxyType({key: frozenset(value) for key, value in self.contacts.items()})

    @cached_property
    def _declared(self) -> Mapping[str, frozenset[str]]:
        earlier: dict[str, set[str]] = {slot_id: set() for slot_id in self.ids}
        for later, first in self.after:
            earlier.setdefault(later, set()).add(first)
        return MappingProxyType({key: frozenset(value) for key, value in earlier.items()})

    def predecessors(self, slot_id: str) -> frozenset[str]:
        """Slots that must be placed before this one: its supports and declared ones."""
        self.slot(slot_id)
        return self.supports[slot_id] | self._declared[slot_id]

    @cached_property
    def _later(self) -> Mapping[str, frozenset[str]]:
        followers: dict[str, set[str]] = {slot_id: set() for slot_id in self.ids}
        for slot_id in self.ids:
            for earlier in self.predecessors(slot_id):
                followers[earlier].add(slot_id)
        result = {}
        for slot_id in self.ids:
            seen, todo = set(), list(followers[slot_id])
            while todo:
                later = todo.pop()
                if later not in seen:
                    seen.add(later)
                    todo.extend(followers[later])
            result[slot_id] = frozenset(seen)
        return MappingProxyType(result)

    def successors(self, slot_id: str) -> frozenset[str]:
        """Slots the order constraints place after this one, directly or not: every other
        slot may already be filled when this one is."""
        self.slot(slot_id)
        return self._later[slot_id]

    def bottom_up_order(self) -> tuple[str, ...]:
        """A build order that respects every predecessor, lower slots and file order first.

        Raises:
            StructureError: if the constraints form a cycle.
        """
        order = _topological_order(self)
        if len(order) < len(self.slots):
            raise StructureError(f"structure '{self.name}': {_describe_cycle(self, order)}")
        return order

    def feasible(self, placed: frozenset[str]) -> tuple[str, ...]:
        """Slots not yet placed whose predecessors are all placed, in file order.

        Raises:
            StructureError: if ``placed`` names a slot the structure does not have.
        """
        unknown = sorted(set(placed) - set(self.ids))
        if unknown:
            self.slot(unknown[0])
        return tuple(
            slot_id
            for slot_id in self.ids
            if slot_id not in placed and self.predecessors(slot_id) <= placed
        )

    def translated(self, offset: Vec3) -> Structure:
        """A copy with every slot moved by ``offset`` (m), e.g. into the world frame.

        The copy is not re-validated: if ``offset`` has a z component, z = 0 is no longer
        the table in the copy.
        """
        dx, dy, dz = offset
        slots = tuple(
            replace(
                slot, position=(slot.position[0] + dx, slot.position[1] + dy, slot.position[2] + dz)
            )
            for slot in self.slots
        )
        return replace(self, slots=slots)


def _contacts_under(upper: Slot, slots: tuple[Slot, ...]) -> list[tuple[Slot, np.ndarray]]:
    """Slots whose top face meets ``upper``'s bottom face, with the contact polygons."""
    found = []
    bottom = geometry.bottom_z(upper)
    if abs(bottom) <= CONTACT_TOLERANCE:
        return found
    upper_print = geometry.footprint(upper)
    for lower in slots:
        if lower is upper or abs(geometry.top_z(lower) - bottom) > CONTACT_TOLERANCE:
            continue
        region = geometry.clip_convex(upper_print, geometry.footprint(lower))
        if geometry.polygon_area(region) > MIN_CONTACT_AREA:
            region.setflags(write=False)  # cached on a frozen structure: keep it immutable
            found.append((lower, region))
    return found


def _topological_order(structure: Structure) -> tuple[str, ...]:
    """Kahn's algorithm, taking the lowest then earliest-in-file ready slot each time."""
    index = {slot.id: i for i, slot in enumerate(structure.slots)}
    waiting = {}
    followers: dict[str, list[str]] = {slot_id: [] for slot_id in index}
    for slot_id in index:
        before = structure.predecessors(slot_id) & index.keys()
        waiting[slot_id] = len(before)
        for earlier in before:
            followers[earlier].append(slot_id)
    ready = [(structure.slot(s).position[2], index[s], s) for s, n in waiting.items() if n == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        _, _, slot_id = heapq.heappop(ready)
        order.append(slot_id)
        for later in followers[slot_id]:
            waiting[later] -= 1
            if waiting[later] == 0:
                heapq.heappush(ready, (structure.slot(later).position[2], index[later], later))
    return tuple(order)


def _describe_cycle(structure: Structure, ordered: tuple[str, ...]) -> str:
    """Name one cycle among the slots a topological order could not reach."""
    # Every unordered slot has an unordered predecessor, so walking back must loop.
    done = set(ordered)
    left = [slot_id for slot_id in structure.ids if slot_id not in done]
    path, seen = [left[0]], {left[0]: 0}
    while True:
        previous = sorted(p for p in structure.predecessors(path[-1]) if p in left)[0]
        if previous in seen:
            loop = [*path[seen[previous] :], previous]
            return "order constraints form a cycle: " + " after ".join(f"'{s}'" for s in loop)
        seen[previous] = len(path)
        path.append(previous)


def validate(
    structure: Structure,
    reach: Reach | None = None,
    build_origin: Vec3 = (0.0, 0.0, 0.0),
    hand: Hand | None = None,
    skills: SkillParams | None = None,
) -> None:
    """Check that a structure can be built block by block, each block resting stably.

    Args:
        structure: the structure to check.
        reach: if given, every slot centre (moved by ``build_origin``) must be inside it.
        build_origin: position of the build frame's origin in the world frame (m).
        hand: if given, every block must fit the gripper's stroke, weigh at most its payload
            and be tall enough for its fingertips, and the open fingers must not hit a slot
            that may already be filled when a block is released.
        skills: the pick-and-place margins and heights the robot uses with ``hand``
            (`SkillParams` defaults if None).

    Raises:
        StructureError: a one-line message naming the structure, the slot(s) and the problem.
    """
    checks.check_all(structure)
    if reach is not None:
        checks.check_reach(structure, reach, build_origin)
    if hand is not None:
        checks.check_hand(structure, hand, skills or SkillParams())
