"""The scorer: judges an episode from the simulator's truth, for reports and tests only.

The robot never sees this: its own verdicts come from its camera (the loop). The scorer
waits for the blocks to come to rest, then checks every slot against the block of its size
nearest to it, each block counted once (`tasks.greedy_match`), with the same tolerances.
It is handed what it judges against (the structure, the layout that places its slots, the
tolerances), never the loop's run settings: the simulator does not depend on the loop.
"""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.sim.world import Cell
from assemblyrl.structures.geometry import overlap_area, rectangle
from assemblyrl.structures.spec import Structure
from assemblyrl.tasks import BlockCheck, Tolerances, check_block, greedy_match
from assemblyrl.types import Pose
from assemblyrl.workcell import CellLayout

#: the blocks are at rest for the check when none moves faster than this (m/s, rad/s) ...
REST_SPEED, REST_TURN = 0.002, 0.02
REST_STEPS = 3  # ... for this many control steps in a row


def settle_blocks(cell: Cell, most_seconds: float) -> tuple[int, str | None]:
    """Wait until the blocks are measured at rest before the check (the assembly is over by
    then): the control steps waited, and why the blocks cannot be judged, or None. A block
    still moving after `most_seconds` is not judged where it happens to be: the episode has
    not built its structure.

    A block's motion is measured from its poses a control step apart, not read from the
    solver's velocities: those of a block resting on another's edge can read 13 deg/s while
    it turns 0.01 deg/s (a wall's top block on seed 30836 of the drop runs)."""
    cell.controller.stop()
    steps, still, moving = 0, 0, None
    limit = math.ceil(most_seconds / cell.clock.dt - 1e-9)
    before = _poses(cell)
    while steps < limit and still < REST_STEPS:
        cell.clock.tick()
        steps += 1
        now = _poses(cell)
        moving = _fastest(before, now, cell.clock.dt)
        before = now
        still = still + 1 if moving is None else 0
    if moving is None:  # at rest (if only for the last steps waited: at rest all the same)
        return steps, None
    block, speed, turn = moving
    return steps, (
        f"the blocks were not at rest {most_seconds:g} s after the assembly ended: block "
        f"{block} moved at {speed * 1000:.0f} mm/s, turning {math.degrees(turn):.0f} deg/s"
    )


def _poses(cell: Cell) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each block's position and orientation (quaternion) now."""
    out = {}
    for block in cell.blocks:
        position, orientation = cell.client.getBasePositionAndOrientation(cell.block_body(block))
        out[block] = np.asarray(position), np.asarray(orientation)
    return out


def _fastest(before, after, dt: float) -> tuple[str, float, float] | None:
    """The first block that moved faster than `REST_SPEED` or turned faster than `REST_TURN`
    between two `_poses` taken `dt` apart, with its speed (m/s) and turn rate (rad/s); None
    when none did (a block added or taken away between them is not judged)."""
    for block, (position, orientation) in after.items():
        if block not in before:
            continue
        start, turned = before[block]
        speed = float(np.linalg.norm(position - start)) / dt
        cosine = min(1.0, abs(float(np.dot(orientation, turned))))
        turn = 2.0 * math.acos(cosine) / dt
        if speed > REST_SPEED or turn > REST_TURN:
            return block, speed, turn
    return None


def verify(
    cell: Cell, structure: Structure, layout: CellLayout, tolerances: Tolerances
) -> tuple[BlockCheck, ...]:
    """Check every slot of `structure`, placed by `layout`, against the block nearest to it,
    each block counted once, within `tolerances`.

    Blocks of one size are interchangeable, so a slot is judged by whichever block of its size
    ended up closest (pairs taken in order of distance), not by the id a plan gave it: the
    vision source's ids name detections, not simulator bodies.
    """
    states = {b: cell.block_state(b) for b in cell.blocks}
    slots, blocks = structure.slots, list(states)
    targets = [layout.slot_pose(s) for s in slots]
    distance = np.array(
        [
            [
                math.dist(states[b][0].position, target.position)
                if cell.blocks[b] == slot.block
                else math.inf
                for b in blocks
            ]
            for slot, target in zip(slots, targets, strict=True)
        ]
    )
    checks = {}
    for slot, target, index in zip(slots, targets, greedy_match(distance), strict=True):
        if index >= 0:
            actual, tilt = states[blocks[index]]
            checks[slot.id] = check_block(
                slot.id, blocks[index], actual, tilt, target, slot.block, tolerances
            )
    return tuple(checks[s] for s in structure.ids if s in checks)


def slot_ok(
    cell: Cell, structure: Structure, layout: CellLayout, tolerances: Tolerances, slot_id: str
) -> bool:
    """The truth's verdict on one slot now (as `verify` would judge it)."""
    return any(c.slot == slot_id and c.ok for c in verify(cell, structure, layout, tolerances))


def in_place(
    cell: Cell, structure: Structure, layout: CellLayout, tolerances: Tolerances
) -> dict[str, str]:
    """Each block standing in a slot within tolerance now, with its slot (as `verify` judges)."""
    return {c.block: c.slot for c in verify(cell, structure, layout, tolerances) if c.ok}


#: a body counts as in a slot, or on the block in it, where its footprint shares this much
#: (m²) with the slot's and its height range reaches into the slot's, or onto its top ...
INTRUDES_AREA = 25e-6
#: ... within this much (m): a block resting on the slot's block reaches its top
INTRUDES_REACH = 0.003
#: a block this many tolerances or less off a slot's place is that slot's block, out of place
NEAR_SLOT = 2


