"""The closed loop in the simulated cell: each fault kind, injected once, is noticed and
recovered from; without faults the robot's verdicts match the scorer's."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet
import pytest

from assemblyrl.backends.base import run_waypoints
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import run_episode
from assemblyrl.experiments.runs import RunRequest, build_config
from assemblyrl.perception import VisionSource
from assemblyrl.sim.world import Cell
from assemblyrl.skills import set_down
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.viewpoints import look_views

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def tower1():
    return build_config(RunRequest(structure="tower:1"))


#: the symptom each fault kind shows here (a miss or a noisy frame at the first look)
SYMPTOM = {
    "drop": "dropped",
    "slip": "misplaced",
    "nudge": "misplaced",
    "miss": "too few blocks",
    "noise": "noisy image",
}


#: a seed where the dropped block lands flat and in reach (in others it lands on its side,
#: leaning, or on other blocks, and takes more recoveries; the benchmark counts them)
DROP_SEED = 1


@pytest.mark.parametrize("kind", sorted(SYMPTOM))
def test_one_fault_of_each_kind_is_detected_and_recovered(tower1, kind):
    config = replace(tower1, faults=(kind,), fault_rate=1.0, max_faults=1)
    record = run_episode(config, seed=DROP_SEED if kind == "drop" else 0)
    assert record.success, record.failure
    (fault,) = record.faults
    assert fault.kind == kind and fault.effective
    assert fault.detected and fault.trigger == SYMPTOM[kind] and fault.recovered
    assert record.recoveries[0].trigger == SYMPTOM[kind]
    assert record.extra_timesteps > 0
    # every placement judged by the robot and the scorer alike
    assert all(i.robot_ok == i.truth_ok for i in record.inspections)


def test_without_faults_each_block_is_looked_at_once_and_judged_as_the_truth(tower1):
    record = run_episode(tower1, seed=1)
    assert record.success and record.recoveries == () and record.extra_timesteps == 0
    assert [(i.slot, i.robot_ok, i.truth_ok) for i in record.inspections] == [
        ("L1-a", True, True),
        ("L1-b", True, True),
    ]
    # each block is judged from a glance as its retreat ends, without a move of its own: the
    # looks cost only the retreat's rise clear of the build (a few timesteps a block), and
    # the final check one move to the view over the build, whose frames judge both
    glances, final = (
        [s.timesteps for s in record.steps if s.kind == "inspect"][:2],
        [s.timesteps for s in record.steps if s.kind == "inspect"][2:],
    )
    assert glances == [0, 0] and len(final) == 2 and final[1] == 0 and 0 < final[0] <= 25
    open_loop = run_episode(replace(tower1, inspect=False), seed=1)
    assert open_loop.success and open_loop.inspections == ()
    assert open_loop.timesteps <= record.timesteps <= open_loop.timesteps + 2 * 4 + final[0]


def test_a_block_leaning_on_a_stack_is_seen_leaning_and_set_down_flat(tower1):
    spec = BlockSpec()
    with Cell() as cell:
        cell.add_block("B3", spec, Pose(-0.15, -0.2, 0.0075, math.pi / 2))
        cell.add_block("B2", spec, Pose(-0.15, -0.2, 0.0225, math.pi / 2))
        # B1 rests an end on the 30 mm stack's edge and the other on the table
        tilt = math.asin(0.03 / 0.075)
        x = -0.15 - 0.0125 - 0.0375 * math.cos(tilt) + 0.004
        cell.add_block("B1", spec, Pose(x, -0.2, 0.02, 0.0))
        body = cell.sim._bodies_idx["block:B1"]
        leaning = pybullet.getQuaternionFromEuler((0.0, -tilt, 0.0))
        z = 0.015 + 0.0075 * math.cos(tilt)
        cell.client.resetBasePositionAndOrientation(body, (x, -0.2, z), leaning)
        cell.clock.run(100)
        truth, truth_tilt = cell.block_state("B1")
        assert math.degrees(truth_tilt) > 15  # it leans
        arm = SimManipulator(cell)
        view = look_views(tower1.layout, arm)[0]
        seen = VisionSource(tower1.vision).look(arm, view, [spec] * 3)
        (leaned,) = seen.leaning
        assert leaned.block.pose.position == pytest.approx(truth.position, abs=0.004)
        assert math.degrees(abs(leaned.tilt - truth_tilt)) < 3
        assert math.degrees(abs(math.remainder(leaned.block.pose.yaw - truth.yaw, math.pi))) < 3
        # gripped across its width where it is, let go low over a clear spot: it lands flat
        below = 0.0375 * math.sin(leaned.tilt) + 0.0075 * math.cos(leaned.tilt)
        g = tower1.skills.grasp_above_center
        waypoints = set_down(
            "B1", leaned.block.pose, 0.025, leaned.block.pose.z + g, g + below, (-0.3, -0.25), 0.08
        )
        assert run_waypoints(arm, waypoints).failure is None
        cell.clock.run(25)
        after, after_tilt = cell.block_state("B1")
        assert math.degrees(after_tilt) < 3 and math.dist(after.position[:2], (-0.3, -0.25)) < 0.01


def test_a_block_dropped_across_the_top_of_a_placed_stack_is_seen_at_its_height(tower1):
    # B1 and B2 are placed, one on the other; B4 lies loose along B1, touching it; B3 fell on
    # them and lies turned 25 degrees across B2's top, its own top 45 mm up (three block
    # heights), overhanging B4: in colour B3 and B4 are one blob, told apart by depth, and B3
    # is seen where it is, resting on another
    spec = BlockSpec()
    placed = [Pose(-0.2, -0.2, 0.0075, 0.0), Pose(-0.2, -0.2, 0.0225, 0.0)]
    with Cell() as cell:
        for name, pose in zip(("B1", "B2"), placed, strict=True):
            cell.add_block(name, spec, pose)
        cell.add_block("B4", spec, Pose(-0.2, -0.1745, 0.0075, 0.0))
        cell.add_block("B3", spec, Pose(-0.195, -0.195, 0.0375, math.radians(25)))
        cell.clock.run(50)
        truth, _ = cell.block_state("B3")
        assert truth.z > 0.035  # it rests on B2
        arm = SimManipulator(cell)
        view = look_views(tower1.layout, arm)[0]
        known = [(pose, spec) for pose in placed]
        seen = VisionSource(tower1.vision).look(arm, view, [spec] * 4, known)
        (block,) = [b for b in seen.blocks if b.pose.z > 0.03]
        assert block.pose.position == pytest.approx(truth.position, abs=0.004)
        assert math.degrees(abs(math.remainder(block.pose.yaw - truth.yaw, math.pi))) < 3


def test_a_block_standing_on_its_end_is_seen_as_clutter_to_grip_at_its_top(tower1):
    # B1 stands on its 25 x 15 mm end: no block's face explains what the camera sees of it,
    # and it stands 75 mm high; it is reported where its top is, as narrow as the block is
    spec = BlockSpec()
    with Cell() as cell:
        cell.add_block("B1", spec, Pose(-0.25, -0.2, 0.0075, 0.3))
        body = cell.sim._bodies_idx["block:B1"]
        upright = pybullet.getQuaternionFromEuler((0.0, math.pi / 2, 0.3))
        cell.client.resetBasePositionAndOrientation(body, (-0.25, -0.2, 0.0375), upright)
        cell.clock.run(50)
        truth, tilt = cell.block_state("B1")
        assert math.degrees(tilt) > 80 and truth.z > 0.03  # it still stands
        arm = SimManipulator(cell)
        view = look_views(tower1.layout, arm)[0]
        seen = VisionSource(tower1.vision).look(arm, view, [spec] * 2)
        assert seen.blocks == () and seen.leaning == ()
        (thing,) = seen.clutter
        assert thing.top.position[:2] == pytest.approx((-0.25, -0.2), abs=0.006)
        assert thing.top.z == pytest.approx(0.075, abs=0.004)
        assert thing.width == pytest.approx(0.015, abs=0.005)


def test_a_placement_draws_one_nudge_after_its_retreat_however_often_its_release_is_made():
    # a release that caught is made again after a 3 mm lift: that lift is no retreat, and
    # draws no nudge; the retreat does, once
    from assemblyrl.sim.faults import FaultyManipulator
    from assemblyrl.skills import RELEASE, RETREAT, Action, Waypoint

    with Cell() as cell:
        cell.add_block("B1", BlockSpec(), Pose(-0.2, 0.125, 0.0075, 0.0))
        arm = FaultyManipulator(cell, {"nudge"}, 1.0, np.random.default_rng(0))

        def up(label: str, dz: float) -> None:
            here = arm.tool_pose()
            moved = arm.move(Waypoint(Action.MOVE, label, Pose(here.x, here.y, here.z + dz, 0.0)))
            assert moved.ok, moved.failure

        arm._held = "B1"  # as a grasp that caught it leaves the injector (white box)
        arm.grip(0.035, f"{RELEASE} B1")
        up("lift block B1 a little", 0.003)
        assert arm.injected == []
        arm._held = "B1"  # gripped again, and let go again
        arm.grip(0.035, f"{RELEASE} B1 again")
        up(f"{RETREAT} L1-a", 0.02)
        assert [i.kind for i in arm.injected] == ["nudge"]
        up(f"{RETREAT} L1-a", 0.02)  # nothing let go since
        assert len(arm.injected) == 1


def test_a_drop_whose_block_the_closing_fingers_catch_again_had_no_effect():
    # white box: the dropper has let go (noted the drop); as it finishes, the block is still
    # between the fingers (caught again as they closed): the fault changed nothing
    from assemblyrl.sim.faults import FaultyManipulator, _Dropper

    with Cell() as cell:
        cell.add_block("B1", BlockSpec(), Pose(-0.2, -0.2, 0.0075, 0.0))
        for caught, effective in (("B1", False), (None, True)):
            arm = FaultyManipulator(cell, {"drop"}, 1.0, np.random.default_rng(0))
            cell.between_fingers = lambda caught=caught: caught
            dropper = _Dropper(arm, "B1", np.zeros(3), np.ones(3), 0.5, "L1-a")
            dropper.released = True
            arm._note("drop", "block B1 let go 50% of the way")
            dropper.noted = 0
            dropper.finish()
            (injected,) = arm.injected
            assert injected.effective is effective
            assert ("caught again" in injected.detail) is not effective
