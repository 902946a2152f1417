"""Pick and place as lists of waypoints: pure geometry, no backend calls.

A pick-and-place is: move above the block, open, descend, close, lift, move above the slot,
descend, open, retreat. Tool-point heights are relative to the block centre; the gripper yaw is
chosen modulo the block's symmetry so the wrist turns the short way.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from assemblyrl.types import BlockSpec, Pose, wrap_angle


class Action(Enum):
    MOVE = "move"
    GRIP = "grip"


@dataclass(frozen=True)
class Waypoint:
    """One high-level action.

    Attributes:
        action: MOVE (straight line to `pose` at `speed`) or GRIP (fingers to `width`).
        label: name in reports, e.g. ``"descend to block L1-a"``.
        pose: tool-point target for MOVE (gripper pointing down, turned by pose.yaw).
        speed: Cartesian speed for MOVE (m/s).
        width: finger opening for GRIP (m).
        min_hold: the opening under which no block is between the fingers (m): for a closing
            GRIP nothing was caught; for a MOVE that carries a block, it slipped out.
    """

    action: Action
    label: str
    pose: Pose | None = None
    speed: float = 0.0
    width: float = 0.0
    min_hold: float | None = None


@dataclass(frozen=True)
class SkillParams:
    """Speeds, heights and openings of pick and place (metres, m/s)."""

    travel_speed: float = 0.5
    approach_speed: float = 0.25
    approach_height: float = 0.05  # above the block top before descending
    # Tool point above the block centre when grasping: the fingertips reach 8.3 mm below the
    # tool point (the Panda's `fingertip_depth`), so they stay ~5 mm above a 15 mm block's
    # bottom face and clear what it rests on (structure validation refuses thinner blocks).
    grasp_above_center: float = 0.006
    place_clearance: float = 0.0005  # release the block resting on its support, not dropped
    pregrasp_margin: float = 0.02  # opening beyond the block width before grasping
    release_margin: float = 0.012  # opening beyond the block width to release (narrow gaps)
    retreat_height: float = 0.05
    # Tool yaws the wrist reaches with a margin (the Panda's last joint spans +-2.97 rad and
    # the tool's yaw is 0.785 - q7 when pointing down).
    yaw_range: tuple[float, float] = (-2.0, 3.55)


def grip_yaw(block_yaw: float, symmetry: float, reference: float = 0.0) -> float:
    """Gripper yaw that closes the fingers across the block, nearest to `reference`.

    The fingers close along the tool's y axis, so a tool yaw equal to the block's yaw grips the
    block across its width; any multiple of the block's symmetry gives the same grasp.
    """
    return reference + wrap_angle(block_yaw - reference, symmetry)


def grasp_yaws(
    block_yaw: float, slot_yaw: float, symmetry: float, yaw_range: tuple[float, float]
) -> tuple[float, float]:
    """Tool yaws for grasping a block and for releasing it in a slot.

    The yaw over a slot depends on the slot alone (its grip yaw nearest the middle of the
    wrist's range), so the arm leaves a slot the same way whichever block it put there. The
    grasp takes the block's symmetric twin nearest that yaw, so the wrist turns the short way
    in between, unless that twin lies outside the wrist's range; then it takes the other one.
    """
    low, high = yaw_range
    place_yaw = grip_yaw(slot_yaw, symmetry, reference=(low + high) / 2)
    pick_yaw = grip_yaw(block_yaw, symmetry, reference=place_yaw)
    while pick_yaw < low:
        pick_yaw += symmetry
    while pick_yaw > high:
        pick_yaw -= symmetry
    return pick_yaw, place_yaw


def grasp_variant(
    block_yaw: float, slot_yaw: float, symmetry: float, yaw_range: tuple[float, float]
) -> int:
    """Which of a block's symmetric grasps a carry to a slot uses, as a small integer."""
    pick_yaw, _ = grasp_yaws(block_yaw, slot_yaw, symmetry, yaw_range)
    return round((pick_yaw - grip_yaw(block_yaw, symmetry)) / symmetry)


def pick_place(
    block_id: str,
    start: Pose,
    slot_id: str,
    target: Pose,
    spec: BlockSpec,
    travel_z: float = 0.0,
    params: SkillParams | None = None,
) -> list[Waypoint]:
    """Waypoints carrying block `block_id` from `start` to `target` (block centres, world).

    Args:
        block_id: the block's id, for labels.
        start: where the block is (centre and yaw).
        slot_id: the slot's id, for labels.
        target: where the block's centre goes and its yaw.
        spec: the block's size, for heights and openings.
        travel_z: lowest tool height for moves above the cell (clears what is built).
        params: speeds, heights and openings.
    """
    q = params or SkillParams()
    half_height = spec.size[2] / 2
    width = min(spec.size[0], spec.size[1])
    symmetry = spec.yaw_symmetry
    pick_yaw, place_yaw = grasp_yaws(start.yaw, target.yaw, symmetry, q.yaw_range)

    def at(pose: Pose, dz: float, yaw: float) -> Pose:
        return Pose(pose.x, pose.y, pose.z + dz, yaw)

    above = half_height + q.approach_height
    pick_above = at(start, max(above, travel_z - start.z), pick_yaw)
    place_above = at(target, max(above, travel_z - target.z), place_yaw)
    grasp = at(start, q.grasp_above_center, pick_yaw)
    release = at(target, q.grasp_above_center + q.place_clearance, place_yaw)
    retreat = at(target, q.grasp_above_center + q.retreat_height, place_yaw)
    move, grip = Action.MOVE, Action.GRIP
    # Half the block's width: a held block keeps the fingers at its width, an empty grasp or a
    # block that slipped out lets them close to nothing.
    hold = width * 0.5
    carry = f"carry block {block_id} above slot {slot_id}"
    lower = f"lower block {block_id} into slot {slot_id}"
    return [
        Waypoint(move, f"move above block {block_id}", pick_above, q.travel_speed),
        Waypoint(grip, f"open for block {block_id}", width=width + q.pregrasp_margin),
        Waypoint(move, f"descend to block {block_id}", grasp, q.approach_speed),
        Waypoint(grip, f"grasp block {block_id}", width=0.0, min_hold=hold),
        Waypoint(move, f"lift block {block_id}", pick_above, q.approach_speed, min_hold=hold),
        Waypoint(move, carry, place_above, q.travel_speed, min_hold=hold),
        Waypoint(move, lower, release, q.approach_speed, min_hold=hold),
        Waypoint(grip, f"release block {block_id}", width=width + q.release_margin),
        Waypoint(move, f"retreat from slot {slot_id}", retreat, q.approach_speed),
    ]
