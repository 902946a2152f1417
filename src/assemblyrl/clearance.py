"""Where the gripper may go near the blocks the robot knows of: pure plan geometry.

The closed loop picks blocks wherever they lie, and a block dropped beside the build or a
tall block in the pick area stands in the way of moves that are free elsewhere. These checks
use only what the robot believes (block poses and sizes, the gripper's `Hand`), never the
simulator:

* `gap`: how far a point is from a block's footprint, in plan;
* `reach_height`: how high the empty fingers' travel to a block must end so their tips pass
  over every known block near the way (the descent to the grasp is then a straight line);
* `fingers_clear`: whether the open fingers, coming straight down to a grasp, miss every
  known block beside it.

Obstacles are ``(pose, spec)`` pairs of blocks lying flat: the pose is the block's centre.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from assemblyrl.structures.geometry import overlap_area, rectangle  # overlap_area: its home
from assemblyrl.structures.spec import Hand
from assemblyrl.types import BlockSpec, Pose

Obstacle = tuple[Pose, BlockSpec]

#: the fingertips pass this far (m) above a known block's top (a travel may sag 3 mm below
#: its lower end, and the top of a block seen by vision is good to about a millimetre)
REACH_CLEARANCE = 0.005
#: a block counts as near the travel's way within this (m) of the straight line there, in
#: plan: the open fingers reach about 3 cm to either side of the tool point, and a joint-space
#: path strays a few centimetres from the straight line
REACH_CORRIDOR = 0.06
#: the travel's way is checked at points this far (m) apart
REACH_STEP = 0.005
#: the open fingers coming down to a grasp keep this far (m) from every known block beside it:
#: none, as each finger is modelled as the box that bounds it from outside, as thick as it is
#: at the neighbour's top (the tower's fingers pass a placed neighbour by under 1 mm so
#: modelled, as structure validation allows; a 3 mm margin called every block between its
#: neighbours ungraspable)
FINGER_ROOM = 0.0


def gap(point: Sequence[float], pose: Pose, spec: BlockSpec) -> float:
    """Distance (m) in plan from `point` (x, y) to the footprint of a block at `pose`; 0
    inside it."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = point[0] - pose.x, point[1] - pose.y
    along = max(0.0, abs(c * dx + s * dy) - spec.size[0] / 2)
    across = max(0.0, abs(-s * dx + c * dy) - spec.size[1] / 2)
    return math.hypot(along, across)


def corners(pose: Pose, spec: BlockSpec, grow: float = 0.0) -> np.ndarray:
    """A block's footprint corners (4 x 2), grown by `grow` (m) on every side."""
    return rectangle(pose.position[:2], np.asarray(spec.size[:2]) / 2 + grow, pose.yaw)


def footprint_gap(a: Obstacle, b: Obstacle) -> float:
    """Distance (m) in plan between two blocks' footprints; 0 where they overlap. (Between two
    convex shapes that do not overlap it is a corner of one's distance to the other.)"""
    ca, cb = corners(*a), corners(*b)
    if overlap_area(ca, cb) > 0.0:  # crossing, no corner inside
        return 0.0
    return min(min(gap(p, *b) for p in ca), min(gap(p, *a) for p in cb))


def top(pose: Pose, spec: BlockSpec) -> float:
    """The height of a flat block's top face."""
    return pose.z + spec.size[2] / 2


def reach_height(
    start: Pose, target: Pose, obstacles: Sequence[Obstacle], fingertip_depth: float
) -> float:
    """The lowest tool height the empty fingers' free travel from `start` to above `target`
    may end at: their tips `REACH_CLEARANCE` above every known block within `REACH_CORRIDOR`
    of the straight way there, in plan (0 where none is in the way).

    A free travel keeps no lower than the lower of its two ends, less a few millimetres, so
    ending high enough over the target keeps the whole way clear. A block the travel starts
    over is left out if the start clears it already (the tool leaves a slot risen above the
    build, and a joint-space path leaves its start the way it is heading), unless it is near
    the target too: there the travel comes down.
    """
    a = np.asarray(start.position[:2], dtype=float)
    b = np.asarray(target.position[:2], dtype=float)
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / REACH_STEP) + 1)
    way = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    height = 0.0
    for pose, spec in obstacles:
        need = top(pose, spec) + fingertip_depth + REACH_CLEARANCE
        if need <= height:
            continue
        if min(gap(p, pose, spec) for p in way) >= REACH_CORRIDOR:
            continue
        near_start = gap(a, pose, spec) < REACH_CORRIDOR
        near_target = gap(b, pose, spec) < REACH_CORRIDOR
        if near_start and not near_target and start.z >= need:
            continue
        height = need
    return height


def finger_footprints(grasp: Pose, opening: float, hand: Hand, height: float) -> list[np.ndarray]:
    """The two open fingers' footprints with the tool at `grasp` (its yaw turning the line
    they close along), `opening` apart, each as thick as it is `height` above its tip."""
    thickness = hand.thickness(height)
    offset = opening / 2 - hand.finger_inset + thickness / 2
    across = np.array([-math.sin(grasp.yaw), math.cos(grasp.yaw)])  # the tool's y axis
    centre = np.asarray(grasp.position[:2], dtype=float)
    half = (hand.finger_width / 2, thickness / 2)
    return [rectangle(centre + side * offset * across, half, grasp.yaw) for side in (-1, 1)]


def fingers_clear(grasp: Pose, opening: float, hand: Hand, obstacles: Sequence[Obstacle]) -> bool:
    """Whether the fingers, open `opening` wide and coming straight down to the tool pose
    `grasp`, keep `FINGER_ROOM` from every known block whose top is above their tips."""
    tips = grasp.z - hand.fingertip_depth
    for pose, spec in obstacles:
        above = top(pose, spec) - tips
        if above <= 0.0:
            continue
        block = corners(pose, spec, FINGER_ROOM)
        if any(
            overlap_area(f, block) > 0.0 for f in finger_footprints(grasp, opening, hand, above)
        ):
            return False
    return True
