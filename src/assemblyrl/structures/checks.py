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
from assemblyrl.skills import SkillParams, grasp_yaws
from assemblyrl.structures import geometry
from assemblyrl.structures.geometry import BALANCE_MARGIN, CONTACT_TOLERANCE, OVERLAP_TOLERANCE
from assemblyrl.types import Reach, Slot, Vec3

if TYPE_CHECKING:
    from assemblyrl.structures.spec import Hand, Structure

#: How far (m) the fingertips must stay above the face a grasped block rests on.
TIP_CLEARANCE = 1e-3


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


#: more slots than the cell's pick area could ever hold; the pairwise checks grow with the
#: square of the count, so a huge structure is refused before they run, not after minutes
MAX_SLOTS = 500


def _check_not_empty(structure: Structure) -> None:
    if not structure.slots:
        raise _fail(structure, "it has no slots; a structure needs at least one")
    if len(structure.slots) > MAX_SLOTS:
        raise _fail(
            structure, f"it has {len(structure.slots)} slots, more than the {MAX_SLOTS} supported"
        )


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
        if geometry.overlap_area(shrunk[first.id], shrunk[second.id]) <= 0.0:
            continue
        full = geometry.overlap_area(geometry.footprint(first), geometry.footprint(second))
        area_mm2 = full * 1e6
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


def check_hand(structure: Structure, hand: Hand, skills: SkillParams) -> None:
    """Check every block against the gripper, and the open fingers against the neighbours."""
    for slot in structure.slots:
        _check_grip_width(structure, slot, hand, skills)
        _check_payload(structure, slot, hand)
        _check_grip_height(structure, slot, hand, skills)
    _check_finger_clearance(structure, hand, skills)


def _grip_width(slot: Slot) -> float:
    """What the fingers close across: the block's smaller horizontal side."""
    return min(slot.block.size[0], slot.block.size[1])


def _check_grip_width(structure: Structure, slot: Slot, hand: Hand, skills: SkillParams) -> None:
    width = _grip_width(slot)
    margin, name = max((skills.pregrasp_margin, "pregrasp"), (skills.release_margin, "release"))
    if width + margin > hand.stroke + 1e-9:
        raise _fail(
            structure,
            f"slot '{slot.id}' block is {_mm(width)} wide (its smaller side, across which the "
            f"fingers close); with the {_mm(margin)} {name} margin the fingers must open "
            f"{_mm(width + margin)}, beyond the gripper's {_mm(hand.stroke)} stroke",
        )


def _check_payload(structure: Structure, slot: Slot, hand: Hand) -> None:
    if slot.block.mass > hand.payload:
        raise _fail(
            structure,
            f"slot '{slot.id}' block weighs {slot.block.mass:.3f} kg, more than the "
            f"{hand.payload:.3f} kg the gripper's grip holds",
        )


def _check_grip_height(structure: Structure, slot: Slot, hand: Hand, skills: SkillParams) -> None:
    # The tool point grasps grasp_above_center above the centre; the fingertips reach
    # fingertip_depth below it and must stay clear of what the block rests on.
    height = slot.block.size[2]
    tip_above_bottom = height / 2 + skills.grasp_above_center - hand.fingertip_depth
    if tip_above_bottom < TIP_CLEARANCE:
        least = 2 * (hand.fingertip_depth - skills.grasp_above_center + TIP_CLEARANCE)
        raise _fail(
            structure,
            f"slot '{slot.id}' block is {_mm(height)} high, too thin to grasp: the fingertips, "
            f"{_mm(hand.fingertip_depth)} below the tool point that grasps "
            f"{_mm(skills.grasp_above_center)} above its centre, would end "
            f"{_mm(tip_above_bottom)} above its bottom face; blocks must be at least "
            f"{_mm(least)} high",
        )


def _check_finger_clearance(structure: Structure, hand: Hand, skills: SkillParams) -> None:
    """The open fingers releasing a block must miss every slot that may already be filled.

    A slot may be filled unless the order constraints put it after this one; only slots
    whose top is above the fingertips' lowest point at the release are in the fingers' way.
    """
    for slot in structure.slots:
        later = structure.successors(slot.id)
        tool_z = slot.position[2] + skills.grasp_above_center + skills.place_clearance
        tip_z = tool_z - hand.fingertip_depth
        for other in structure.slots:
            top = geometry.top_z(other)
            if other is slot or other.id in later or top <= tip_z:
                continue
            # The finger widens upwards; the widest part that can meet `other` is at its top.
            thickness = hand.thickness(top - tip_z)
            neighbour = geometry.footprint(other, OVERLAP_TOLERANCE / 2)
            area = sum(
                geometry.overlap_area(finger, neighbour)
                for finger in _fingers(slot, thickness, hand, skills)
            )
            if area > 0.0:
                raise _fingers_hit(structure, slot, other, thickness, area, hand, skills)


def _fingers(slot: Slot, thickness: float, hand: Hand, skills: SkillParams) -> list[np.ndarray]:
    """Footprints of the two fingers opened to release a block into `slot`."""
    _, yaw = grasp_yaws(slot.yaw, slot.yaw, slot.block.yaw_symmetry, skills.yaw_range)
    inner = (_grip_width(slot) + skills.release_margin) / 2 - hand.finger_inset
    offset = inner + thickness / 2
    # the fingers close along the tool's y axis, which is (-sin, cos) at this yaw
    across = np.array([-math.sin(yaw), math.cos(yaw)])
    centre = np.asarray(slot.position[:2], dtype=float)
    half = (hand.finger_width / 2, thickness / 2)
    return [geometry.rectangle(centre + side * offset * across, half, yaw) for side in (-1, 1)]


def _fingers_hit(
    structure: Structure,
    slot: Slot,
    other: Slot,
    thickness: float,
    area: float,
    hand: Hand,
    skills: SkillParams,
) -> StructureError:
    width = _grip_width(slot)
    opening = width + skills.release_margin
    needed = opening / 2 - hand.finger_inset + thickness - width / 2
    gap = _gap(geometry.footprint(slot), geometry.footprint(other))
    return _fail(
        structure,
        f"slot '{slot.id}' is too close to slot '{other.id}' for the fingers: releasing its "
        f"block they open to {_mm(opening)} and, {_mm(thickness)} thick, reach {_mm(needed)} "
        f"beyond its sides, into '{other.id}' (gap {_mm(gap)}, overlap "
        f"{area * 1e6:.0f} mm²), which may already be filled; leave at least {_mm(needed)} "
        "free beside it",
    )


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two disjoint convex polygons (0 if they touch)."""
    return min(
        _segment_distance(point, polygon[i - 1], polygon[i])
        for first, polygon in ((a, b), (b, a))
        for point in first
        for i in range(len(polygon))
    )


def _segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    edge = b - a
    t = float(np.clip(np.dot(point - a, edge) / max(float(np.dot(edge, edge)), 1e-18), 0, 1))
    return float(np.linalg.norm(point - (a + t * edge)))
