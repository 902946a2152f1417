"""The checks behind `assemblyrl.structures.validate`, one function per kind of problem.

Each check raises `StructureError` with a one-line message that names the structure, the
slot(s) and the problem. They run in order, so later checks may assume earlier ones passed
(unique ids, positive sizes) and are free to use the derived supports.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from numbers import Real
from typing import TYPE_CHECKING

import numpy as np

from assemblyrl.errors import StructureError
from assemblyrl.structures import geometry
from assemblyrl.structures.geometry import BALANCE_MARGIN, CONTACT_TOLERANCE, OVERLAP_TOLERANCE
from assemblyrl.types import Reach, Slot, Vec3

if TYPE_CHECKING:
    from assemblyrl.structures.spec import Structure


def _fail(structure: Structure, message: str) -> StructureError:
    return StructureError(f"structure '{structure.name}': {message}")


def _mm(value: float) -> str:
    return f"{value * 1000:.1f} mm"


def _is_number(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _is_vector(value: object, length: int) -> bool:
    return (
        isinstance(value, (tuple, list))
        and len(value) == length
        and all(_is_number(v) for v in value)
    )


def check_all(structure: Structure) -> None:
    """Run every geometric and ordering check (everything but reach)."""
    for check in _CHECKS:
        check(structure)


def _check_not_empty(structure: Structure) -> None:
    if not structure.slots:
        raise _fail(structure, "it has no slots; a structure needs at least one")


def _check_ids(structure: Structure) -> None:
    for number, slot in enumerate(structure.slots, start=1):
        if not isinstance(slot.id, str) or not slot.id:
            raise _fail(
                structure, f"slot #{number} has id {slot.id!r}; ids must be non-empty strings"
            )
    for slot_id, count in Counter(structure.ids).items():
        if count > 1:
            numbers = [str(i) for i, s in enumerate(structure.ids, start=1) if s == slot_id]
            raise _fail(
                structure,
                f"slot id '{slot_id}' is used by {count} slots (#{', #'.join(numbers)}); "
                "slot ids must be unique",
            )


def _check_numbers(structure: Structure) -> None:
    for slot in structure.slots:
        if not _is_vector(slot.position, 3):
            raise _fail(
                structure, f"slot '{slot.id}' position {slot.position!r} is not 3 finite numbers"
            )
        if not _is_number(slot.yaw):
            raise _fail(structure, f"slot '{slot.id}' yaw {slot.yaw!r} is not a finite number")
        size, mass = slot.block.size, slot.block.mass
        if not _is_vector(size, 3) or min(size) <= 0:
            raise _fail(
                structure,
                f"slot '{slot.id}' block size {size!r} m is invalid; it must be 3 positive numbers",
            )
        if not _is_number(mass) or mass <= 0:
            raise _fail(structure, f"slot '{slot.id}' block mass {mass!r} kg must be positive")


def _check_after(structure: Structure) -> None:
    known = set(structure.ids)
    for pair in structure.after:
        if len(pair) != 2 or not all(isinstance(name, str) for name in pair):
            raise _fail(
                structure, f"constraint {pair!r} is not a (later, earlier) pair of slot ids"
            )
        for name in pair:
            if name not in known:
                raise _fail(
                    structure,
                    f"constraint '{pair[0]}' after '{pair[1]}' names unknown slot '{name}'; "
                    f"known slots: {', '.join(structure.ids)}",
                )


def _check_order(structure: Structure) -> None:
    structure.bottom_up_order()


def _check_overlaps(structure: Structure) -> None:
    shrunk = {slot.id: geometry.footprint(slot, OVERLAP_TOLERANCE / 2) for slot in structure.slots}
    for first, second in itertools.combinations(structure.slots, 2):
        depth = min(geometry.top_z(first), geometry.top_z(second)) - max(
            geometry.bottom_z(first), geometry.bottom_z(second)
        )
        if depth <= OVERLAP_TOLERANCE:
            continue
        inner = geometry.clip_convex(shrunk[first.id], shrunk[second.id])
        if geometry.polygon_area(inner) <= 0.0:
            continue
        full = geometry.clip_convex(geometry.footprint(first), geometry.footprint(second))
        area_mm2 = geometry.polygon_area(full) * 1e6
        raise _fail(
            structure,
            f"slots '{first.id}' and '{second.id}' overlap: their blocks intersect over "
            f"{area_mm2:.0f} mm² in xy and {_mm(depth)} in z",
        )


def _check_resting(structure: Structure) -> None:
    for slot in structure.slots:
        bottom = geometry.bottom_z(slot)
        if bottom < -CONTACT_TOLERANCE:
            raise _fail(
                structure,
                f"slot '{slot.id}' goes below the table: its bottom is at z = {_mm(bottom)} "
                "(z = 0 is the table surface and positions are block centres)",
            )
        if bottom > CONTACT_TOLERANCE and not structure.supports[slot.id]:
            raise _fail(
                structure,
                f"slot '{slot.id}' is floating: its bottom is at z = {_mm(bottom)} with no block "
                "top under it and it is not on the table (positions are block centres)",
            )


def _check_balance(structure: Structure) -> None:
    for slot in structure.slots:
        contacts = structure.contacts[slot.id]
        if not contacts:
            continue
        hull = geometry.convex_hull(np.concatenate(list(contacts.values())))
        x, y = slot.position[0], slot.position[1]
        if not geometry.contains_point(hull, (x, y), BALANCE_MARGIN):
            names = ", ".join(f"'{name}'" for name in sorted(contacts))
            raise _fail(
                structure,
                f"slot '{slot.id}' would tip over: its centre of mass (x, y) = "
                f"({_mm(x)}, {_mm(y)}) is not at least {_mm(BALANCE_MARGIN)} inside "
                f"its support on {names}",
            )


_CHECKS = (
    _check_not_empty,
    _check_ids,
    _check_numbers,
    _check_after,
    _check_order,
    _check_overlaps,
    _check_resting,
    _check_balance,
)


def check_reach(structure: Structure, reach: Reach, build_origin: Vec3) -> None:
    """Check that every slot centre, moved by ``build_origin``, is inside ``reach``."""
    for slot in structure.slots:
        world = _world_point(slot, build_origin)
        if not reach.contains(world):
            distance = math.hypot(world[0] - reach.base[0], world[1] - reach.base[1])
            raise _fail(
                structure,
                f"slot '{slot.id}' is out of reach: its centre in the world, "
                f"({world[0]:.4f}, {world[1]:.4f}, {world[2]:.4f}) m, is {distance:.3f} m "
                f"from the robot base horizontally; the robot reaches {reach.min_radius:.3f} "
                f"to {reach.max_radius:.3f} m from its base, up to z = {reach.max_height:.3f} m",
            )


def _world_point(slot: Slot, origin: Vec3) -> Vec3:
    x, y, z = slot.position
    return (x + origin[0], y + origin[1], z + origin[2])
