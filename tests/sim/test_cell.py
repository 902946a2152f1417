import math

import numpy as np
import pytest

from assemblyrl.errors import ConfigError
from assemblyrl.sim.motion import POSITION_TOLERANCE
from assemblyrl.sim.world import Cell, CellLayout, sample_layout
from assemblyrl.structures.geometry import overlap_area, rectangle
from assemblyrl.types import BlockSpec, Pose

pytestmark = pytest.mark.sim


def test_layouts_are_seeded_separate_and_inside_the_pick_area():
    layout = CellLayout()
    a = sample_layout([BlockSpec()] * 8, layout, np.random.default_rng(5))
    b = sample_layout([BlockSpec()] * 8, layout, np.random.default_rng(5))
    assert a == b
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    half = (0.0375 + layout.clearance / 2, 0.0125 + layout.clearance / 2)
    rects = [rectangle((p.x, p.y), half, p.yaw) for p in a]
    for i, r in enumerate(rects):
        assert np.all(np.abs(r - [cx, cy]) <= [sx / 2 + 1e-9, sy / 2 + 1e-9])
        assert all(overlap_area(r, other) <= 0.0 for other in rects[i + 1 :])


def test_too_many_blocks_is_a_clear_error():
    with pytest.raises(ConfigError, match="do not fit"):
        sample_layout([BlockSpec()] * 60, CellLayout(), np.random.default_rng(0), restarts=3)


@pytest.fixture
def cell():
    with Cell() as c:
        yield c


def test_unknown_robot():
    with pytest.raises(ConfigError, match="unknown robot 'ur5'"):
        Cell("ur5")


def test_linear_move_reaches_within_tolerance_and_respects_joint_speeds(cell):
    limits = np.asarray(cell.arm.model.velocity_limits)
    speeds = []
    previous = cell.controller.joint_positions()

    def record(_):
        nonlocal previous
        q = cell.controller.joint_positions()
        speeds.append(np.abs(q - previous) / cell.clock.dt)
        previous = q

    cell.clock.listeners.append(record)
    start = cell.clock.timesteps
    result = cell.controller.move_linear(Pose(-0.3, -0.25, 0.05, 1.2), 0.5, "far corner")
    assert result.ok, result.failure
    assert result.position_error <= POSITION_TOLERANCE
    assert result.angle_error <= math.radians(2)
    assert result.timesteps == cell.clock.timesteps - start == len(speeds)
    # actual (not commanded) joint speeds stay within the URDF's limits, with a small margin
    # for the tracking transient
    assert np.max(np.asarray(speeds) / limits) < 1.05


def test_straight_line_path(cell):
    cell.controller.move_linear(Pose(-0.2, -0.2, 0.15, 0.0), 0.5, "start")
    a = np.array([-0.2, -0.2, 0.15])
    b = np.array([-0.2, 0.15, 0.15])
    deviations = []

    def record(_):
        x, _ = cell.controller.tool_pose()
        t = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0, 1)
        deviations.append(np.linalg.norm(x - (a + t * (b - a))))

    cell.clock.listeners.append(record)
    assert cell.controller.move_linear(Pose(*b, 0.0), 0.5, "line").ok
    assert max(deviations) < 0.01  # the tool stays within 1 cm of the straight line


def test_unreachable_target_fails_with_a_reason(cell):
    result = cell.controller.move_linear(Pose(0.6, 0.0, 0.05, 0.0), 0.5, "too far")
    assert not result.ok
    assert "too far" in result.failure and "mm" in result.failure


def test_grasp_holds_a_block_by_friction_and_empty_grasp_fails(cell):
    cell.add_block("B1", BlockSpec(), Pose(-0.2, -0.2, 0.0075, 0.0))
    c, g = cell.controller, cell.gripper
    assert g.move(0.045, "open").ok
    assert c.move_linear(Pose(-0.2, -0.2, 0.06, 0.0), 0.5, "above").ok
    assert c.move_linear(Pose(-0.2, -0.2, 0.0135, 0.0), 0.25, "descend").ok
    held = g.move(0.0, "grasp", min_hold=0.0125)
    assert held.ok and held.width == pytest.approx(0.025, abs=0.002)
    assert held.timesteps > 3  # the fingers take simulated time
    assert c.move_linear(Pose(-0.2, -0.2, 0.1, 0.0), 0.25, "lift").ok
    pose, _ = cell.block_state("B1")
    assert pose.z > 0.08  # lifted with the gripper, not left on the table
    assert g.move(0.045, "open").ok
    cell.clock.tick(25)
    assert cell.block_state("B1")[0].z == pytest.approx(0.0075, abs=1e-3)  # it fell back
    empty = g.move(0.0, "grasp nothing", min_hold=0.0125)
    assert not empty.ok and "nothing was held" in empty.failure


def test_a_cube_on_any_face_stands_and_a_jenga_block_on_its_side_does_not():
    import pybullet as p

    from assemblyrl.sim.world import pose_and_tilt

    on_side = p.getQuaternionFromEuler((math.pi / 2, 0.0, 0.3))
    _, cube_tilt = pose_and_tilt((0, 0, 0.02), on_side, (0.04, 0.04, 0.04))
    _, jenga_tilt = pose_and_tilt((0, 0, 0.0125), on_side, (0.075, 0.025, 0.015))
    pose, bare_tilt = pose_and_tilt((0, 0, 0.0125), on_side)
    assert cube_tilt == pytest.approx(0.0, abs=1e-6)
    assert jenga_tilt == pytest.approx(math.pi / 2, abs=1e-6) == bare_tilt
    assert pose.yaw == pytest.approx(0.3)
    # a cube turned a little about a horizontal axis tilts by that much, whichever face is up
    tipped = p.getQuaternionFromEuler((math.pi / 2 + 0.1, 0.0, 0.0))
    assert pose_and_tilt((0, 0, 0.02), tipped, (0.04, 0.04, 0.04))[1] == pytest.approx(0.1)
