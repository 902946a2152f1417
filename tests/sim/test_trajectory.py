"""Ruckig trajectories: they reach their targets, within the limits, blending where asked."""

import math

import numpy as np
import pytest

from assemblyrl.errors import ConfigError
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.motion import cartesian_excess
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.trajectory import (
    JointState,
    LinePath,
    PlanningFailed,
    blend_speed,
    plan_line,
    plan_stop,
    plan_travel,
)

LIMITS = ARMS["panda"].model().limits()
BOUNDS = (np.full(7, -3.0), np.full(7, 3.0))
DT = 0.04


def sampled(trajectory, step=0.002):
    ts = np.arange(0.0, trajectory.duration + 1e-12, step)
    return [trajectory.at(t) for t in ts]


def test_a_travel_reaches_its_target_with_the_velocity_asked_for_within_the_limits():
    start = JointState.at_rest(np.zeros(7))
    target, arrive = np.array([0.8, -0.3, 0.2, -0.5, 0.1, 0.4, -1.2]), np.full(7, 0.2)
    trajectory = plan_travel(start, target, arrive, LIMITS, DT, BOUNDS)
    end = trajectory.at(trajectory.duration)
    assert np.allclose(end.q, target, atol=1e-6) and np.allclose(end.dq, arrive, atol=1e-6)
    velocity, acceleration = trajectory.peaks()
    v, a, _ = LIMITS.arrays()
    assert np.all(velocity <= v + 1e-6) and np.all(acceleration <= a + 1e-6)
    # time-optimal: the slowest joint (the last, 1.2 rad at 2.61 rad/s) is at its limit a while
    assert velocity[6] == pytest.approx(v[6], rel=1e-3)
    assert trajectory.duration < 1.2 / v[6] + v[6] / a[6] + 0.05


def test_a_travel_to_where_the_arm_rests_up_to_rounding_is_no_motion_not_a_failure():
    # the look at the build of seed 20800's cube columns: the arm at its target, each joint
    # "moving" at 1e-16 rad/s (Ruckig: "error in step 2 in dof: 5 for t sync: 0.000000")
    q = np.array(
        [
            0.3715172540712957,
            -0.13238573736642995,
            -1.9441901918981528e-09,
            -2.673203055614856,
            6.977344882562759e-09,
            2.5408173138985033,
            1.156911594549735,
        ]
    )
    dq = np.array([1.98e-16, -5.72e-17, 3.31e-24, -2.78e-16, 0.0, 8.29e-16, -2.88e-16])
    target = q + np.array([0.0, 9e-17, 0.0, 4e-16, -6e-24, -4e-16, 0.0])
    limits = ARMS["panda"].model().limits()
    bounds = (np.full(7, -3.2), np.full(7, 3.9))
    trajectory = plan_travel(
        JointState(q, dq, np.zeros(7)), target, np.zeros(7), limits, DT, bounds
    )
    assert trajectory.duration == pytest.approx(0.0, abs=1e-9)
    # and the tool keeps its Cartesian limits: it does not move (no 0 / 0 to slow it down by)
    assert cartesian_excess(None, (1.0, 1.0, 1.0), trajectory) == (0.0, 0.0)


def test_a_travel_can_be_held_to_a_minimum_duration():
    start = JointState.at_rest(np.zeros(7))
    quick = plan_travel(start, np.full(7, 0.1), np.zeros(7), LIMITS, DT, BOUNDS)
    held = plan_travel(start, np.full(7, 0.1), np.zeros(7), LIMITS, DT, BOUNDS, min_duration=0.5)
    assert quick.duration < 0.5 and held.duration == pytest.approx(0.5)


def test_a_slowed_travel_scales_speed_acceleration_and_jerk():
    start = JointState.at_rest(np.zeros(7))
    target = np.full(7, 0.5)
    fast = plan_travel(start, target, np.zeros(7), LIMITS, DT, BOUNDS)
    slow = plan_travel(start, target, np.zeros(7), LIMITS, DT, BOUNDS, slow_down=2.0)
    assert slow.duration == pytest.approx(2 * fast.duration, rel=0.02)


def test_a_line_runs_its_path_from_its_entry_to_its_exit_speed():
    # a path where joint 1 turns 2 rad per metre, joint 2 turns 0.5
    s = np.linspace(0.0, 0.05, 26)
    q = np.zeros((26, 7))
    q[:, 0], q[:, 1] = 2.0 * s, 0.5 * s
    path = LinePath(s, q)
    v_max, a_max, _ = path.path_limits(LIMITS)
    assert v_max == pytest.approx(min(LIMITS.cartesian[0], LIMITS.velocity[0] / 2.0))
    assert a_max == pytest.approx(min(LIMITS.cartesian[1], LIMITS.acceleration[0] / 2.0))
    leave = blend_speed(path, LIMITS)
    assert leave == pytest.approx(min(v_max, math.sqrt(a_max * 0.05)))
    trajectory = plan_line(path, 0.0, leave, LIMITS, DT)
    end = trajectory.at(trajectory.duration)
    assert end.q[0] == pytest.approx(0.1) and end.dq[0] == pytest.approx(2.0 * leave)
    speeds = np.array([abs(x.dq[0]) for x in sampled(trajectory)])
    assert speeds.max() <= LIMITS.velocity[0] + 1e-6


def test_a_brake_stops_a_moving_arm_within_the_limits():
    moving = JointState(np.zeros(7), np.full(7, 1.5), np.zeros(7))
    brake = plan_stop(moving, LIMITS, DT)
    end = brake.at(brake.duration)
    assert np.allclose(end.dq, 0.0, atol=1e-6) and not JointState(end.q, end.dq, end.ddq).moving
    assert brake.peaks()[1].max() <= max(LIMITS.acceleration) + 1e-6


def test_every_limit_is_scaled_by_the_speed_scale():
    half = ARMS["panda"].model().limits(0.5)
    assert half.velocity == pytest.approx(tuple(v / 2 for v in LIMITS.velocity))
    assert half.jerk == pytest.approx(tuple(j / 2 for j in LIMITS.jerk))
    assert half.cartesian == pytest.approx(tuple(c / 2 for c in LIMITS.cartesian))
    assert half.finger_speed == pytest.approx(LIMITS.finger_speed / 2)


def test_an_impossible_plan_is_a_planning_failure_not_a_crash():
    start = JointState.at_rest(np.zeros(7))
    too_fast = np.full(7, 10.0)  # arriving faster than any joint may move
    with pytest.raises(PlanningFailed):
        plan_travel(start, np.full(7, 0.5), too_fast, LIMITS, DT, BOUNDS)


@pytest.mark.parametrize("scale", [0.0, 0.005, -0.5, 1.01, float("nan"), True, "1"])
def test_a_speed_scale_outside_0_1_is_refused(scale):
    with pytest.raises(ConfigError, match="speed scale"):
        MotionConfig(speed_scale=scale)


def test_an_unknown_profile_is_refused():
    with pytest.raises(ConfigError, match="unknown motion profile 'fast'"):
        MotionConfig("fast")
