import math

import pytest

from assemblyrl.skills import Action, Motion, SkillParams, grasp_yaws, grip_yaw, pick_place
from assemblyrl.types import BlockSpec, Pose

SPEC = BlockSpec()


START = Pose(-0.2, -0.2, 0.0075, 0.3)
TARGET = Pose(-0.2, 0.15, 0.0225, 1.2)


def waypoints(start=START, target=TARGET, **kw):
    return pick_place("B1", start, "L2-a", target, SPEC, **kw)


def test_sequence_is_the_papers_high_level_actions():
    labels = [w.label.split(" ")[0] for w in waypoints()]
    assert labels == [
        "open", "move", "descend", "grasp", "lift", "carry", "lower", "release", "retreat",
    ]  # fmt: skip
    actions = [w.action for w in waypoints()]
    assert actions.count(Action.GRIP) == 3
    assert all(w.pose is not None and w.speed > 0 for w in waypoints() if w.action is Action.MOVE)


def test_heights_are_relative_to_block_centres():
    params = SkillParams()
    w = waypoints()
    grasp, release = w[2].pose, w[6].pose
    assert grasp.z == pytest.approx(0.0075 + params.grasp_above_center)
    assert release.z == pytest.approx(0.0225 + params.grasp_above_center + params.place_clearance)
    assert (grasp.x, grasp.y) == (-0.2, -0.2)
    assert (release.x, release.y) == (-0.2, 0.15)
    # fingertips (11.4 mm below the tool point) stay above the block's bottom face
    assert release.z - 0.0114 > 0.0225 - SPEC.size[2] / 2


def test_a_block_that_may_hang_in_the_fingers_is_let_go_that_much_higher():
    # the Gen3's fingers let a held block roll: its lowest edge may hang 1.5 mm lower
    from assemblyrl.robots.kinova_gen3 import gen3_model
    from assemblyrl.robots.panda import panda_model

    params, hang = SkillParams(), gen3_model().hand().hang
    assert hang == pytest.approx(0.0015) and panda_model().hand().hang == 0.0
    release = waypoints(hang=hang)[6].pose
    assert release.z == pytest.approx(
        0.0225 + params.grasp_above_center + params.place_clearance + hang
    )
    assert waypoints(hang=hang)[2].pose == waypoints()[2].pose  # gripped as before


def test_travel_heights_clear_the_build_area_and_the_pick_area():
    w = waypoints(travel_z=0.2, pick_z=0.1)
    assert w[5].pose.z == pytest.approx(0.2)  # the carry ends above what may stand there
    assert w[4].pose.z == pytest.approx(0.1)  # lift clear of the loose blocks before carrying
    # empty fingers come down from just above the block itself
    assert w[1].pose.z == pytest.approx(0.0075 + 0.0075 + SkillParams().approach_height)


def test_travels_blend_lines_stop_and_the_first_opening_does_not_wait():
    w = waypoints()
    moves = {x.label.split(" ")[0]: x for x in w if x.action is Action.MOVE}
    assert moves["move"].motion is Motion.TRAVEL and moves["carry"].motion is Motion.TRAVEL
    assert all(moves[k].motion is Motion.LINE for k in ("descend", "lift", "lower", "retreat"))
    # the arm passes through where no contact is made, and stops where the fingers act
    assert [k for k, x in moves.items() if x.through] == ["move", "lift", "carry", "retreat"]
    assert not w[0].wait and w[3].wait and w[7].wait


def test_openings_follow_block_width_and_grasp_checks_hold():
    w = waypoints()
    assert w[0].width == pytest.approx(0.025 + SkillParams().pregrasp_margin)
    assert w[3].width == 0.0 and w[3].min_hold == pytest.approx(0.0125)
    assert w[7].width == pytest.approx(0.025 + SkillParams().release_margin)


@pytest.mark.parametrize(
    ("block_yaw", "expected"),
    [
        (0.3, 0.3),
        (math.pi - 0.1, -0.1),
        (-math.pi + 0.2, 0.2),
        (math.pi / 2 + 0.1, -math.pi / 2 + 0.1),
    ],
)
def test_grip_yaw_uses_the_blocks_symmetry(block_yaw, expected):
    assert grip_yaw(block_yaw, math.pi) == pytest.approx(expected)


def test_wrist_turns_the_short_way_to_the_slot():
    # block at 80 deg, slot at -80 deg: turn +20 deg (mod 180), not -160
    w = waypoints(start=Pose(-0.2, -0.2, 0.0075, math.radians(80)),
                  target=Pose(-0.2, 0.15, 0.0075, math.radians(-80)))  # fmt: skip
    pick, place = w[2].pose.yaw, w[6].pose.yaw
    assert math.degrees(place - pick) == pytest.approx(20.0)
    # and the block, turned with the tool, ends at the slot's yaw modulo its symmetry
    final = math.radians(80) + (place - pick)
    assert math.remainder(final - math.radians(-80), math.pi) == pytest.approx(0.0, abs=1e-9)


def test_place_yaw_depends_on_the_slot_alone():
    target = Pose(-0.2, 0.15, 0.0075, math.radians(90))
    yaws = {
        pick_place("B", Pose(-0.2, -0.2, 0.0075, math.radians(a)), "s", target, SPEC)[6].pose.yaw
        for a in (-85, -30, 0, 45, 89)
    }
    assert len(yaws) == 1


@pytest.mark.parametrize("block_deg", range(-180, 180, 15))
@pytest.mark.parametrize("slot_deg", range(-90, 91, 30))
def test_wrist_stays_in_its_range_and_turns_at_most_a_quarter_unless_it_cannot(block_deg, slot_deg):
    low, high = SkillParams().yaw_range
    pick, place = grasp_yaws(math.radians(block_deg), math.radians(slot_deg), math.pi, (low, high))
    assert low <= pick <= high and low <= place <= high
    # the grasp is one of the block's symmetric twins
    assert math.remainder(pick - math.radians(block_deg), math.pi) == pytest.approx(0, abs=1e-9)
    short = abs(place - pick) <= math.pi / 2 + 1e-9
    other = pick + math.pi if pick < place else pick - math.pi
    assert short or not low <= other <= high  # the long way only when the short way is out
