import math

import pytest

from assemblyrl.tasks import Tolerances, check_block, reward, success
from assemblyrl.types import BlockSpec, Pose

TARGET = Pose(0.0, 0.0, 0.0075, 0.5)
TOL = Tolerances()
JENGA = BlockSpec()


def check(actual, tilt=0.0, spec=JENGA, tol=TOL):
    return check_block("s", "b", actual, tilt, TARGET, spec, tol)


def test_within_tolerance_passes():
    assert (TOL.position, TOL.yaw_deg) == (0.005, 5.0)  # 5 mm and 5 degrees, strict
    c = check(Pose(0.0035, 0.0035, 0.0075, 0.5 + math.radians(4.9)))
    assert c.ok and c.standing
    assert c.position_error_m == pytest.approx(math.hypot(0.0035, 0.0035))
    assert c.yaw_error_deg == pytest.approx(4.9)
    assert not check(Pose(0.0, 0.0, 0.0075, 0.5 + math.radians(5.1))).ok


def test_position_beyond_tolerance_fails():
    assert not check(Pose(0.0051, 0.0, 0.0075, 0.5)).ok


def test_height_error_counts():
    assert not check(Pose(0.0, 0.0, 0.0075 + 0.015, 0.5)).ok  # landed on top of something


def test_yaw_is_compared_modulo_the_blocks_symmetry():
    assert check(Pose(0.0, 0.0, 0.0075, 0.5 + math.pi)).yaw_error_deg == pytest.approx(
        0.0, abs=1e-9
    )
    assert not check(Pose(0.0, 0.0, 0.0075, 0.5 + math.pi / 2)).ok
    square = BlockSpec(size=(0.03, 0.03, 0.03))
    assert check(Pose(0.0, 0.0, 0.0075, 0.5 + math.pi / 2), spec=square).ok


def test_a_fallen_block_is_not_standing():
    c = check(Pose(0.0, 0.0, 0.0075, 0.5), tilt=math.radians(80))
    assert not c.standing and not c.ok


def test_tolerances_are_configurable():
    tight = Tolerances(position=0.001, yaw_deg=1.0)
    assert not check(Pose(0.002, 0.0, 0.0075, 0.5), tol=tight).ok
    assert check(Pose(0.0005, 0.0, 0.0075, 0.5), tol=tight).ok


def test_success_needs_every_slot_and_every_block():
    good = check(Pose(0.0, 0.0, 0.0075, 0.5))
    bad = check(Pose(0.05, 0.0, 0.0075, 0.5))
    assert success([good], 1)
    assert not success([good], 2)  # a slot never filled
    assert not success([good, bad], 1)
    assert not success([], 1)
    assert not success([good, good], 2)  # two checks of one slot do not fill two slots


def test_reward_is_minus_timesteps():
    assert reward(531) == -531.0
