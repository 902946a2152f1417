"""Pick and place as lists of waypoints: pure geometry, no backend calls.

A pick-and-place is: open (while the arm travels), travel above the block, descend, close, lift,
travel above the slot, lower, open, retreat. Travels are free motion that blends with the
straight lines around them (the arm passes the points above the block and the slot moving);
the descents, the lift and the retreat are straight lines, where the fingers are near blocks.
Tool-point heights are relative to the block centre; the gripper yaw is chosen modulo the
block's symmetry so the wrist turns the short way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

from assemblyrl.types import BlockSpec, Pose, wrap_angle

if TYPE_CHECKING:  # structures imports this module
    from assemblyrl.structures.spec import Hand


class Action(Enum):
    MOVE = "move"
    GRIP = "grip"


class Motion(Enum):
    """How a MOVE gets to its pose."""

    TRAVEL = "travel"  # free motion through open space: any path, as fast as the arm allows
    LINE = "line"  # a straight tool-point line: near blocks, where the path matters


@dataclass(frozen=True)
class Waypoint:
    """One high-level action.

    Attributes:
        action: MOVE (to `pose`) or GRIP (fingers to `width`).
        label: name in reports, e.g. ``"descend to block L1-a"``.
        pose: tool-point target for MOVE (gripper pointing down, turned by pose.yaw).
        speed: Cartesian speed for MOVE under the constant profile (m/s); the time-optimal
            profile moves as fast as the arm's limits (times the speed scale) allow.
        width: finger opening for GRIP (m).
        min_hold: the opening under which no block is between the fingers (m): for a closing
            GRIP nothing was caught; for a MOVE that carries a block, it slipped out.
        motion: for MOVE, a free TRAVEL or a straight LINE.
        through: for MOVE, pass `pose` moving and blend into the next move, if one follows
            with nothing to wait for in between.
        wait: for GRIP, wait until the fingers are there; otherwise they move while the arm
            goes on, and the next straight line waits for them.
        pass_speed: for a TRAVEL that another travel follows: pass `pose` with the tool
            moving this fast (m/s) toward the next one instead of stopping there (0: stop).
        max_speed: for a LINE, the tool's top speed (m/s) under the time-optimal profile too
            (a push, which at the arm's full speed would fling the block); None: the limits'.
    """

    action: Action
    label: str
    pose: Pose | None = None
    speed: float = 0.0
    width: float = 0.0
    min_hold: float | None = None
    motion: Motion = Motion.LINE
    through: bool = False
    wait: bool = True
    pass_speed: float = 0.0
    max_speed: float | None = None


@dataclass(frozen=True)
class SkillParams:
    """Speeds, heights and openings of pick and place (metres, m/s)."""

    travel_speed: float = 0.5
    approach_speed: float = 0.25
    # the straight descents and lifts: the tool this far above the block top (and a carried
    # block's bottom this far above what it passes)
    approach_height: float = 0.015
    # Tool point above the block centre when grasping: the fingertips reach 8.3 mm below the
    # tool point (the Panda's `fingertip_depth`), so they stay ~5 mm above a 15 mm block's
    # bottom face and clear what it rests on (structure validation refuses thinner blocks).
    grasp_above_center: float = 0.006
    place_clearance: float = 0.0005  # release the block resting on its support, not dropped
    pregrasp_margin: float = 0.012  # opening beyond the block width before grasping
    # opening beyond the block width to release: 5 mm a side frees a block turned a few degrees
    # between the fingers (4 mm did not, once in 50 walls)
    release_margin: float = 0.010
    retreat_height: float = 0.015
    # Tool yaws, relative to the arm's heading, the wrist reaches with a margin (the Panda's
    # last joint spans +-2.90 rad and, pointing down, the tool's yaw is the heading + 0.785 -
    # q7).
    yaw_range: tuple[float, float] = (-2.0, 3.55)


def grip_yaw(block_yaw: float, symmetry: float, reference: float = 0.0) -> float:
    """Gripper yaw that closes the fingers across the block, nearest to `reference`.

    The fingers close along the tool's y axis, so a tool yaw equal to the block's yaw grips the
    block across its width; any multiple of the block's symmetry gives the same grasp.
    """
    return reference + wrap_angle(block_yaw - reference, symmetry)


def heading(base: tuple[float, ...] | None, pose: Pose) -> float:
    """Direction from the arm's base to `pose` about world z (0 without a base)."""
    if base is None:
        return 0.0
    return math.atan2(pose.y - base[1], pose.x - base[0])


def grasp_yaws(
    block_yaw: float,
    slot_yaw: float,
    symmetry: float,
    yaw_range: tuple[float, float],
    headings: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float]:
    """Tool yaws for grasping a block and for releasing it in a slot.

    Yaws are chosen relative to the arm's heading at each end (`headings`: from the base to
    the block and to the slot), since the wrist's last joint turns the tool relative to the
    arm, and the arm turns by the difference in heading on the way: `yaw_range` bounds
    the yaw relative to the heading. The yaw over a slot depends on the slot alone (its grip
    yaw nearest the middle of the range), so the arm leaves a slot the same way whichever
    block it put there. The grasp takes the block's symmetric twin nearest that (relative)
    yaw, so the wrist turns the short way in between, unless that twin lies outside the
    range; then it takes the other one.
    """
    low, high = yaw_range
    pick_heading, place_heading = headings
    # The slot's yaw fixes the line the fingers close along, as structure validation checked
    # it (their clearance to neighbours); turning by half a turn keeps that line.
    turn = max(symmetry, math.pi)
    place = grip_yaw(slot_yaw, symmetry, reference=(low + high) / 2) - place_heading
    while place < low:
        place += turn
    while place > high:
        place -= turn
    pick = grip_yaw(block_yaw - pick_heading, symmetry, reference=place)
    while pick < low:
        pick += symmetry
    while pick > high:
        pick -= symmetry
    return pick + pick_heading, place + place_heading


def grasp_variant(
    block: Pose,
    slot: Pose,
    symmetry: float,
    yaw_range: tuple[float, float],
    base: tuple[float, ...] | None = None,
) -> int:
    """Which of a block's symmetric grasps a carry to a slot uses, as a small integer."""
    headings = (heading(base, block), heading(base, slot))
    pick_yaw, _ = grasp_yaws(block.yaw, slot.yaw, symmetry, yaw_range, headings)
    return round((pick_yaw - grip_yaw(block.yaw, symmetry)) / symmetry)


def pick_height(specs: Sequence[BlockSpec], params: SkillParams | None = None) -> float:
    """Lowest tool height over the pick area at which a carried block's bottom clears the
    tallest loose block by the approach height (the tallest carried block, held as grasped)."""
    q = params or SkillParams()
    tallest = max(spec.size[2] for spec in specs)
    return tallest + q.approach_height + q.grasp_above_center + tallest / 2


#: how the release of a block into its slot is labelled: "release block B1" (fault injection
#: tells a placement from a block let go elsewhere by it)
RELEASE = "release block"
#: the label of the rise from a slot after the release (a glance at the block ends it)
RETREAT = "retreat from slot"


def pick_place(
    block_id: str,
    start: Pose,
    slot_id: str,
    target: Pose,
    spec: BlockSpec,
    travel_z: float = 0.0,
    params: SkillParams | None = None,
    base: tuple[float, ...] | None = None,
    pick_z: float = 0.0,
    grasp_offset: float = 0.0,
    reach_z: float = 0.0,
    hang: float = 0.0,
) -> list[Waypoint]:
    """Waypoints carrying block `block_id` from `start` to `target` (block centres, world).

    Args:
        block_id: the block's id, for labels.
        start: where the block is (centre and yaw).
        slot_id: the slot's id, for labels.
        target: where the block's centre goes and its yaw.
        spec: the block's size, for heights and openings.
        travel_z: lowest tool height above the build area (clears what is built); the
            travel to a slot ends there, coming down.
        pick_z: lowest tool height above the pick area (clears the loose blocks, with the
            one carried); the lift from a block ends there, going up.
        params: speeds, heights and openings.
        base: where the arm's base stands (world), so yaws are chosen relative to the arm.
        grasp_offset: grip the block this far (m) along its long axis from its centre (the
            fingers clear of something beside one end); it is placed centred all the same.
        reach_z: lowest tool height the empty fingers' travel to the block ends at (clears
            what stands near the way there); the straight descent to the grasp starts there.
        hang: how far the held block may hang below where the grasp put it (`Hand.hang`):
            the lowering into the slot stops that much higher, so that its lowest edge does
            not press on the blocks under it.
    """
    q = params or SkillParams()
    half_height = spec.size[2] / 2
    width = min(spec.size[0], spec.size[1])
    symmetry = spec.yaw_symmetry
    headings = (heading(base, start), heading(base, target))
    pick_yaw, place_yaw = grasp_yaws(start.yaw, target.yaw, symmetry, q.yaw_range, headings)

    # the tool over the grip point; the held block's centre keeps its place in the tool frame,
    # so over the slot the tool is as far from the centre, turned with the wrist
    turn = place_yaw + start.yaw - pick_yaw
    pick_shift = (grasp_offset * math.cos(start.yaw), grasp_offset * math.sin(start.yaw))
    place_shift = (grasp_offset * math.cos(turn), grasp_offset * math.sin(turn))

    def at_pick(dz: float) -> Pose:
        return Pose(start.x + pick_shift[0], start.y + pick_shift[1], start.z + dz, pick_yaw)

    def at_place(dz: float) -> Pose:
        x, y = target.x + place_shift[0], target.y + place_shift[1]
        return Pose(x, y, target.z + dz, place_yaw)

    above = half_height + q.approach_height
    # empty fingers come down from just above the block; a carried block is lifted clear of
    # the other loose blocks
    pick_approach = at_pick(max(above, reach_z - start.z))
    pick_above = at_pick(max(above, pick_z - start.z))
    place_above = at_place(max(above, travel_z - target.z))
    grasp = at_pick(q.grasp_above_center)
    release = at_place(q.grasp_above_center + q.place_clearance + hang)
    retreat = at_place(q.grasp_above_center + q.retreat_height)
    move, grip, travel, line = Action.MOVE, Action.GRIP, Motion.TRAVEL, Motion.LINE
    # Half the block's width: a held block keeps the fingers at its width, an empty grasp or a
    # block that slipped out lets them close to nothing.
    hold = width * 0.5
    carry = f"carry block {block_id} above slot {slot_id}"
    lower = f"lower block {block_id} into slot {slot_id}"
    return [
        Waypoint(grip, f"open for block {block_id}", width=width + q.pregrasp_margin, wait=False),
        Waypoint(
            move,
            f"move above block {block_id}",
            pick_approach,
            q.travel_speed,
            motion=travel,
            through=True,
        ),
        Waypoint(move, f"descend to block {block_id}", grasp, q.approach_speed, motion=line),
        Waypoint(grip, f"grasp block {block_id}", width=0.0, min_hold=hold),
        Waypoint(
            move,
            f"lift block {block_id}",
            pick_above,
            q.approach_speed,
            min_hold=hold,
            motion=line,
            through=True,
        ),
        Waypoint(
            move, carry, place_above, q.travel_speed, min_hold=hold, motion=travel, through=True
        ),
        Waypoint(move, lower, release, q.approach_speed, min_hold=hold, motion=line),
        Waypoint(grip, f"{RELEASE} {block_id}", width=width + q.release_margin),
        Waypoint(
            move,
            f"{RETREAT} {slot_id}",
            retreat,
            q.approach_speed,
            motion=line,
            through=True,
        ),
    ]


#: pushing a block over: the closed fingers start this far (m) from the face they push, ...
PUSH_CLEARANCE = 0.02
#: ... push at this fraction of the block's standing height, ...
PUSH_HEIGHT = 0.75
#: ... and go this far (m) past the block's middle (it tips long before)
PUSH_THROUGH = 0.02
#: ... at this top speed (m/s): at the arm's full speed the block is flung and tumbles on
PUSH_SPEED = 0.05


def tip_over(
    block_id: str,
    lying: Pose,
    spec: BlockSpec,
    side: int,
    fingertip_depth: float,
    clear_z: float,
    params: SkillParams | None = None,
) -> list[Waypoint]:
    """Waypoints that push a block lying on its side over onto its broad face.

    A block on its side (its width standing up) cannot be grasped across its width from above;
    closed fingers come down beside it (`push_start`) and push its upper part across, so it
    tips over onto a broad face and can be picked.

    Args:
        block_id: for labels.
        lying: where it lies: its centre and its long axis's yaw.
        spec: its size (its width is its height as it lies, its height its thickness).
        side: +1 or -1: which side of it the fingers come down on (see `push_start`).
        fingertip_depth: how far the fingertips reach below the tool point.
        clear_z: a tool height that clears everything around (the travels' height).
        params: speeds.
    """
    q = params or SkillParams()
    _, width, height = spec.size
    across = _across(lying, side)
    # the fingers close along the tool's y axis: turn it along the block's length
    yaw = wrap_angle(lying.yaw + math.pi / 2, math.pi)
    tool_z = PUSH_HEIGHT * width + fingertip_depth
    start = -(height / 2 + PUSH_CLEARANCE)
    end = PUSH_THROUGH

    def at(offset: float, z: float) -> Pose:
        return Pose(lying.x + offset * across[0], lying.y + offset * across[1], z, yaw)

    move, travel = Action.MOVE, Motion.TRAVEL
    return [
        Waypoint(Action.GRIP, f"close to push block {block_id}", width=0.0),
        Waypoint(
            move, f"move beside block {block_id}", at(start, clear_z), q.travel_speed, motion=travel
        ),
        Waypoint(move, f"come down beside block {block_id}", at(start, tool_z), q.approach_speed),
        Waypoint(
            move,
            f"push block {block_id} over",
            at(end, tool_z),
            q.approach_speed,
            max_speed=PUSH_SPEED,
        ),
        Waypoint(move, f"rise from block {block_id}", at(end, clear_z), q.approach_speed),
    ]


def _across(lying: Pose, side: int) -> tuple[float, float]:
    """The push's direction: across the lying block's length, from `side` to the other (side
    +1 is the block's (-sin, cos) side, so +1 pushes toward (sin, -cos))."""
    c, s = math.cos(lying.yaw), math.sin(lying.yaw)
    return (side * s, -side * c)


def push_start(lying: Pose, spec: BlockSpec, side: int) -> tuple[float, float]:
    """Where (x, y) the closed fingers come down to push a lying block over from `side`."""
    across = _across(lying, side)
    start = -(spec.size[2] / 2 + PUSH_CLEARANCE)
    return (lying.x + start * across[0], lying.y + start * across[1])


#: sliding a block on its side along its length: the closed fingers come down this far (m)
#: beyond its end, ...
SLIDE_CLEARANCE = 0.01
#: ... push at this fraction of its standing height (low: it slides rather than tips) ...
SLIDE_HEIGHT = 0.5
#: ... at most this fast (m/s)
SLIDE_SPEED = 0.05


def slide_along(
    block_id: str,
    lying: Pose,
    spec: BlockSpec,
    direction: int,
    distance: float,
    away: tuple[float, float],
    hand: Hand,
    clear_z: float,
    on_side: bool = True,
    params: SkillParams | None = None,
) -> list[Waypoint]:
    """Waypoints that slide a block along its length, pushing its end face with the closed
    fingers: for a block against the build with no room beside it for the fingers to grip
    it (or, on its side, to push it over), which it slides clear of.

    Args:
        block_id: for labels.
        lying: where it lies: its centre and its long axis's yaw.
        spec: its size.
        direction: +1 or -1: which way along its long axis (the yaw's direction or the other).
        distance: how far (m) the block goes.
        away: unit vector (x, y) across the block, away from what it lies against: where the
            closed fingers are wider than the block, they overhang its end that way only.
        hand: the gripper's fingers (their size).
        clear_z: a tool height that clears everything around (the travels' height).
        on_side: it lies on a side (its width standing up), else flat.
        params: speeds.
    """
    q = params or SkillParams()
    length, thick, stand = slide_shape(spec, on_side)
    axis = (direction * math.cos(lying.yaw), direction * math.sin(lying.yaw))
    # the fingers close along the tool's y axis: turn it along the block's length, so the
    # fingers' narrow side (their width) pushes the end face
    yaw = wrap_angle(lying.yaw + math.pi / 2, math.pi)
    # each finger, along the block's length, where it meets the block's top edge
    closed = hand.thickness((1 - SLIDE_HEIGHT) * stand)
    start = -(length / 2 + closed + SLIDE_CLEARANCE)
    aside = max(0.0, (hand.finger_width - thick) / 2)  # the fingers' overhang: all away
    tool_z = SLIDE_HEIGHT * stand + hand.fingertip_depth
    end = start + SLIDE_CLEARANCE + distance  # the fingers reach the block, then push it on

    def at(along: float, z: float) -> Pose:
        x = lying.x + along * axis[0] + aside * away[0]
        y = lying.y + along * axis[1] + aside * away[1]
        return Pose(x, y, z, yaw)

    move, travel = Action.MOVE, Motion.TRAVEL
    push = f"slide block {block_id} along"
    return [
        Waypoint(Action.GRIP, f"close to slide block {block_id}", width=0.0),
        Waypoint(
            move, f"move beyond block {block_id}", at(start, clear_z), q.travel_speed, motion=travel
        ),
        Waypoint(move, f"come down beyond block {block_id}", at(start, tool_z), q.approach_speed),
        Waypoint(move, push, at(end, tool_z), q.approach_speed, max_speed=SLIDE_SPEED),
        Waypoint(move, f"rise from block {block_id}", at(end, clear_z), q.approach_speed),
    ]


def slide_shape(spec: BlockSpec, on_side: bool) -> tuple[float, float, float]:
    """A block's (length, thickness across it, standing height) as it lies: on a side, or
    flat."""
    length, width, height = max(spec.size[:2]), min(spec.size[:2]), spec.size[2]
    return (length, height, width) if on_side else (length, width, height)


def tipped_pose(lying: Pose, spec: BlockSpec, side: int) -> Pose:
    """Where a block lying on its side lands, flat, pushed over from `side`: it turns about
    its far bottom edge, so its centre moves half its thickness and half its width across."""
    across = _across(lying, side)
    shift = spec.size[2] / 2 + min(spec.size[:2]) / 2
    return Pose(
        lying.x + shift * across[0], lying.y + shift * across[1], spec.size[2] / 2, lying.yaw
    )


#: a block set down is let go with its lowest point this far (m) above the table
SET_DOWN_DROP = 0.003


def set_down(
    block_id: str,
    where: Pose,
    grip_width: float,
    grasp_z: float,
    below_tool: float,
    spot: tuple[float, float],
    clear_z: float,
    params: SkillParams | None = None,
) -> list[Waypoint]:
    """Waypoints that pick a block up where it lies awkwardly and let it go low over `spot`.

    For a block that leans (gripped across its width: its side faces stay upright when it
    leans on an end) it lands on its broad face; for one on its side with no room to push it
    over (gripped across its thickness) it lands on its side again, where there is room.

    Args:
        block_id: for labels.
        where: the block's centre (x, y) and the yaw of its long axis.
        grip_width: the block's extent between the fingers (m).
        grasp_z: the tool's height for the grasp.
        below_tool: how far the held block's lowest point is below the tool point (m).
        spot: where (x, y) to set it down, clear of other blocks.
        clear_z: a tool height that clears everything around (the travels' height).
        params: openings.
    """
    q = params or SkillParams()
    yaw = grip_yaw(where.yaw, math.pi)
    above = max(clear_z, grasp_z + q.approach_height)
    hold = grip_width * 0.5
    move, grip, travel, line = Action.MOVE, Action.GRIP, Motion.TRAVEL, Motion.LINE

    def at(xy: tuple[float, float], z: float) -> Pose:
        return Pose(xy[0], xy[1], z, yaw)

    here = (where.x, where.y)
    return [
        Waypoint(grip, f"open for block {block_id}", width=grip_width + q.pregrasp_margin),
        Waypoint(move, f"move above block {block_id}", at(here, above), motion=travel),
        Waypoint(move, f"descend to block {block_id}", at(here, grasp_z), motion=line),
        Waypoint(grip, f"grasp block {block_id}", width=0.0, min_hold=hold),
        *put_down(block_id, at(here, grasp_z), grip_width, below_tool, spot, clear_z, q),
    ]


def put_down(
    block_id: str,
    start: Pose,
    grip_width: float,
    below_tool: float,
    spot: tuple[float, float],
    clear_z: float,
    params: SkillParams | None = None,
) -> list[Waypoint]:
    """Waypoints that take a block held across `grip_width`, the tool at `start`, up and over
    to `spot`, and let it go low there (`below_tool`: how far its lowest point is below the
    tool point); the tool keeps its yaw. `set_down`'s second half, and the way a block whose
    slot turned out to be taken is put aside."""
    q = params or SkillParams()
    above = max(clear_z, start.z + q.approach_height)
    release_z = below_tool + SET_DOWN_DROP
    hold = grip_width * 0.5
    move, grip, travel, line = Action.MOVE, Action.GRIP, Motion.TRAVEL, Motion.LINE

    def at(xy: tuple[float, float], z: float) -> Pose:
        return Pose(xy[0], xy[1], z, start.yaw)

    here = (start.x, start.y)
    return [
        Waypoint(move, f"lift block {block_id}", at(here, above), min_hold=hold, motion=line),
        Waypoint(
            move, f"carry block {block_id} aside", at(spot, above), min_hold=hold, motion=travel
        ),
        Waypoint(move, f"lower block {block_id}", at(spot, release_z), min_hold=hold, motion=line),
        Waypoint(grip, f"let go of block {block_id}", width=grip_width + q.release_margin),
        Waypoint(move, f"rise from block {block_id}", at(spot, above), motion=line),
    ]
