"""The release-again recovery: fingers caught on the block as they open press it onto its
support and open again; caught again, they grip it, lift a little and open once more; caught a
third time, the arm rises and looks again. Fingers short of the width asked for never count as
free."""

from __future__ import annotations

import math

import pytest
from loop_fakes import FakeArm, FakeEyes, blocks, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.loop.recovery.release import RELEASE_PRESS
from assemblyrl.perception import Leaned
from assemblyrl.skills import RELEASE
from assemblyrl.types import ActionResult, BlockPose, Pose


def test_a_release_caught_on_the_block_presses_it_onto_its_support_and_opens_again():
    done, arm, *_ = run(arm=FakeArm(caught=1))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked"]
    at = arm.log.index("release block D1")
    assert arm.log[at + 1 : at + 4] == [
        "press block D1 onto its support",
        "release block D1 pressed",
        "retreat from slot L1-a",  # on, and the look judges it
    ]
    pressed = dict(arm.moved)["press block D1 onto its support"]
    released = next(pose for label, pose in arm.moved if label.startswith("lower block D1"))
    assert pressed.z == pytest.approx(released.z - RELEASE_PRESS)
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))


def test_still_caught_after_the_press_it_grips_again_lifts_and_opens_once_more():
    done, arm, *_ = run(arm=FakeArm(caught=2))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked", "release blocked"]
    at = arm.log.index("release block D1 again")
    assert arm.log[at - 3 : at] == [
        "release block D1 pressed",
        "grip block D1 again",
        "lift block D1 a little",
    ]
    assert arm.log[at + 1] == "retreat from slot L1-a"
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))


@pytest.mark.parametrize("caught_at", [0.026, 0.029])
def test_caught_three_times_the_arm_rises_and_looks_again_however_wide_the_fingers_got(caught_at):
    # 29 mm is clear of the 25 mm block by 2 mm a side: that was taken as free, and on seed 38
    # of the wall the block rode up on the fingers; short of the width asked for is still held
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    arm = FakeArm(caught=3, caught_at=caught_at)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked"] * 3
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


def test_a_block_held_across_its_length_is_let_go_by_opening_wide():
    # the first grasp holds D1 across 76 mm: its release to 35 mm closes the fingers in on it
    # and they stop at 76 mm. That is no finger caught on the block: they open wide, and the
    # carry's retreat follows as it would have
    arm = FakeArm(held_wide=1)
    done, *_ = run(arm=arm)
    assert done.failure is None and len(done.order) == 2
    assert f"{RELEASE} D1 wide" in arm.log
    assert not any("press" in label for label in arm.log)
    assert [r.trigger for r in done.recoveries] == ["release blocked"]


def test_a_pick_whose_fingers_cannot_come_in_lets_go_of_what_they_hold_first():
    # something is wedged between the fingers at 42 mm: the first pick's opening stops there;
    # they open wide, the arm rises, and the robot looks and plans again
    arm = FakeArm(stuck=0.042)
    done, *_ = run(arm=arm)
    assert done.failure is None and len(done.order) == 2
    assert "open wide: let go of what the fingers hold" in arm.log
    assert [r.trigger for r in done.recoveries] == ["release blocked"]
    assert "something is still between the fingers" in done.recoveries[0].detail
    assert [s.kind for s in done.steps].count("look") >= 2


def test_a_pick_whose_fingers_cannot_open_rises_off_what_pinches_them_and_opens_again():
    # the first pick's opening leaves the fingers shut (their tips pinched on a block under
    # them, as when one slipped out as it was lowered): the arm rises off it, they open, and
    # the robot looks and plans again
    arm = FakeArm()
    grip = arm.grip
    pinched = []

    def shut_once(width, label, min_hold=None, wait=True):
        if label == "open for block D1" and not pinched:
            pinched.append(label)
            arm.log.append(label)
            arm.width = 0.0
            return ActionResult(label, 1, f"{label}: the fingers stopped at 0.0 mm", width=0.0)
        return grip(width, label, min_hold, wait)

    arm.grip = shut_once
    done, *_ = run(arm=arm)
    assert done.failure is None and len(done.order) == 2
    assert [r.trigger for r in done.recoveries] == ["release blocked"]
    assert "pinched" in done.recoveries[0].detail
    opened = arm.log.index("open for block D1")
    assert arm.log[opened + 1 : opened + 3] == ["rise to look again", "open for block D1, risen"]


def test_fingers_that_cannot_open_wide_off_a_block_held_across_its_length_rise_all_the_same():
    # as above, D1 held across 76 mm; opening wide stops at 45 mm (a block of the build beside
    # them): the arm rises, the build is looked at again, and the robot plans from what it sees
    arm = FakeArm(held_wide=1)
    grip = arm.grip

    def blocked_wide(width, label, min_hold=None, wait=True):
        if label == f"{RELEASE} D1 wide":
            arm.log.append(label)
            arm.width = 0.045
            failure = f"{label}: the fingers stopped at 45.0 mm of {width * 1000:.1f} mm asked for"
            return ActionResult(label, 1, failure, width=0.045)
        return grip(width, label, min_hold, wait)

    arm.grip = blocked_wide
    done, *_ = run(arm=arm)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries][:2] == ["release blocked", "release blocked"]
    wide = arm.log.index(f"{RELEASE} D1 wide")
    assert arm.log[wide + 1] == "rise to look again"
