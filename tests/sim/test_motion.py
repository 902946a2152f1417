"""Time-optimal motion in the cell: within the limits, blended, and traced for anyone to check."""

import numpy as np
import pytest

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import Hooks, run_episode
from assemblyrl.experiments.runs import RunRequest, run_and_report
from assemblyrl.perception import CAPTURE_SPEED, view_move
from assemblyrl.pipeline import RunConfig
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.trace import JointTrace, check_trace
from assemblyrl.sim.world import Cell
from assemblyrl.skills import Action, Motion, Waypoint
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockSpec, Pose

pytestmark = pytest.mark.sim

PANDA = ARMS["panda"].model()


def traced(config: RunConfig, seed: int):
    trace = JointTrace()
    record = run_episode(config, seed, Hooks(on_cell=trace.attach))
    return record, trace


def test_a_traced_episode_stays_within_the_arms_limits():
    record, trace = traced(RunConfig(resolve_structure("tower:1")), 3)
    assert record.success, record.failure
    rows = trace.array()
    assert np.allclose(np.diff(rows[:, 0]), 0.002)  # one row per physics step
    check = check_trace(rows, PANDA.velocity_limits, PANDA.acceleration_limits)
    assert check.worst_velocity <= 1.0
    assert check.worst_acceleration <= 1.1
    # and it is fast: the slowest joints run at their limit somewhere
    assert check.worst_velocity > 0.95


def test_the_speed_scale_scales_the_motion():
    structure = resolve_structure("tower:1")
    full, _ = traced(RunConfig(structure), 3)
    half, trace = traced(RunConfig(structure, motion=MotionConfig(speed_scale=0.5)), 3)
    assert half.success, half.failure
    assert half.timesteps > 1.5 * full.timesteps
    check = check_trace(trace.array(), PANDA.velocity_limits, PANDA.acceleration_limits)
    assert check.worst_velocity <= 0.5
    assert check.worst_acceleration <= 0.5 * 1.1


def test_the_constant_profile_is_kept_and_slower():
    structure = resolve_structure("tower:1")
    optimal = run_episode(RunConfig(structure), 3)
    constant = run_episode(RunConfig(structure, motion=MotionConfig("constant")), 3)
    assert constant.success, constant.failure
    assert constant.timesteps > 1.1 * optimal.timesteps
    # its speeds follow the speed scale too
    half = run_episode(RunConfig(structure, motion=MotionConfig("constant", 0.5)), 3)
    assert half.success and half.timesteps > 1.5 * constant.timesteps


def test_a_travel_into_a_descent_passes_its_waypoint_moving_and_the_fingers_open_meanwhile():
    with Cell() as cell:
        cell.add_block("B1", BlockSpec(), Pose(-0.2, -0.2, 0.0075, 0.0))
        arm = SimManipulator(cell)
        cell.gripper.reset(0.0)
        opened = arm.grip(0.037, "open for block B1", wait=False)
        assert opened.ok and opened.timesteps == 0  # it does not wait ...
        above = Waypoint(Action.MOVE, "above", Pose(-0.2, -0.2, 0.03, 0.0), motion=Motion.TRAVEL,
                         through=True)  # fmt: skip
        down = Waypoint(Action.MOVE, "down", Pose(-0.2, -0.2, 0.0135, 0.0), motion=Motion.LINE)
        passed = arm.move(above, following=down)
        assert passed.ok, passed.failure
        speed = np.linalg.norm([s[1] for s in cell.client.getJointStates(cell.arm.body, range(7))])
        assert speed > 0.1  # no stop at the waypoint
        assert cell.gripper.width() == pytest.approx(0.037, abs=1e-3)  # ... and is open by then
        reached = arm.move(down)
        assert reached.ok and reached.position_error < 0.002


def test_a_view_passed_on_the_way_is_passed_slowly_heading_for_the_next_travel():
    with Cell() as cell:
        arm = SimManipulator(cell)
        retreat = Pose(-0.2, 0.125, 0.028, 0.0)  # where a placement in L1-a ends
        assert arm.move(Waypoint(Action.MOVE, "retreat", retreat, motion=Motion.TRAVEL)).ok
        view = Pose(-0.27, 0.125, 0.042, 0.0)
        after = Waypoint(Action.MOVE, "above", Pose(-0.2, -0.2, 0.05, 0.3), motion=Motion.TRAVEL)
        passed = arm.move(view_move(view, "look", passing=True), following=after)
        assert passed.ok and passed.position_error < 0.003
        # the tool's planned velocity as it passes (forward kinematics of the joints' motion)
        reference, ik, h = cell.controller.reference, cell.controller.ik, 1e-4
        here = ik.forward(reference.q)[0]
        velocity = (ik.forward(reference.q + h * reference.dq)[0] - here) / h
        assert np.linalg.norm(velocity) == pytest.approx(CAPTURE_SPEED, rel=0.05)  # slow ...
        toward = np.asarray(after.pose.position) - here
        assert velocity @ toward > 0  # ... and already on its way
        # stopping instead: at rest at the view
        with Cell() as other:
            arm = SimManipulator(other)
            assert arm.move(Waypoint(Action.MOVE, "retreat", retreat, motion=Motion.TRAVEL)).ok
            still = arm.move(view_move(view, "look"), following=after)
            assert still.ok and not other.controller.reference.moving


def test_the_cli_trace_is_a_csv_anyone_can_check(tmp_path):
    path = tmp_path / "trace.csv"
    request = RunRequest(
        structure="tower:1", state="truth", seed=3, out=tmp_path / "run", trace=path
    )
    result = run_and_report(request, quiet=True)
    header = path.read_text().splitlines()[0]
    assert header == "t,q1,q2,q3,q4,q5,q6,q7,gripper_width"
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    assert rows[0, 0] == 0.0 and rows[-1, 0] >= result.records[0].timesteps * 0.04
    check = check_trace(rows, PANDA.velocity_limits, PANDA.acceleration_limits)
    assert check.worst_velocity <= 1.0 and check.worst_acceleration <= 1.1
