"""The closed loop's stages against the fake arm and eyes: what it does when all goes well,
how it looks, carries and inspects, and how it plans again after an empty grasp, a blocked
descent, a drop, a misplacement, a look that misses a block or a noisy frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from loop_fakes import (
    ONE_AT_A_TIME,
    STRUCTURE,
    FakeArm,
    FakeEyes,
    FakeFeeder,
    blocks,
    logged_moves,
    run,
)

from assemblyrl.camera import camera_pose
from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.loop.world import same_place
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.viewpoints import inspection_view, pick_tiles
from assemblyrl.workcell import CellLayout


def test_all_goes_well_each_block_is_carried_once_and_judged_in_place():
    done, _, _, verdicts = run()
    assert done.failure is None and done.recoveries == () and done.extra_timesteps == 0
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", True), ("L1-b", True)]
    kinds = [s.kind for s in done.steps]
    # and the final check: both blocks judged again from the view over the build
    assert kinds == ["look", "carry", "inspect", "carry", "inspect", "inspect", "inspect"]
    assert done.timesteps == sum(s.timesteps for s in done.steps)


def test_a_glance_that_settles_the_block_costs_no_move():
    eyes = FakeEyes([blocks("D1", "D2")])
    done, arm, _, verdicts = run(eyes=eyes)
    assert done.failure is None and [v.ok for v in verdicts] == [True, True]
    # the one view is the final check's, over the build, once both are placed
    assert eyes.then == [None] and getattr(arm, "move_count", 0) == 1
    assert [s.timesteps for s in done.steps if s.kind == "inspect"] == [0, 0, 3, 0]


def test_a_view_follows_a_glance_that_cannot_settle_the_block_on_the_way_to_the_next_carry():
    eyes = FakeEyes([blocks("D1", "D2")], glances=False)
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None and [v.ok for v in verdicts] == [True, True]
    first, last, final = eyes.then  # the last: the final check's view over the build
    # after L1-a comes the travel above D2; after the last slot nothing (the arm stops)
    assert first is not None and first.label == "move above block D2" and last is None
    assert final is None
    # a glance the frame cut is the price of glancing, not a recovery
    assert done.extra_timesteps == 0 and done.recoveries == ()


def test_a_glance_near_the_tolerance_is_checked_from_the_view():
    # 3.5 mm off: within the 5 mm tolerance, but not by the glance's 3 mm to spare
    eyes = FakeEyes([blocks("D1", "D2")], offsets=[0.0035, 0.0])
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None and len(eyes.then) == 2  # and the final check's
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", True), ("L1-b", True)]


def test_without_inspection_the_loop_is_the_papers_open_loop():
    done, _, _, verdicts = run(inspect=False)
    assert done.failure is None and verdicts == []
    assert [s.kind for s in done.steps] == ["look", "carry", "carry"]


def test_an_empty_grasp_looks_again_and_plans_again():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, arm, _, _ = run(arm=FakeArm(empty_grasps=1), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["empty grasp"]
    looks = [s for s in done.steps if s.kind == "look"]
    assert [s.slot for s in looks] == ["", "L1-a", ""]  # look, rise from the block, look
    # the block is carried again, into the same slot, with ids from the second look
    assert done.order == (("D1/2", "L1-a"), ("D2/2", "L1-b"))
    assert done.extra_timesteps > 0
    assert "rise to look again" in arm.log  # up from the block before travelling to look


def test_a_blocked_descent_looks_again_and_grips_the_block_off_centre():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, arm, _, _ = run(arm=FakeArm(blocked=1), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["blocked"]
    assert done.order == (("D1/2", "L1-a"), ("D2/2", "L1-b"))
    (block,) = [b for b in blocks("D1") if b.id == "D1"]
    descents = [pose for label, pose in arm.moved if label == "descend to block D1/2"]
    # a quarter of its 75 mm length along its axis, away from D2 (which lies at +x)
    axis = np.array([np.cos(0.3), np.sin(0.3)])
    shift = np.asarray(descents[0].position[:2]) - np.asarray(block.pose.position[:2])
    assert shift @ axis == pytest.approx(-0.01875) and abs(shift @ [-axis[1], axis[0]]) < 1e-9
    # and it goes into its slot centred: the tool over the slot is as far off its centre
    slot = RunConfig(STRUCTURE).layout.slot_pose(STRUCTURE.slot("L1-a"))
    (release,) = [pose for label, pose in arm.moved if label == "lower block D1/2 into slot L1-a"]
    assert np.hypot(release.x - slot.x, release.y - slot.y) == pytest.approx(0.01875)


def test_a_blocked_block_waits_while_the_others_fill_the_slots():
    eyes = FakeEyes([blocks("D1", "D2", "D3")])
    done, *_ = run(arm=FakeArm(blocked=1), eyes=eyes)
    assert done.failure is None and [r.trigger for r in done.recoveries] == ["blocked"]
    assert done.order == (("D2/2", "L1-a"), ("D3/2", "L1-b"))


def test_a_dropped_block_is_looked_for_and_carried_again():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, *_ = run(arm=FakeArm(drops=(0,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped"]
    assert "slipped out" in done.recoveries[0].detail


def test_a_drop_that_knocks_a_placed_block_empties_its_slot_and_plans_it_again():
    # the second carry drops its block; the look at the build that follows finds L1-a's block
    # 30 mm off: that slot is filled again, from the next look's blocks
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")], offsets=[0.0, 0.03])
    done, _, _, verdicts = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "knocked"]
    assert "ended 30.0 mm from its slot" in done.recoveries[1].detail
    assert [(v.slot, v.ok) for v in verdicts] == [
        ("L1-a", True),
        ("L1-a", False),
        ("L1-a", True),
        ("L1-b", True),
    ]
    assert {s for _, s in done.order[-2:]} == {"L1-a", "L1-b"}


def test_a_misplaced_block_is_picked_from_where_it_is_seen_and_placed_again():
    eyes = FakeEyes([blocks("D1", "D2")], misplaced=1)
    done, arm, _, verdicts = run(eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["misplaced"]
    assert "ended 20.0 mm from its slot" in done.recoveries[0].detail
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", False), ("L1-a", True), ("L1-b", True)]
    # the second carry of D1 starts where the inspection saw it, 20 mm off the slot
    descents = [label for label in arm.log if label.startswith("descend to block D1")]
    assert len(descents) == 2
    assert done.order == (("D1", "L1-a"), ("D1", "L1-a"), ("D2", "L1-b"))


def test_a_block_misplaced_every_time_gives_up_after_the_attempts_with_the_reason():
    eyes = FakeEyes([blocks("D1", "D2")], misplaced=100)
    done, *_ = run(eyes=eyes)
    assert done.failure.startswith(f"slot L1-a: {LoopSettings().max_attempts} carries failed")
    assert "from its slot" in done.failure
    assert len(done.order) == LoopSettings().max_attempts


def test_a_look_that_misses_a_block_looks_again():
    eyes = FakeEyes([blocks("D1"), blocks("D1"), blocks("D1"), blocks("D1", "D2")])
    done, *_ = run(eyes=eyes)
    assert done.failure is None
    # the pick area's view is short: the search goes on beyond it (noticed) to the other two
    # views, in vain (noticed as the search ends), then a second search sees both
    assert [r.trigger for r in done.recoveries] == ["too few blocks"] * 2
    assert "need 1 of size 75 x 25 x 15 mm more" in done.recoveries[0].detail
    assert [s.kind for s in done.steps].count("look") == 4


def test_blocks_the_cell_does_not_hold_end_the_episode_with_what_is_missing():
    # every whole search comes one short: after three in a row the structure cannot be
    # finished, before the look budget is spent
    from assemblyrl.loop.search import CANNOT_FINISH_SEARCHES

    done, *_ = run(eyes=FakeEyes([blocks("D1")]))
    assert LoopSettings().max_looks > CANNOT_FINISH_SEARCHES
    assert done.failure == (
        "the structure cannot be finished: the empty slots need 1 of size 75 x 25 x 15 mm "
        f"more than were seen, in {CANNOT_FINISH_SEARCHES} searches of the whole pick area "
        "in a row"
    )
    assert done.order == ()
    assert [r.trigger for r in done.recoveries][-1] == "cannot finish"


def test_searches_short_by_the_same_blocks_end_it_whatever_else_their_frames_show():
    # every other look also shows a speck no block explains: the searches come short by the
    # same block all the same, and three in a row end it
    from dataclasses import replace

    from assemblyrl.loop.search import CANNOT_FINISH_SEARCHES

    class Specks(FakeEyes):
        def look(self, *args, **kwargs):
            seen = super().look(*args, **kwargs)
            speck = ("S1 at pixel (10, 10): too small",) if len(self.looked_from) % 2 else ()
            return replace(seen, unmatched=speck)

    done, *_ = run(eyes=Specks([blocks("D1")]))
    assert done.failure.endswith(
        f"in {CANNOT_FINISH_SEARCHES} searches of the whole pick area in a row"
    )
    assert [r.trigger for r in done.recoveries][-1] == "cannot finish"


def test_a_block_found_again_by_a_later_search_is_no_reason_to_stop():
    # two whole searches (three looks each) come short (a block left out of their frames),
    # the third sees it
    done, *_ = run(eyes=FakeEyes([*[blocks("D1")] * 6, blocks("D1", "D2")]))
    assert done.failure is None
    assert [s.kind for s in done.steps][:7] == ["look"] * 7
    assert "cannot finish" not in [r.trigger for r in done.recoveries]


def test_a_noisy_frame_is_taken_again():
    done, *_ = run(eyes=FakeEyes([blocks("D1", "D2")], noisy_looks=1))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["noisy image"]


def test_blocks_seen_where_placed_ones_are_believed_are_not_loose():
    # the second carry drops its block; the look that follows sees the placed one as well
    placed = BlockPose("D9", Pose(-0.2, 0.125, 0.0075, 0.0))  # where slot L1-a's block is
    eyes = FakeEyes([blocks("D1", "D2"), [placed, *blocks("D2")]])
    done, *_ = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped"]
    assert done.order == (("D1", "L1-a"), ("D2/2", "L1-b"))  # D9 is not taken for loose


def test_a_block_lying_turned_against_the_build_is_gripped_at_its_far_end():
    # D2, dropped, lies turned 16 degrees against L1-a's block, 1 mm from it at its -x end:
    # the open fingers come down clear of that block only a third of its length toward +x
    turned = BlockPose("D2", Pose(-0.18, 0.089, 0.0075, math.radians(-16)))
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes([blocks("D1", "D2"), [turned]]))
    assert done.failure is None and [r.trigger for r in done.recoveries] == ["dropped"]
    (descent,) = [w.pose for w in sent if w.label == "descend to block D2/2"]
    third = 0.075 / 3
    c, s = math.cos(turned.pose.yaw), math.sin(turned.pose.yaw)
    assert descent.x == pytest.approx(turned.pose.x + third * c)
    assert descent.y == pytest.approx(turned.pose.y + third * s)


def test_a_block_gripped_beside_the_build_is_followed_by_a_look_at_the_build():
    # D2, dropped, lies flat 2.5 mm from L1-a's block, along it: the open fingers cannot come
    # down clear of that block, and this arm (reaching no nearer its base than 0.36 m) cannot
    # slide it clear either way. The slots need it, so it is gripped all the same; once it is
    # placed the robot looks at the build again, for what the fingers knocked
    near = BlockPose("D2", Pose(-0.21, 0.0975, 0.0075, 0.0))
    l1a, l1b = Pose(-0.2, 0.125, 0.0075, 0.0), Pose(-0.2, 0.175, 0.0075, 0.0)
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near]])
    arm = FakeArm(drops=(1,), min_reach=0.36)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and "slide block D2/2 along" not in arm.log
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped"]
    assert "gripped beside the build" in done.recoveries[1].detail
    # L1-a after the drop; L1-b's glance; then both again, and both in the final check
    assert eyes.seen == [l1a, l1a, l1b, l1a, l1b, l1a, l1b]
    # the look again finds L1-a's block knocked 20 mm: it is carried again
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near]], offsets=[0.0, 0.0, 0.0, 0.02])
    arm = FakeArm(drops=(1,), min_reach=0.36)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped", "knocked"]
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L1-a"]
    # the fingers come down on something there and stop: they rise, and L1-a is looked at
    # again before the next look for the blocks
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near], [near]])
    arm = FakeArm(drops=(1,), min_reach=0.36, blocked_descents=(2,))
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "blocked", "cramped"]
    assert eyes.seen[:3] == [l1a, l1a, l1a]  # after the drop; after the blocked descent


def test_a_block_resting_on_a_placed_one_is_not_taken_for_it():
    placed = Pose(-0.12, 0.15, 0.0075, 0.0)
    on_it = Pose(-0.114, 0.16, 0.0225, 0.2)  # one course up, 12 mm over
    assert not same_place(on_it, placed)
    assert same_place(Pose(-0.114, 0.16, 0.011, 0.2), placed)  # 3.5 mm up: that one


def test_a_knocked_block_still_in_its_slot_goes_back_in_before_anything_else_goes_there():
    # D2 is dropped; the look again at L1-a finds its block knocked 20 mm, still in its place
    knocked = BlockPose("K", Pose(-0.2, 0.145, 0.0075, 0.0))  # slot L1-a is at y 0.125
    far = BlockPose("F", Pose(-0.1, -0.2, 0.0075, 0.0))
    eyes = FakeEyes([blocks("D1", "D2"), [far, knocked]], offsets=[0.0, 0.02])
    done, *_ = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "knocked", "in slot"]
    # the block in L1-a's place is carried back into it, the other one into L1-b
    assert done.order == (("D1", "L1-a"), ("K/2", "L1-a"), ("F/2", "L1-b"))


def test_a_spare_block_of_the_wrong_size_is_not_used():
    cube = BlockPose("D3", Pose(0.0, -0.2, 0.025, 0.0), BlockSpec((0.05, 0.05, 0.05)))
    done, *_ = run(eyes=FakeEyes([[*blocks("D1", "D2"), cube]]))
    assert done.failure is None and all(b != "D3" for b, _ in done.order)


def test_the_fake_arm_is_a_manipulator():
    from assemblyrl.backends.base import Manipulator

    assert isinstance(FakeArm(), Manipulator)


def test_blocks_that_do_not_fit_come_in_batches_with_a_refill_once_the_first_is_built():
    arm = FakeArm()
    feeder = FakeFeeder(arm)
    eyes = FakeEyes([blocks("D1"), blocks("D2")])
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    done = assemble(config, arm, eyes, np.random.default_rng(0), feeder=feeder)
    assert done.failure is None and done.batches == 2
    # the refill brings L1-b's block, once L1-a's is in place, and the robot looks again
    assert feeder.refills == [(("L1-b",), ["lower block D1 into slot L1-a"])]
    kinds = ["look", "carry", "inspect", "look", "carry", "inspect", "inspect", "inspect"]
    assert [s.kind for s in done.steps] == kinds  # the last two: the final check
    assert done.order == (("D1", "L1-a"), ("D2/2", "L1-b"))


def test_a_refill_that_cannot_be_made_ends_the_episode_with_its_reason():
    arm = FakeArm()
    feeder = FakeFeeder(arm, failure="no room")
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    eyes = FakeEyes([blocks("D1"), blocks("D2")])
    done = assemble(config, arm, eyes, np.random.default_rng(0), feeder=feeder)
    assert done.failure == "refilling the pick area: no room"
    assert done.order == (("D1", "L1-a"),)


def test_a_structure_that_needs_batches_needs_a_feeder():
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    with pytest.raises(ValueError, match="2 batches: no feeder"):
        assemble(config, FakeArm(), FakeEyes([blocks("D1")]), np.random.default_rng(0))


def test_a_slot_view_the_arm_cannot_reach_is_taken_turned_half_a_turn():
    # the camera sits 70 mm beside the tool: at yaw 0 the tool is on the base's side of the
    # slot, turned by pi on the far side; an arm that reaches nothing near its base turns
    near = FakeArm(min_reach=0.0)
    far = FakeArm(min_reach=0.45)
    layout = CellLayout()
    slot = layout.slot_pose(STRUCTURE.slot("L1-a"))
    plain = inspection_view(STRUCTURE, layout, near, "L1-a", [], 0.0)
    turned = inspection_view(STRUCTURE, layout, far, "L1-a", [], 0.0)
    assert plain.yaw == 0.0 and abs(turned.yaw) == pytest.approx(math.pi)
    base = np.asarray(near.base_position[:2])
    assert np.linalg.norm(np.asarray(turned.position[:2]) - base) > np.linalg.norm(
        np.asarray(plain.position[:2]) - base
    )
    # both look down at the slot from the same height
    for view in (plain, turned):
        eye, _ = camera_pose(view, near.mount)
        assert eye[:2] == pytest.approx([slot.x, slot.y])
    assert turned.z == pytest.approx(plain.z)


def test_a_pick_area_seen_in_two_views_is_no_shortfall_until_both_are_seen():
    # the eyes see D1 from the first view of the area and D2 from the second
    arm = FakeArm()
    second = [BlockPose("D2", Pose(-0.2, -0.4, 0.0075, 0.3))]
    eyes = FakeEyes([blocks("D1"), second])
    layout = CellLayout(pick_center=(-0.2, -0.25), pick_size=(0.36, 0.5))
    config = RunConfig(STRUCTURE, state="vision", layout=layout)
    assert len(pick_tiles(layout, arm)) == 2
    done = assemble(config, arm, eyes, np.random.default_rng(0))
    assert done.failure is None and done.recoveries == ()
    assert [s.kind for s in done.steps][:3] == ["look", "look", "carry"]


def test_with_the_closed_loop_the_retreat_rises_clear_of_the_build_before_the_next_travel():
    from assemblyrl.viewpoints import INSPECT_CLEARANCE

    def retreats(arm):
        return [pose.z for label, pose in arm.moved if label.startswith("retreat from slot")]

    closed, open_ = FakeArm(), FakeArm()
    run(arm=closed)
    run(arm=open_, inspect=False)
    # tower:1's blocks are 15 mm tall: the glance is taken, and the travel leaves, 25 mm
    # above their tops; the paper's open loop keeps its own retreat, lower
    assert retreats(closed) == pytest.approx([0.015 + INSPECT_CLEARANCE] * 2)
    assert all(z < 0.015 + INSPECT_CLEARANCE for z in retreats(open_))


def test_the_empty_fingers_come_to_a_block_beside_the_build_from_above_what_stands():
    # D4 lies 65 mm from the tower's middle: the travel to it ends where the fingertips clear
    # the tops of the blocks already standing near it, then the descent is a straight line;
    # the travels to the blocks in the pick area end at the plain 30 mm approach
    loose = [*blocks("D1", "D2", "D3"), BlockPose("D4", Pose(-0.2, 0.06, 0.0075, 0.0))]
    arm = FakeArm()
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes([loose]), structure=resolve_structure("tower:2"))
    assert done.failure is None
    above = {w.label[-2:]: w.pose.z for w in sent if w.label.startswith("move above block")}
    assert [above[b] for b in ("D1", "D2", "D3")] == pytest.approx([0.03] * 3)
    order = [block for block, _ in done.order]
    standing = [s for b, s in done.order[: order.index("D4")]]
    tops = [0.015 if s.startswith("L1") else 0.03 for s in standing]
    assert above["D4"] == pytest.approx(max(tops) + arm.fingertip_depth + 0.005)
    assert above["D4"] > 0.03


def test_blocks_the_open_fingers_cannot_come_down_beside_wait_while_others_fill_the_slots():
    # D1 and D2 lie side by side 7 mm apart: the fingers closing across either would come
    # down on the other; D3 and D4, clear, fill the two slots
    side = [BlockPose(b, Pose(-0.1, y, 0.0075, 0.0)) for b, y in (("D1", -0.2), ("D2", -0.168))]
    clear = [BlockPose(b, Pose(-0.3, y, 0.0075, 0.0)) for b, y in (("D3", -0.25), ("D4", -0.15))]
    done, *_ = run(eyes=FakeEyes([side + clear]))
    assert done.failure is None and done.recoveries == ()
    assert sorted(block for block, _ in done.order) == ["D3", "D4"]
