"""Travel heights clear what may already stand; grasp yaws are chosen relative to the arm."""

import math

import pytest

from assemblyrl.pipeline import travel_heights
from assemblyrl.sim.world import CellLayout
from assemblyrl.skills import SkillParams, grasp_yaws, heading
from assemblyrl.structures import resolve_structure
from assemblyrl.types import Pose


def test_a_slot_is_approached_above_every_block_that_may_stand_before_it():
    skills = SkillParams()
    heights = travel_heights(resolve_structure("tower"), CellLayout(), skills)
    hang = skills.grasp_above_center + 0.0075 + skills.approach_height
    # L1-a: only L1-b (15 mm high) may stand; L3-b: everything else, up to 45 mm
    assert heights["L1-a"] == pytest.approx(0.015 + hang)
    assert heights["L3-b"] == pytest.approx(0.045 + hang)
    # slots resting on L1-a cannot stand before it, whatever the plan
    assert heights["L1-a"] < heights["L2-a"] < heights["L3-a"]


def test_the_grasp_twin_is_the_one_nearest_the_release_relative_to_the_arm():
    base = (-0.6, 0.0)
    block, slot = Pose(-0.2, -0.4, 0.0075, 0.0), Pose(-0.2, 0.4, 0.0075, 0.0)
    headings = (heading(base, block), heading(base, slot))  # -45 and +45 degrees
    assert math.degrees(headings[1] - headings[0]) == pytest.approx(90.0)
    pick, place = grasp_yaws(block.yaw, slot.yaw, math.pi, SkillParams().yaw_range, headings)
    # the arm turns 90 degrees on the way, so the wrist turns least when the tool's yaw turns
    # with it: the block's twins are 0 and 180 degrees; relative to the arm they differ by 180
    relative_turn = (place - headings[1]) - (pick - headings[0])
    assert abs(relative_turn) <= math.pi / 2 + 1e-9
    # the release yaw keeps the closing line structure validation checked (slot yaw mod pi)
    assert math.remainder(place - slot.yaw, math.pi) == pytest.approx(0.0, abs=1e-9)
