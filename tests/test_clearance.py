"""The gripper's clearance from the blocks the robot knows of: plan geometry only."""

from __future__ import annotations

import math

import pytest

from assemblyrl.clearance import (
    FINGER_ROOM,
    REACH_CLEARANCE,
    fingers_clear,
    footprint_gap,
    gap,
    reach_height,
)
from assemblyrl.structures.spec import Hand
from assemblyrl.types import BlockSpec, Pose

JENGA = BlockSpec()  # 75 x 25 x 15 mm
CUBE = BlockSpec(size=(0.04, 0.04, 0.04))
PANDA = Hand(0.08, 0.3, 0.0083, 0.0011, 0.0162, 0.32, 0.022)
DEPTH = PANDA.fingertip_depth


def flat(x: float, y: float, spec: BlockSpec = JENGA, yaw: float = 0.0, z0: float = 0.0):
    return (Pose(x, y, z0 + spec.size[2] / 2, yaw), spec)


def test_gap_is_zero_inside_a_footprint_and_the_distance_outside():
    pose, spec = flat(0.0, 0.0)
    assert gap((0.01, 0.005), pose, spec) == 0.0
    assert gap((0.0375 + 0.01, 0.0), pose, spec) == pytest.approx(0.01)
    assert gap((0.0375 + 0.03, 0.0125 + 0.04), pose, spec) == pytest.approx(0.05)
    turned = (Pose(0.0, 0.0, 0.0075, math.pi / 2), spec)  # now 75 mm along y
    assert gap((0.0, 0.0375 + 0.01), *turned) == pytest.approx(0.01)


def test_flat_blocks_of_one_height_in_the_way_raise_no_travel():
    # fingertips 8.3 mm below the tool clear a 15 mm block by 5 mm from 28.3 mm: below the
    # 30 mm the skill's pick approach has anyway
    start, target = Pose(-0.1, 0.15, 0.07, 0.0), Pose(-0.2, -0.2, 0.03, 0.0)
    others = [flat(-0.15, -0.03), flat(-0.2, -0.15)]
    height = reach_height(start, target, others, DEPTH)
    assert height == pytest.approx(0.015 + DEPTH + REACH_CLEARANCE) and height < 0.03


def test_a_tall_block_on_the_way_raises_the_travels_end_over_it():
    start, target = Pose(-0.15, 0.15, 0.041, 0.0), Pose(-0.128, -0.204, 0.03, 0.0)
    cube = flat(-0.119, -0.106, CUBE)  # on the straight way, 10 cm before the target
    assert reach_height(start, target, [cube], DEPTH) == pytest.approx(
        0.04 + DEPTH + REACH_CLEARANCE
    )
    aside = flat(0.05, -0.106, CUBE)  # 15 cm to the side of the way
    assert reach_height(start, target, [aside], DEPTH) == 0.0


def test_the_build_the_travel_starts_over_counts_only_where_the_target_is_near_it():
    wall = [flat(-0.2 + 0.08 * i, 0.15, z0=0.015 * c) for i in range(3) for c in range(3)]
    top = 0.045
    over = Pose(-0.12, 0.15, top + 0.025 + 0.006, 0.0)  # the retreat, clear of the wall's top
    far = Pose(-0.2, -0.2, 0.03, 0.0)  # in the pick area
    assert reach_height(over, far, wall, DEPTH) == 0.0
    beside = Pose(-0.147, 0.09, 0.03, 0.0)  # a block dropped 6 cm from the wall's middle
    assert reach_height(over, beside, wall, DEPTH) == pytest.approx(top + DEPTH + REACH_CLEARANCE)
    low = Pose(-0.12, 0.15, 0.03, 0.0)  # a start that does not clear the wall's top
    assert reach_height(low, far, wall, DEPTH) == pytest.approx(top + DEPTH + REACH_CLEARANCE)


def test_fingers_beside_a_block_along_the_line_they_close_on_are_not_clear():
    # a grasp across a block lying along x: the fingers close along y, 18.5 mm each side
    grasp = Pose(-0.2, 0.1, 0.0135, 0.0)
    opening = 0.025 + 0.012
    assert fingers_clear(grasp, opening, PANDA, [])
    wall = flat(-0.2, 0.1 + 0.0125 + 0.007 + 0.0125)  # a block 7 mm beyond its side
    assert not fingers_clear(grasp, opening, PANDA, [wall])
    # far enough: the finger (16 mm thick at the tip, thicker higher up) and the room fit
    thick = PANDA.thickness(0.015 - (grasp.z - DEPTH))
    clear_at = opening / 2 - PANDA.finger_inset + thick + FINGER_ROOM + 0.0125 + 0.001
    assert fingers_clear(grasp, opening, PANDA, [flat(-0.2, 0.1 + clear_at)])
    # beside a grasp one course up, a block on the table is under the fingertips: no obstacle
    up = Pose(grasp.x, grasp.y, grasp.z + 0.015, grasp.yaw)
    assert fingers_clear(up, opening, PANDA, [wall]) and not fingers_clear(
        up, opening, PANDA, [flat(-0.2, 0.132, z0=0.015)]
    )
    # nor is one beyond the block's end
    assert fingers_clear(grasp, opening, PANDA, [flat(-0.2 + 0.1, 0.1)])


def test_the_gap_between_footprints_is_zero_where_they_cross_and_the_distance_apart():
    lying = (Pose(0.0, 0.0, 0.0125, 0.0), BlockSpec((0.075, 0.015, 0.025)))
    across = flat(0.0, 0.0, yaw=math.pi / 2)  # a plus sign: no corner of either inside
    assert footprint_gap(lying, across) == 0.0
    beside = flat(0.0, 0.0075 + 0.0125 + 0.004)  # 4 mm beside its long side
    assert footprint_gap(lying, beside) == pytest.approx(0.004)
    assert footprint_gap(beside, lying) == pytest.approx(0.004)
