"""The slot-taken recovery: a block lowered into its slot stops on something there that no
look showed; it is put aside, still held, and the next search looks at the slot first."""

from __future__ import annotations

import math

import pytest
from loop_fakes import STRUCTURE, FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.types import BlockPose, Pose
from assemblyrl.workcell import CellLayout


def test_a_taken_slot_has_the_held_block_put_aside_and_what_lies_there_put_in_first():
    # the lowering of D1 into L1-a stops 3 mm short (a block fell into the slot, hidden by D1
    # on its way); the look from the slot finds it there, 10 mm off, and it is built in
    slot = CellLayout().slot_pose(STRUCTURE.slot("L1-a"))
    fallen = BlockPose("S", Pose(slot.x + 0.01, slot.y, 0.0075, slot.yaw))
    arm = FakeArm(stops=["lower block D1 into slot L1-a"])
    sent = logged_moves(arm)
    eyes = FakeEyes([blocks("D1", "D2"), [fallen, *blocks("D1", "D2")], blocks("D2")])
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    taken = [(r.slot, r.block) for r in done.recoveries if r.trigger == "slot taken"]
    assert taken == [("L1-a", "D1")]
    # D1 is taken up, over to the pick area and let go low there, from where the arm stopped
    stopped = arm.log.index("lower block D1 into slot L1-a")
    assert arm.log[stopped + 1 : stopped + 6] == [
        "lift block D1",
        "carry block D1 aside",
        "lower block D1",
        "let go of block D1",
        "rise from block D1",
    ]
    down = next(w.pose for w in sent if w.label == "lower block D1")
    assert down.z == pytest.approx(0.006 + 0.0075 + 0.003)  # its bottom 3 mm over the table
    assert math.dist(down.position[:2], CellLayout().pick_center) < 0.2
    # the search after looks from over the slot first, and the block found there is built in
    assert math.dist(eyes.looked_from[1].position[:2], slot.position[:2]) < 0.1
    triggers = [r.trigger for r in done.recoveries]
    assert triggers[triggers.index("slot taken") + 1] == "in slot"
    assert ("S/2", "L1-a") in done.order


def test_the_look_at_a_taken_slot_keeps_the_search_views_height_and_yaw():
    # loose blocks are located through the calibration made at the search views' height and
    # yaw: the look at the slot is a search view moved over it, not the slot's own view
    arm = FakeArm(stops=["lower block D1 into slot L1-a"])
    eyes = FakeEyes([blocks("D1", "D2")])
    run(arm=arm, eyes=eyes)
    first, at_slot = eyes.looked_from[0], eyes.looked_from[1]
    assert at_slot.z == pytest.approx(first.z) and at_slot.yaw == pytest.approx(first.yaw)


def test_a_block_that_slips_out_on_its_way_aside_has_the_build_looked_at_again():
    # D1 stands in L1-a; D2's lowering into L1-b stops on something, and on its way aside,
    # over the build, D2 slips out of the fingers: every placed block is looked at again
    slot_a = CellLayout().slot_pose(STRUCTURE.slot("L1-a"))

    def views_of_slot_a(drops):
        arm = FakeArm(stops=["lower block D2 into slot L1-b"], drops=drops)
        eyes = FakeEyes([blocks("D1", "D2"), blocks("D2")])
        done, *_ = run(arm=arm, eyes=eyes)
        assert done.failure is None
        looked = [t for t, _ in eyes.views if math.dist(t.position[:2], slot_a.position[:2]) < 1e-6]
        return done, len(looked)

    done, slipped = views_of_slot_a(drops=(2,))
    taken = [r.trigger for r in done.recoveries].index("slot taken")
    assert done.recoveries[taken + 1].trigger == "dropped"
    _, held = views_of_slot_a(drops=())
    assert slipped == held + 1  # the recheck's view of D1


def test_a_block_placed_that_did_not_stay_in_its_slot_has_the_next_search_look_there_first():
    # D1, just placed in L1-a, is seen 30 mm off with something over 30 % of its top; the
    # look over the build finds nothing resting there to take off, and L1-a, looked at again,
    # is still not in place: it is emptied, and what D1 came down on (a block lying in or
    # beside the slot, outside the pick area) is looked for from over the slot first
    from assemblyrl.viewpoints import recentred

    slot = CellLayout().slot_pose(STRUCTURE.slot("L1-a"))
    looks = [blocks("D1", "D2"), [], blocks("D1", "D2")]
    arm = FakeArm()
    eyes = FakeEyes(looks, offsets=[0.03] * 3, hidden=[0.3] * 3)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["covered", "knocked"]
    # the pick area's view, the one over the build (nothing rests on D1), then over the slot
    over = recentred(eyes.looked_from[0], (slot.x, slot.y), arm.mount)
    assert eyes.looked_from[2].position == pytest.approx(over.position)
    assert eyes.looked_from[2].yaw == pytest.approx(over.yaw)
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}
