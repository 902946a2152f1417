"""The release-again recovery: fingers caught on the block as they open grip again and open
higher; caught twice, the arm rises and looks again."""

from __future__ import annotations

import math

from loop_fakes import FakeArm, FakeEyes, blocks, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.perception import Leaned
from assemblyrl.types import BlockPose, Pose


def test_a_release_caught_twice_on_the_block_rises_and_looks_again():
    # both openings stop at 26 mm, on the 25 mm block: the arm rises from it all the same,
    # looks at the build and for the blocks, and carries what it finds
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    arm = FakeArm(caught=2, caught_at=0.026)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked", "release blocked"]
    again = arm.log.index("release block D1 again")
    assert arm.log[again + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_finger_caught_letting_go_of_a_block_set_aside_rises_and_looks_again():
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1,), caught_letting_go=1)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    assert "release blocked" in [r.trigger for r in done.recoveries]
    let_go = arm.log.index("let go of block D2")
    assert arm.log[let_go + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_release_that_catches_twice_but_clears_the_block_goes_on_and_is_inspected():
    done, arm, *_ = run(arm=FakeArm(caught=2))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked", "release blocked"]
    at = arm.log.index("release block D1 again")
    assert arm.log[at - 2 : at] == ["grip block D1 again", "lift block D1 a little"]
    assert arm.log[at + 1] == "retreat from slot L1-a"  # on, and the look judges it
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))