def slot_trouble(
    cell: Cell,
    structure: Structure,
    layout: CellLayout,
    tolerances: Tolerances,
    slot_id: str,
    filled: bool,
) -> str | None:
    """What the truth finds wrong at one slot now, in words, or None: the robot's claim that
    something is wrong there, checked.

    `filled`: the claim is about a placed block (pushed, gone, covered, unlike what the robot
    believed), which is right when no block stands in the slot within tolerance; else it is
    about a slot the robot believes empty (something lies in it, stopped a block lowered
    into it), which is right when a block stands in it (one the robot lost track of). For
    either claim, a block standing in no slot within tolerance (knocked, fallen, added, set
    down wrong) that lies in the slot, or on the block in it, is something wrong there; not
    the block between the fingers (one the fingertips press on from above is no held
    block), nor the block of a slot that rests on this one a little off its own place
    (`NEAR_SLOT`: that slot's trouble, not this one's).
    """
    checks = verify(cell, structure, layout, tolerances)
    held = cell.between_fingers()
    own = next((c.block for c in checks if c.slot == slot_id and c.ok), None)
    if filled and own is None:
        return f"no block stands in slot {slot_id} within tolerance"
    if not filled and own is not None and own != held:
        return f"block {own} stands in slot {slot_id}"
    standing = {c.block for c in checks if c.ok}
    near = {  # the blocks a little off a slot's place (`NEAR_SLOT`): those slots' blocks
        c.block: c.slot
        for c in checks
        if c.position_error_m <= NEAR_SLOT * tolerances.position
        and c.yaw_error_deg <= NEAR_SLOT * tolerances.yaw_deg
    }
    slot = structure.slot(slot_id)
    target = layout.slot_pose(slot)
    footprint = _footprint(target, slot.block.size)
    above = {s for s, under in structure.supports.items() if slot_id in under}
    size = slot.block.size
    low, top_face = target.z - size[2] / 2, target.z + size[2] / 2
    for block, spec in _out_of_place(cell, standing, held):
        (_, _, bottom), (_, _, top) = cell.client.getAABB(cell.block_body(block))
        if bottom >= top_face + INTRUDES_REACH or top <= low + INTRUDES_REACH:
            continue
        if bottom >= top_face - INTRUDES_REACH and near.get(block) in above:
            continue  # on this block, about as a slot above puts it: that slot's trouble
        pose, _ = cell.block_state(block)
        shared = overlap_area(footprint, _footprint(pose, spec.size))
        if shared >= INTRUDES_AREA:
            return f"block {block} lies in slot {slot_id} or on its block ({shared * 1e6:.0f} mm²)"
    return None


def blocks_short(
    cell: Cell, structure: Structure, layout: CellLayout, tolerances: Tolerances
) -> str | None:
    """What the truth finds of the robot's claim that the cell holds too few blocks for the
    empty slots, in words, or None: for some block size, the slots with no block standing in
    them within tolerance outnumber the blocks of that size standing in none (held or
    loose, anywhere in the cell)."""
    standing = in_place(cell, structure, layout, tolerances)
    filled = set(standing.values())
    for size in dict.fromkeys(slot.block.size for slot in structure.slots):
        empty = sum(s.block.size == size and s.id not in filled for s in structure.slots)
        spare = sum(spec.size == size and b not in standing for b, spec in cell.blocks.items())
        if spare < empty:
            return f"{empty} slots need blocks of {size} and {spare} lie about"
    return None


#: a block lies at a point the robot saw something at where the point is this close (m) to
#: the block's box: the tolerance a placement is judged by, for a reading near an edge
SEEN_NEAR = 0.005


def lies_at(
    cell: Cell, structure: Structure, layout: CellLayout, tolerances: Tolerances, point
) -> str | None:
    """What the truth finds at a world point where the robot saw something lying that it
    believed nothing of (a surface higher than the build believed, a block on the build or
    in an empty slot), in words, or None: a block standing in no slot within tolerance, not
    the one between the fingers, whose box comes within `SEEN_NEAR` of the point."""
    standing = set(in_place(cell, structure, layout, tolerances))
    for block, spec in _out_of_place(cell, standing, cell.between_fingers()):
        position, orientation = cell.client.getBasePositionAndOrientation(cell.block_body(block))
        rotation = np.reshape(cell.client.getMatrixFromQuaternion(orientation), (3, 3))
        local = rotation.T @ (np.asarray(point, float) - np.asarray(position))
        outside = np.maximum(np.abs(local) - np.asarray(spec.size) / 2, 0.0)
        if float(np.linalg.norm(outside)) <= SEEN_NEAR:
            x, y, z = point
            return f"block {block} lies at ({x:.3f}, {y:.3f}, {z:.3f})"
    return None


def _out_of_place(cell: Cell, standing, held: str | None):
    """The blocks (id, size) standing in no slot within tolerance (`standing`: those that
    do), less the one between the fingers (`held`): what can be something wrong somewhere."""
    return [(b, spec) for b, spec in cell.blocks.items() if b not in standing and b != held]


def _footprint(pose: Pose, size) -> np.ndarray:
    return rectangle((pose.x, pose.y), (size[0] / 2, size[1] / 2), pose.yaw)
