"""Every simulated action checks its own outcome and fails with a reason."""

import math
import re

import numpy as np
import pybullet
import pytest

from assemblyrl.backends.base import run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.sim.world import Cell
from assemblyrl.skills import pick_place, tip_over
from assemblyrl.types import BlockSpec, Pose

pytestmark = pytest.mark.sim


@pytest.fixture
def cell():
    with Cell() as c:
        yield c


def arm_commands(cell) -> np.ndarray:
    """The arm joint vectors sent to the motors (the clock's command log)."""
    joints = list(cell.arm.model.arm_joints)
    return np.array(
        [c[3]["targetPositions"] for c in cell.clock.command_log if list(c[2]) == joints]
    )


@pytest.mark.parametrize("width", [0.09, -0.01, math.nan])
def test_a_width_outside_the_stroke_fails_without_moving(cell, width):
    before = cell.gripper.width()
    result = cell.gripper.move(width, "open for block B1")
    assert not result.ok
    assert result.failure.startswith("open for block B1: ")
    assert "outside the gripper's stroke of 0 to 80.0 mm" in result.failure
    assert result.timesteps == 0
    assert cell.gripper.width() == pytest.approx(before, abs=1e-6)  # not clamped and moved


def test_fingers_blocked_while_opening_fail_with_the_width_they_reached(cell):
    assert cell.gripper.move(0.01, "close a little").ok
    assert cell.controller.move_linear(Pose(-0.2, -0.2, 0.02, 0.0), 0.5, "down").ok
    # two heavy blocks (the fingers' 20 N cannot push them) 25 mm either side of the tool
    for side in (-1, 1):
        pose = Pose(-0.2, -0.2 + side * 0.0375, 0.0075, 0.0)
        cell.add_block(f"W{side}", BlockSpec(mass=5.0), pose)
    result = cell.gripper.move(0.045, "open for block B1")
    assert not result.ok
    reached = result.width * 1000
    assert 10 < reached < 40
    assert result.failure == (
        f"open for block B1: the fingers stopped at {reached:.1f} mm of the 45.0 mm asked for"
    )


def test_an_unobstructed_opening_succeeds_within_a_millimetre(cell):
    result = cell.gripper.move(0.037, "release block B1")
    assert result.ok, result.failure
    assert result.width == pytest.approx(0.037, abs=1e-3)


def test_a_move_the_speed_limits_cannot_make_fails_instead_of_being_sent(cell, monkeypatch):
    # An IK that jumps joint 1 by a radian (a branch change): no shorter step makes it slower.
    solve = cell.controller.ik.solve

    def jumping(position, orientation, seed):
        q, position_error, angle_error = solve(position, orientation, seed)
        return q + np.array([1.0, 0, 0, 0, 0, 0, 0]), position_error, angle_error

    monkeypatch.setattr(cell.controller.ik, "solve", jumping)
    cell.clock.command_log = []
    start = cell.controller.joint_positions()
    result = cell.controller.move_linear(Pose(-0.2, -0.2, 0.15, 0.0), 0.5, "move above block B1")
    assert not result.ok
    assert re.match(
        r"move above block B1: the arm stopped \d+\.\d mm and \d+\.\d deg from its target: "
        r"joint panda_joint1 would have to turn at 25\.00 rad/s",
        result.failure,
    )
    assert "beyond its limit of 1.957 rad/s (90% of 2.175 rad/s)" in result.failure
    assert len(arm_commands(cell)) == 0  # nothing was sent
    assert np.allclose(cell.controller.joint_positions(), start, atol=1e-3)


def test_a_command_beyond_a_joint_limit_is_refused_not_sent(cell):
    # Turning the tool to -2.8 rad from home turns the wrist (joint 7) past its 2.967 rad stop.
    cell.clock.command_log = []
    result = cell.controller.move_linear(Pose(-0.2, -0.2, 0.15, -2.8), 0.5, "turn the wrist")
    assert not result.ok
    assert "joint panda_joint7 would go to" in result.failure
    assert "beyond its upper limit of 2.967 rad" in result.failure
    sent = arm_commands(cell)
    limits = np.array(cell.controller.ik.joint_limits)
    assert len(sent) > 0  # it moved as far as it could
    assert np.all(sent >= limits[:, 0]) and np.all(sent <= limits[:, 1])


def test_a_block_that_slips_out_is_noticed_when_it_happens(cell):
    # 5 kg is far over what friction holds (2 x 20 N x mu 1 < 5 kg x g): it falls out on the way.
    spec = BlockSpec(mass=5.0)
    start, target = Pose(-0.2, -0.2, 0.0075, 0.0), Pose(-0.2, 0.15, 0.0075, 0.0)
    cell.add_block("B1", spec, start)
    waypoints = pick_place("B1", start, "a", target, spec, 0.05)
    done = run_waypoints(SimManipulator(cell), waypoints)
    failure = done.failure
    assert failure is not None and done.lost_hold
    assert failure.startswith(("lift block B1: ", "carry block B1 above slot a: "))
    assert "the block slipped out of the fingers (they closed to" in failure
    assert cell.block_state("B1")[0].z < 0.02  # it is back on the table


def test_the_finger_facts_match_the_simulated_fingers(cell):
    model = cell.arm.model
    assert cell.controller.move_linear(Pose(-0.1, 0.0, 0.05, 0.0), 0.3, "above the table").ok
    tool_z = cell.controller.tool_pose()[0][2]
    table = cell.sim._bodies_idx["table"]
    for link in model.finger_joints:
        points = cell.client.getClosestPoints(cell.arm.body, table, 0.2, linkIndexA=link)
        depth = tool_z - min(p[8] for p in points)
        # the stored depth is the measured one, rounded up (conservative for validation)
        assert 0 <= model.fingertip_depth - depth < 2e-4


@pytest.mark.parametrize("yaw", [0.0, 1.2, 2.0])
@pytest.mark.parametrize("side", [1, -1])
def test_a_block_lying_on_its_side_is_pushed_over_onto_a_broad_face(cell, yaw, side):
    spec = BlockSpec()
    cell.add_block("B1", spec, Pose(-0.2, -0.2, 0.0075, yaw))
    body = cell.sim._bodies_idx["block:B1"]
    on_side = pybullet.getQuaternionFromEuler((math.pi / 2, 0.0, yaw))  # its width stands up
    cell.client.resetBasePositionAndOrientation(body, (-0.2, -0.2, spec.size[1] / 2), on_side)
    cell.clock.run(10)
    lying, tilt = cell.block_state("B1")
    assert math.degrees(tilt) == pytest.approx(90, abs=2)
    arm = SimManipulator(cell)
    pushes = 0
    while math.degrees(tilt) > 5 and pushes < 2:  # the loop looks again and pushes again
        # as vision reports it: a few mm and degrees off
        seen = Pose(lying.x + 0.003, lying.y - 0.003, lying.z, lying.yaw + 0.05)
        done = run_waypoints(arm, tip_over("B1", seen, spec, side, arm.fingertip_depth, 0.08))
        assert done.failure is None
        cell.clock.run(25)
        pushes += 1
        lying, tilt = cell.block_state("B1")
    assert math.degrees(tilt) < 5  # on a broad face, to be picked
    assert math.dist(lying.position[:2], (-0.2, -0.2)) < 0.06  # tipped, not flung
