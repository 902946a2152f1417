"""The shared executor checks the hold after carrying moves; failed checks have a reason."""

import math

import pytest

from assemblyrl.backends.base import run_waypoints
from assemblyrl.pipeline import check_failure
from assemblyrl.skills import Action, pick_place
from assemblyrl.structures import tower
from assemblyrl.tasks import BlockCheck, Tolerances
from assemblyrl.types import ActionResult, BlockSpec, Pose


class FakeArm:
    """A manipulator whose fingers close to `slip_to` after the move labelled `slip_after`."""

    dt = 0.04

    def __init__(self, slip_after: str | None = None, slip_to: float = 0.002) -> None:
        self.slip_after, self.slip_to = slip_after, slip_to
        self.width = 0.08
        self.done: list[str] = []
        self.passed: list[tuple[str, str | None]] = []

    def move(self, waypoint, following=None) -> ActionResult:
        label = waypoint.label
        self.done.append(label)
        self.passed.append((label, following.label if following is not None else None))
        if label == self.slip_after:
            self.width = self.slip_to
        return ActionResult(label, 10, None, 0.0, 0.0)

    def grip(self, width: float, label: str, min_hold=None, wait: bool = True) -> ActionResult:
        self.done.append(label)
        self.width = 0.025 if width == 0.0 else width  # a 25 mm block stops closing fingers
        return ActionResult(label, 5, None, width=self.width)

    def gripper_width(self) -> float:
        return self.width


def waypoints():
    start, target = Pose(-0.2, -0.2, 0.0075), Pose(-0.2, 0.15, 0.0075)
    return pick_place("B1", start, "L1-a", target, BlockSpec())


def test_moves_that_carry_a_block_check_the_hold():
    carrying = [
        w.label.split(" ")[0] for w in waypoints() if w.action is Action.MOVE and w.min_hold
    ]
    assert carrying == ["lift", "carry", "lower"]
    assert all(w.min_hold == pytest.approx(0.0125) for w in waypoints() if w.min_hold)


def test_a_full_pick_and_place_with_a_held_block_succeeds():
    arm = FakeArm()
    done = run_waypoints(arm, waypoints())
    assert done.failure is None and done.failed_at is None and not done.lost_hold
    assert done.timesteps == 6 * 10 + 3 * 5 and len(arm.done) == 9


def test_through_moves_are_given_the_move_they_blend_into():
    arm = FakeArm()
    after = pick_place(
        "B2", Pose(-0.1, -0.2, 0.0075), "L1-b", Pose(-0.1, 0.15, 0.0075), BlockSpec()
    )
    run_waypoints(arm, waypoints(), following=after[1])
    passed = dict(arm.passed)
    assert passed["move above block B1"] == "descend to block B1"
    assert passed["lift block B1"] == "carry block B1 above slot L1-a"
    assert passed["carry block B1 above slot L1-a"] == "lower block B1 into slot L1-a"
    assert passed["retreat from slot L1-a"] == "move above block B2"  # across pick-and-places
    # a move that ends where the fingers must act is not blended
    assert passed["descend to block B1"] is None and passed["lower block B1 into slot L1-a"] is None
    run_waypoints(arm := FakeArm(), waypoints())
    assert dict(arm.passed)["retreat from slot L1-a"] is None  # the last one stops


@pytest.mark.parametrize("label", ["lift block B1", "carry block B1 above slot L1-a"])
def test_a_block_slipping_out_stops_the_pick_and_place_with_a_reason(label):
    arm = FakeArm(slip_after=label)
    done = run_waypoints(arm, waypoints())
    assert done.failure == f"{label}: the block slipped out of the fingers (they closed to 2.0 mm)"
    assert done.failed_at.label == label and done.lost_hold  # a recoverable failure
    assert arm.done[-1] == label  # nothing after it was attempted
    moves = [d for d in arm.done if not d.startswith(("open", "grasp"))]
    assert done.timesteps == 10 * len(moves) + 10


def test_moves_with_empty_fingers_are_not_checked():
    # the fingers are nearly closed during the approach: no block yet, nothing to slip
    arm = FakeArm(slip_after="move above block B1")
    assert run_waypoints(arm, waypoints()[:2]).failure is None


STRUCTURE = tower(1)
TOL = Tolerances()


def check(slot, block, error=0.0001, yaw=0.2, tilt=0.1, ok=None):
    standing = tilt <= TOL.tilt_deg
    if ok is None:
        ok = standing and error <= TOL.position and yaw <= TOL.yaw_deg
    return BlockCheck(slot, block, error, yaw, tilt, standing, ok)


def test_passing_checks_give_no_failure():
    assert check_failure([check("L1-a", "B1"), check("L1-b", "B2")], STRUCTURE, TOL) is None


def test_a_block_off_its_slot_names_slot_block_distance_and_tolerance():
    checks = [check("L1-a", "B1"), check("L1-b", "B3", error=0.0142)]
    assert check_failure(checks, STRUCTURE, TOL) == (
        "slot L1-b: block B3 ended 14.2 mm from its slot (tolerance 5.0 mm)"
    )


def test_a_fallen_turned_block_lists_every_problem_and_the_other_failed_slots():
    checks = [check("L1-a", "B1", yaw=25.0, tilt=35.0), check("L1-b", "B2", error=0.05)]
    assert check_failure(checks, STRUCTURE, TOL) == (
        "slot L1-a: block B1 turned 25.0° from the slot's yaw (tolerance 5.0°), "
        "not standing (tilt 35°, tolerance 10.0°); 1 more slot failed the check: L1-b"
    )


def test_a_slot_without_a_block_of_its_size_is_named():
    failure = check_failure([check("L1-a", "B1")], STRUCTURE, TOL)
    assert failure == "slot L1-b: no block of its size near it"


def test_a_nan_error_is_a_failure_not_a_pass():
    failure = check_failure(
        [check("L1-a", "B1", error=math.nan, ok=False), check("L1-b", "B2")], STRUCTURE, TOL
    )
    assert failure == (
        "slot L1-a: block B1 failed the check (nan mm from its slot, 0.2° yaw error, tilt 0°)"
    )
