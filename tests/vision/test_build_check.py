"""The build held against what the robot believes of it (`vision.build_check.unlike`), on
height maps seen from above: the wall's slots, and the blocks as they truly lie."""

from __future__ import annotations

import math

import numpy as np
import pytest

from assemblyrl.structures import get_builtin
from assemblyrl.types import Pose
from assemblyrl.vision.build_check import MIN_AREA, unlike

WALL = get_builtin("wall")
#: 1 mm a point: a pixel covers 1 mm² when (eye_z - z) / focal_px is 1 mm
STEP = 0.001


def height_map(blocks, noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """World points of the table and `blocks` (pose, size) seen straight from above, with
    Gaussian depth noise of `noise` (m)."""
    xs = np.arange(-0.16, 0.16, STEP)
    x, y = np.meshgrid(xs, np.arange(-0.08, 0.08, STEP))
    z = np.zeros_like(x)
    for pose, spec in blocks:
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        along, across = c * (x - pose.x) + s * (y - pose.y), -s * (x - pose.x) + c * (y - pose.y)
        inside = (np.abs(along) <= spec.size[0] / 2) & (np.abs(across) <= spec.size[1] / 2)
        z = np.where(inside, np.maximum(z, pose.z + spec.size[2] / 2), z)
    z += np.random.default_rng(seed).normal(0.0, noise, z.shape)
    return np.stack([x, y, z], axis=-1)


def wall(**moved) -> dict:
    """The wall's slots (slot -> pose, size), each at its place or as `moved` says."""
    out = {}
    for slot in WALL.slots:
        x, y, z = slot.position
        out[slot.id] = (moved.get(slot.id.replace("-", "_"), Pose(x, y, z, slot.yaw)), slot.block)
    return out


def check(truth: dict, believed: dict, noise: float = 0.001, **kwargs):
    # the eye 1 m up and a focal length of 1000 px: a pixel is 1 mm² of the table
    return unlike(height_map(truth.values(), noise), believed, eye_z=1.0, focal_px=1000.0, **kwargs)


def test_a_build_as_believed_shows_nothing_unlike_it_through_sensor_noise():
    # each block believed where its last look put it: within the tolerance of its slot
    rng = np.random.default_rng(3)
    truth = wall()
    believed = {
        s: (Pose(p.x + rng.uniform(-2e-3, 2e-3), p.y + rng.uniform(-2e-3, 2e-3), p.z, p.yaw), b)
        for s, (p, b) in truth.items()
    }
    assert check(truth, believed) == []


def test_a_covered_block_turned_under_others_is_told_by_the_corners_that_stick_out():
    turned = Pose(0.0, 0.0, 0.0075, math.radians(20))
    found = check(wall(C1_2=turned), wall())
    assert found and found[0].slot == "C1-2" and found[0].higher
    assert sum(u.area for u in found if u.slot == "C1-2") >= MIN_AREA


def test_a_covered_block_pushed_out_from_under_others_is_its_slots():
    pushed = Pose(0.0, 0.02, 0.0075, 0.0)
    found = check(wall(C1_2=pushed), wall())
    assert {u.slot for u in found} == {"C1-2"}


def test_a_block_taken_away_leaves_a_lower_surface_in_its_slot():
    truth = wall()
    del truth["C3-3"]
    found = check(truth, wall())
    assert [(u.slot, u.higher) for u in found] == [("C3-3", False)]


def test_a_block_resting_on_the_build_is_put_down_to_the_slot_under_it():
    truth = wall()
    truth["extra"] = (Pose(0.075, 0.0, 0.0525, 0.4), WALL.slots[0].block)
    found = check(truth, wall())
    assert found and found[0].slot == "C3-3" and found[0].higher
    assert found[0].z == pytest.approx(0.06, abs=0.002)


def test_what_stands_above_the_ceiling_is_no_part_of_the_build():
    truth = wall()
    truth["hand"] = (Pose(0.0, 0.0, 0.2, 0.0), WALL.slots[0].block)
    assert check(truth, wall(), ceiling=0.1) == []
    assert check(truth, wall()) != []


def test_a_turn_within_the_tolerance_and_stray_readings_are_nothing():
    truth = wall(C3_2=Pose(0.0, 0.0, 0.0375, math.radians(3)))
    points = height_map(truth.values(), 0.001)
    points[40, 100:103, 2] = 0.09  # three stray readings
    points[60:70, 60:70, 2] = np.nan  # a hole with no readings
    assert unlike(points, wall(), eye_z=1.0, focal_px=1000.0) == []


def test_nothing_believed_is_nothing_to_check():
    assert unlike(height_map([]), {}) == []


def test_a_covered_block_turned_15_degrees_shows_four_small_corners_that_count_together():
    turned = Pose(0.0, 0.0, 0.0075, math.radians(15))
    found = check(wall(C1_2=turned), wall())
    assert {u.slot for u in found} == {"C1-2"}
    assert all(u.area < MIN_AREA for u in found) and len(found) >= 2


def test_the_table_under_a_bridge_seen_from_aside_is_nothing_but_a_missing_pillar_is_found():
    from assemblyrl.types import BlockSpec

    cube, plank = BlockSpec((0.04, 0.04, 0.04)), BlockSpec((0.15, 0.03, 0.015))
    bridge = {
        "left": (Pose(-0.055, 0.0, 0.02, 0.0), cube),
        "right": (Pose(0.055, 0.0, 0.02, 0.0), cube),
        "plank": (Pose(0.0, 0.0, 0.0475, 0.0), plank),
    }
    # from aside the camera sees the table under the span, 35 mm either side of the middle
    seen = height_map(bridge.values(), 0.001)
    span = (np.abs(seen[..., 0]) < 0.03) & (np.abs(seen[..., 1]) < 0.015)
    seen[..., 2] = np.where(span, 0.0, seen[..., 2])
    assert unlike(seen, bridge, eye_z=1.0, focal_px=1000.0) == []
    # the table where the left pillar is believed, under the plank's end: that pillar is gone
    gone = (np.abs(seen[..., 0] + 0.055) < 0.015) & (np.abs(seen[..., 1]) < 0.015)
    seen[..., 2] = np.where(gone, 0.0, seen[..., 2])
    found = unlike(seen, bridge, eye_z=1.0, focal_px=1000.0)
    assert [(u.slot, u.higher) for u in found] == [("left", False)]
