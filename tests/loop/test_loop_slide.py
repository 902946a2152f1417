"""The slide recovery: a block the fingers cannot come down beside is slid clear along what
stands beside it, the way that leaves it where the arm reaches, and a slide or push that stops
short rises and looks again."""

from __future__ import annotations

import pytest
from loop_fakes import CLEAR_Z, FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.loop.recovery.slide import SLIDE_DESCENT, slide_plan
from assemblyrl.types import BlockPose, BlockSpec, Pose


def test_a_block_on_its_side_against_a_placed_one_is_slid_along_it_clear_then_pushed_over():
    # D2 lies on its side 3 mm from L1-a's block, along it: no room for a finger between them
    # to push it over or grip it across its thickness; it is slid along its length until its
    # end is 30 mm past that block, and the next look, seeing it there, pushes it over
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    slid = BlockPose("D2", Pose(-0.21 - 0.095, 0.1025, 0.0125, 0.0))
    # a search looks from the three look views: D2 is seen on its side from each
    looks = [blocks("D1", "D2"), *[[]] * 6, blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], *[[lying]] * 3, *[[slid]] * 3])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    slides = [w.pose for w in sent if w.label == "slide block D2 along"]
    assert len(slides) == 1 and "push block D2 over" in arm.log
    assert arm.log.index("slide block D2 along") < arm.log.index("push block D2 over")
    # along x the shorter way, -x: L1-a's block spans x -0.2375..-0.1625, D2 -0.2475..-0.1725
    detail = next(r.detail for r in done.recoveries if "slid" in r.detail)
    assert "slid 95 mm along" in detail  # its trailing end 30 mm past x -0.2375
    # the fingers come down 10 mm beyond its +x end, overhang it away from the placed block
    # only, and push it 95 mm on
    (down,) = [w.pose for w in sent if w.label == "come down beyond block D2"]
    assert down.x - 0.0375 > lying.pose.x and down.y < lying.pose.y
    assert down.x - slides[0].x == pytest.approx(0.01 + 0.095) and slides[0].y == down.y


def test_a_slide_or_a_push_over_that_stops_short_rises_and_looks_again():
    # as in the test above, D2 on its side against L1-a's block is slid clear, then pushed
    # over; each push stops 3 mm short (the block met something): the arm rises from it and
    # the next look tells where the block is
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    slid = BlockPose("D2", Pose(-0.21 - 0.095, 0.1025, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), *[[]] * 6, blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], *[[lying]] * 3, *[[slid]] * 3])
    arm = FakeArm(drops=(1,), stops=["slide block D2 along", "push block D2 over"])
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and not arm.stops
    blocked = [r.detail for r in done.recoveries if r.trigger == "blocked"]
    assert [d.split(":")[0] for d in blocked] == ["slide block D2 along", "push block D2 over"]
    for push in ("slide block D2 along", "push block D2 over"):
        assert arm.log[arm.log.index(push) + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_flat_block_the_fingers_cannot_come_down_beside_is_slid_clear_before_its_carry():
    # D2, dropped, lies flat 2.5 mm from L1-a's block, along it: the fingers closing across
    # it would come down on that block wherever they grip it; it is slid clear, looked for
    # again and carried from there
    near = BlockPose("D2", Pose(-0.21, 0.0975, 0.0075, 0.0))
    slid = BlockPose("D2", Pose(-0.305, 0.0975, 0.0075, 0.0))
    looks = [blocks("D1", "D2"), [near], [slid]]  # a search stops at the view that sees it
    arm = FakeArm(drops=(1,))
    done, *_ = run(arm=arm, eyes=FakeEyes(looks))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped"]
    assert "flat, slid 95 mm along" in done.recoveries[1].detail
    slide = arm.log.index("slide block D2/2 along")
    assert arm.log.index("descend to block D2/3") > slide  # the block seen after the slide
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_slide_needs_a_standing_block_beside_and_room_for_the_fingers_behind():
    spec = BlockSpec()
    hand = FakeArm().hand
    beside = [(Pose(-0.2, 0.125, 0.0075, 0.0), spec)]
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    plan = slide_plan(lying, beside, beside, hand, CLEAR_Z)
    assert plan.direction == -1 and plan.distance == pytest.approx(0.095)
    assert plan.away == pytest.approx((0.0, -1.0))
    # the closed fingers come down beyond its +x end, overhanging it away from the placed block
    down = plan.waypoints[SLIDE_DESCENT].pose
    assert down.x > lying.pose.x + 0.0375 and down.y < lying.pose.y
    alone = BlockPose("D2", Pose(-0.21, 0.05, 0.0125, 0.0))  # nothing within 30 mm
    assert slide_plan(alone, beside, beside, hand, CLEAR_Z) is None
    # a standing block where the fingers would come down behind it, that way: the other way
    behind = [*beside, (Pose(-0.21 + 0.075, 0.1025, 0.0075, 0.0), spec)]
    assert slide_plan(lying, behind, behind, hand, CLEAR_Z).direction == 1


def test_a_slide_goes_the_way_that_leaves_the_block_where_the_arm_reaches_it():
    # the shorter way, -x, would leave the block's centre at (-0.305, 0.1025), 0.312 m from the
    # base at (-0.6, 0): an arm that reaches no nearer than 0.33 m slides it the longer way, +x
    # (every pose of that 0.34 m or more away), and one that reaches no nearer than 0.5 m has
    # no way at all (the fingers come down 0.35 m away)
    spec, hand = BlockSpec(), FakeArm().hand
    beside = [(Pose(-0.2, 0.125, 0.0075, 0.0), spec)]
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    assert slide_plan(lying, beside, beside, hand, CLEAR_Z).direction == -1
    for nearest, direction in ((0.33, 1), (0.5, None)):
        reaches = FakeArm(min_reach=nearest).reaches
        plan = slide_plan(lying, beside, beside, hand, CLEAR_Z, reaches)
        assert (plan and plan.direction) == direction
