"""The push-over recovery: a block seen on its side is pushed over onto a broad face, only
from a side the closed fingers can come down and where it lands clear of what stands and lies."""

from __future__ import annotations

import pytest
from loop_fakes import FakeArm, FakeEyes, blocks, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.loop.recovery.push_over import push_room
from assemblyrl.skills import tipped_pose
from assemblyrl.types import BlockPose, BlockSpec, Pose


def test_a_block_seen_on_its_side_is_pushed_over_and_looked_for_again():
    lying = BlockPose("D2", Pose(-0.1, -0.2, 0.0125, 0.0))
    looks = [blocks("D1")] * 3 + [blocks("D1", "D2")]  # a whole search without D2, then D2
    done, arm, *_ = run(eyes=FakeEyes(looks, fallen=[[lying]] * 3))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("fallen") == 1
    pushes = [i for i, label in enumerate(arm.log) if label == "push block D2 over"]
    assert len(pushes) == 1
    # closed fingers come down beside the block, then push it across its narrow side
    assert arm.log[pushes[0] - 1] == "come down beside block D2"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_on_its_side_beside_a_placed_one_is_not_pushed_over_onto_it():
    # D2 is dropped and lands on a side 10 mm from L1-a's block (y = 0.125, along x): there is
    # no room for the fingers between them, and pushed from the other side it would tip onto
    # that block (it lands 20 mm across); nor for a finger to grip it across its thickness:
    # it is slid along, clear of that block
    lying = BlockPose("D2", Pose(-0.2, 0.095, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,))
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "come down beside block D2" not in arm.log and "slide block D2 along" in arm.log
    assert "no room beside it" in next(r.detail for r in done.recoveries if r.trigger == "fallen")


def test_a_block_on_its_side_the_arm_cannot_push_over_is_not_pushed():
    # D2 lands on a side in the open, 0.22 m from the base: the arm reaches no nearer than
    # 0.25 m, so it is not pushed over (the rise from it would take a joint past its limit)
    lying = BlockPose("D2", Pose(-0.38, 0.0, 0.0125, 0.0))
    looks = lambda: [blocks("D1", "D2"), [], [], [], blocks("D2")]  # noqa: E731
    eyes = FakeEyes(looks(), fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,), min_reach=0.25)
    done, *_ = run(arm=arm, eyes=eyes)
    assert "come down beside block D2" not in arm.log
    fallen = next(r.detail for r in done.recoveries if r.trigger == "fallen")
    assert fallen == "block D2 lies on a side, where the arm cannot push it over"
    # the same block 0.3 m from the base is pushed over
    far = BlockPose("D2", Pose(-0.3, 0.0, 0.0125, 0.0))
    eyes = FakeEyes(looks(), fallen=[[], [far], [far], [far]])
    arm = FakeArm(drops=(1,), min_reach=0.25)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and "push block D2 over" in arm.log


def test_a_block_on_its_side_is_not_pushed_over_onto_a_loose_block():
    lying = BlockPose("D2", Pose(-0.2, 0.0, 0.0125, 0.0))
    assert push_room(lying, 1, []) and push_room(lying, -1, [])
    # side +1 tips it toward -y, where it lands 20 mm over: a loose block lies there
    loose = [(Pose(-0.2, -0.045, 0.0075, 0.0), BlockSpec())]
    assert tipped_pose(lying.pose, lying.spec, 1).y == pytest.approx(-0.02)
    assert not push_room(lying, 1, [], loose)
    assert push_room(lying, -1, [], loose)


def test_a_block_on_its_side_is_pushed_over_only_where_it_lands_clear():
    placed = [(Pose(-0.2, 0.125, 0.0075, 0.0), BlockSpec())]
    far = BlockPose("D2", Pose(-0.2, 0.03, 0.0125, 0.0))  # 95 mm from the placed block
    # 62 mm: the fingers fit on either side, but pushed toward the placed block it would land
    # 17 mm from it (its centre 20 mm over, its near side half its 25 mm width from that)
    near = BlockPose("D2", Pose(-0.2, 0.063, 0.0125, 0.0))
    assert push_room(far, 1, placed) and push_room(far, -1, placed)
    sides = [side for side in (1, -1) if push_room(near, side, placed)]
    assert len(sides) == 1
    landed = tipped_pose(near.pose, near.spec, sides[0])
    assert landed.y < near.pose.y  # the push that tips it away from the placed block
