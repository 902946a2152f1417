"""The robot's verdict on a block it placed, from what its inspection saw."""

from __future__ import annotations

import math

from assemblyrl.judging import judge
from assemblyrl.perception import Inspection
from assemblyrl.tasks import Tolerances
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.vision.depth import TopEstimate

TARGET = Pose(-0.2, 0.15, 0.0075, 0.0)
SPEC = BlockSpec()


def seen(dx: float, tilt_deg: float = 0.0, footprint=(0.075, 0.025), hidden: float = 0.0):
    pose = Pose(TARGET.x + dx, TARGET.y, TARGET.z, TARGET.yaw)
    estimate = TopEstimate(pose, math.radians(tilt_deg), footprint, 500, False)
    return Inspection(estimate, hidden=hidden)


def verdict(inspection: Inspection):
    return judge("C3-2", "D1", inspection, TARGET, SPEC, Tolerances())


def test_a_block_in_place_seen_whole_is_ok_even_with_something_over_part_of_it():
    assert verdict(seen(0.002)).ok
    assert verdict(seen(0.002, hidden=0.3)).ok


def test_a_block_partly_hidden_by_one_resting_on_it_is_not_judged_knocked():
    # what shows of its top is 57 mm long and seen 18 mm off: with a quarter of it hidden by
    # something resting on it, the robot cannot tell where it is
    half_hidden = verdict(seen(0.018, footprint=(0.057, 0.025), hidden=0.25))
    assert not half_hidden.ok and half_hidden.hidden
    assert half_hidden.reason == "slot C3-2: something rests on block D1, hiding 25% of its top"
    # with a sliver hidden, or none, it is out of place
    off = verdict(seen(0.018, footprint=(0.057, 0.025), hidden=0.05))
    assert not off.ok and not off.hidden and "ended 18.0 mm from its slot" in off.reason
    # no top face at all, most of it hidden: hidden too
    covered = verdict(Inspection(None, hidden=0.9))
    assert covered.hidden and not covered.ok
    assert not verdict(Inspection(None)).hidden


def test_a_tilted_block_is_knocked_even_where_it_rises_over_its_own_footprint():
    tilted = verdict(seen(0.011, tilt_deg=60.0, hidden=0.11))
    assert not tilted.ok and not tilted.hidden and "not standing" in tilted.reason
