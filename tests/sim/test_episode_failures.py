"""Every episode that fails says why: which block, which action, what was measured.

Validation now refuses the structures below; with it bypassed, they are the physical failures
that used to end with success "no" and an empty failure column.
"""

import math
import re

import numpy as np
import pytest

import assemblyrl.episode as episode
from assemblyrl.episode import run_episode
from assemblyrl.pipeline import MAX_ATTEMPTS, RunConfig
from assemblyrl.structures import Structure, resolve_structure
from assemblyrl.tasks import Tolerances
from assemblyrl.types import BlockSpec, Slot

pytestmark = pytest.mark.sim
CUBE = BlockSpec(size=(0.025, 0.025, 0.025))


@pytest.fixture
def unvalidated(monkeypatch):
    monkeypatch.setattr(episode, "validate", lambda *args, **kwargs: None)


def one(block: BlockSpec) -> Structure:
    return Structure("one", (Slot("a", (0.0, 0.0, block.size[2] / 2), 0.0, block),))


def cubes(gap: float) -> Structure:
    slots = (
        Slot("a", (0.0, 0.0, 0.0125), 0.0, CUBE),
        Slot("b", (0.0, 0.025 + gap, 0.0125), 0, CUBE),
    )
    return Structure("cubes", slots)


def test_all_actions_done_but_blocks_off_their_slots_names_slot_and_tolerance():
    # a 0.01 mm tolerance no real placement meets; the open loop does not look, the scorer does
    tower = resolve_structure("tower:1")
    config = RunConfig(tower, tolerances=Tolerances(position=1e-5), inspect=False)
    record = run_episode(config, 3)
    assert not record.success
    assert all(step.failure is None for step in record.steps)
    assert re.match(
        r"slot L1-[ab]: block B[12] ended \d+\.\d+ mm from its slot \(tolerance 0\.010 mm\)",
        record.failure,
    )


def test_the_closed_loop_sees_the_same_misplacement_and_gives_up_after_its_attempts():
    tower = resolve_structure("tower:1")
    record = run_episode(RunConfig(tower, tolerances=Tolerances(position=1e-5)), 3)
    assert not record.success
    assert re.fullmatch(
        rf"slot L1-a: {MAX_ATTEMPTS} carries failed; the last: slot L1-a: block B1 ended "
        r"\d+\.\d+ mm from its slot \(tolerance 0\.010 mm\)",
        record.failure,
    )
    assert [r.trigger for r in record.recoveries] == ["misplaced"] * MAX_ATTEMPTS


def test_a_heavy_block_slipping_out_is_the_failure(unvalidated):
    record = run_episode(RunConfig(one(BlockSpec(mass=5.0)), inspect=False), 100)
    assert not record.success
    assert re.fullmatch(
        r"(lift|carry) block B1.*: the block slipped out of the fingers "
        r"\(they closed to \d+\.\d mm\)",
        record.failure,
    )
    assert record.steps[-1].failure == record.failure


def test_a_block_wider_than_the_stroke_fails_at_the_opening(unvalidated):
    record = run_episode(RunConfig(one(BlockSpec(size=(0.075, 0.07, 0.015))), inspect=False), 100)
    assert record.failure == (
        "open for block B1: 82.0 mm asked for, outside the gripper's stroke of 0 to 80.0 mm"
    )


def test_fingers_blocked_by_a_close_neighbour_fail_the_release(unvalidated):
    # 5 mm is no room for a 16 mm finger: on this layout the fingers jam against the neighbour
    # (on seed 100 they push it 1.3 mm aside instead, which its check tolerates)
    record = run_episode(RunConfig(cubes(0.005), inspect=False), 101)
    assert re.fullmatch(
        r"release block B2: the fingers stopped at \d+\.\d mm of the 35\.0 mm asked for",
        record.failure,
    )


def test_a_neighbour_knocked_aside_by_the_fingers_fails_the_check(unvalidated):
    record = run_episode(RunConfig(cubes(0.01), inspect=False), 100)
    assert all(step.failure is None for step in record.steps)
    assert re.fullmatch(
        r"slot a: block B1 ended \d+\.\d mm from its slot \(tolerance 5\.0 mm\).*", record.failure
    )


def test_blocks_are_judged_at_rest_and_a_block_still_moving_is_not_judged():
    from assemblyrl.sim.scorer import REST_STEPS, settle_blocks
    from assemblyrl.sim.world import Cell
    from assemblyrl.types import Pose

    cell = Cell("panda")
    try:
        spec = BlockSpec((0.075, 0.025, 0.015))
        cell.add_block("B1", spec, Pose(-0.2, 0.15, 0.0075, 0.0))  # on the table
        steps, unsettled = settle_blocks(cell, 1.0)
        assert unsettled is None and REST_STEPS <= steps < 25
        cell.add_block("B2", spec, Pose(-0.2, -0.15, 0.3, 0.0))  # 30 cm up: it falls
        steps, unsettled = settle_blocks(cell, 0.08)  # two control steps: still falling
        assert steps == 2
        assert re.fullmatch(
            r"the blocks were not at rest 0\.08 s after the assembly ended: block B2 moved "
            r"at \d+ mm/s, turning \d+ deg/s",
            unsettled,
        )
        steps, unsettled = settle_blocks(cell, 5.0)  # it lands and comes to rest
        assert unsettled is None and steps < 5.0 / cell.clock.dt
    finally:
        cell.close()


def test_rest_is_measured_from_the_poses_not_read_from_the_solver():
    # a block resting on another's edge can report 13 deg/s from the solver while it turns
    # 0.01 deg/s: the motion between two poses a control step apart is what is judged
    import pybullet as pb

    from assemblyrl.sim.scorer import _fastest

    dt = 0.04
    here = (np.zeros(3), np.asarray(pb.getQuaternionFromEuler((0.0, 0.0, 0.0))))
    crept = (np.array([2e-7, 0.0, 0.0]), np.asarray(pb.getQuaternionFromEuler((4e-6, 0.0, 0.0))))
    assert _fastest({"B1": here}, {"B1": crept}, dt) is None
    slid = (np.array([0.001, 0.0, 0.0]), here[1])  # 1 mm in a step: 25 mm/s
    block, speed, turn = _fastest({"B1": here}, {"B1": slid}, dt)
    assert block == "B1" and speed == pytest.approx(0.025) and turn == pytest.approx(0.0)
    rolled = (here[0], np.asarray(pb.getQuaternionFromEuler((math.radians(2.0), 0.0, 0.0))))
    block, speed, turn = _fastest({"B1": here}, {"B1": rolled}, dt)
    assert turn == pytest.approx(math.radians(2.0) / dt, rel=1e-6)
    assert _fastest({}, {"B1": slid}, dt) is None  # a block added since: not judged
