"""Holding every frame of the build against the build believed, and the final check: a placed
block a frame shows elsewhere than believed is looked at again from its slot's view (the
blocks on a covered one taken off first), and one out of its slot is built again."""

from __future__ import annotations

from loop_fakes import FakeArm, FakeEyes, blocks, run

from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockPose, Pose
from assemblyrl.vision.build_check import Unlike

TOWER2 = resolve_structure("tower:2")  # L1-a, L1-b on the table; L2-a, L2-b across both


def patch(slot: str) -> Unlike:
    return Unlike(slot, True, 2e-4, (-0.2, 0.15), 0.015)


def test_a_glance_that_shows_another_block_moved_has_it_looked_at_and_built_again():
    # L1-b's glance shows L1-a's block elsewhere: its view finds it 20 mm off, so it is
    # loose again, found by the next look (K) and carried back
    knocked = BlockPose("K", Pose(-0.3, -0.2, 0.0075, 0.0))
    eyes = FakeEyes(
        [blocks("D1", "D2"), [knocked]],
        offsets=[0.0, 0.0, 0.02, 0.0],
        unlike=[[], [patch("L1-a")]],
    )
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["unlike", "knocked"]
    assert [r.slot for r in done.recoveries] == ["L1-a", "L1-a"]
    assert [(v.slot, v.ok) for v in verdicts] == [
        ("L1-a", True),
        ("L1-b", True),
        ("L1-a", False),  # from its view: knocked
        ("L1-a", True),  # carried back
    ]
    assert done.order[-1] == ("K/2", "L1-a")


def test_a_patch_that_the_slots_own_view_does_not_confirm_changes_nothing():
    eyes = FakeEyes([blocks("D1", "D2")], unlike=[[], [patch("L1-a")]])
    done, arm, _, verdicts = run(eyes=eyes)
    assert done.failure is None and [r.trigger for r in done.recoveries] == ["unlike"]
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", True), ("L1-b", True), ("L1-a", True)]
    assert len(done.order) == 2 and not any("aside" in label for label in arm.log)


def test_a_covered_block_shown_moved_has_the_blocks_on_it_taken_off_first():
    # after L2-b, its glance shows L1-a's block (under both L2 blocks) elsewhere: L2-b's and
    # L2-a's blocks are set aside, highest first, then L1-a is looked at from its view (in
    # place after all); the two taken off are loose again and built back
    loose = [BlockPose(b, Pose(-0.3 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in
             enumerate(("D1", "D2", "D3", "D4"))]  # fmt: skip
    back = [BlockPose("A", Pose(-0.3, -0.25, 0.0075, 0.0)), BlockPose("B", Pose(-0.1, -0.25,
            0.0075, 0.0))]  # fmt: skip
    eyes = FakeEyes([loose, back], unlike=[[], [], [], [patch("L1-a")]])
    arm = FakeArm()
    done, _, _, verdicts = run(arm=arm, eyes=eyes, structure=TOWER2)
    assert done.failure is None
    aside = [label for label in arm.log if "aside" in label]
    assert len(aside) == 2 and "D4" in aside[0] and "D3" in aside[1]
    assert [r.trigger for r in done.recoveries] == ["unlike"]
    assert [(v.slot, v.ok) for v in verdicts][4] == ("L1-a", True)
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L2-a", "L2-b", "L2-a", "L2-b"]


def test_the_final_check_finds_a_block_out_of_place_and_has_it_built_again():
    # every glance settles its block, then the final check's frame shows L1-a's block 20 mm
    # off: its own view says so too, and it is built again before the robot is done
    knocked = BlockPose("K", Pose(-0.3, -0.2, 0.0075, 0.0))
    eyes = FakeEyes([blocks("D1", "D2"), [knocked]], offsets=[0.0, 0.0, 0.02, 0.0, 0.02])
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["unlike", "knocked"]
    assert done.order[-1] == ("K/2", "L1-a")
    # the final check's own judgements are no verdicts: the slot's view's is
    assert [(v.slot, v.ok) for v in verdicts] == [
        ("L1-a", True),
        ("L1-b", True),
        ("L1-a", False),
        ("L1-a", True),
    ]


def test_a_search_short_of_a_block_looks_at_a_placed_one_its_frames_show_is_not_there():
    # D2's grasp closes on nothing, and the look again sees no block for L1-b but a lower
    # surface where L1-a's block is believed: its view finds that block 20 mm off (the block
    # short, painted out where L1-a is believed); loose again, both slots are built
    gone = Unlike("L1-a", False, 5e-4, (-0.2, 0.125), 0.0)
    moved = BlockPose("K", Pose(-0.22, 0.125, 0.0075, 0.0))
    other = BlockPose("E", Pose(-0.1, -0.2, 0.0075, 0.0))
    eyes = FakeEyes(
        [blocks("D1", "D2"), [], [], [], [moved, other]],
        offsets=[0.0, 0.02],
        look_unlike=[[], [gone]],
    )
    arm = FakeArm(empty_at=(1,))
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    triggers = [r.trigger for r in done.recoveries]
    assert "unlike" in triggers and "knocked" in triggers
    assert triggers.index("unlike") < triggers.index("knocked")
