"""What a person in the cell does (`--inject remove, add, displace, occlude`): each takes
effect as described and carries its ground truth (block, slot), and the loop notices a hand
in its view and takes the frame again."""

from __future__ import annotations

import math

import numpy as np
import pytest

from assemblyrl.camera import Frame, back_project, camera_pose
from assemblyrl.perception import clear_frame, occluded
from assemblyrl.sim.faults import FaultyManipulator
from assemblyrl.sim.world import Cell
from assemblyrl.skills import RELEASE, RETREAT, Action, Waypoint
from assemblyrl.types import BlockSpec, Pose

pytestmark = pytest.mark.sim

SLOT = Pose(-0.2, 0.125, 0.0075, 0.0)  # where slot L1-a's block stands


def _placed(kind: str, cell: Cell) -> FaultyManipulator:
    """An injector of `kind` (rate 1) in `cell`, once block B1 is placed in L1-a and the arm
    retreats from it (white box: the grasp is taken as made)."""
    cell.add_block("B1", BlockSpec(), SLOT)
    cell.add_block("B2", BlockSpec(), Pose(0.1, -0.25, 0.0075, 0.3))  # loose
    arm = FaultyManipulator(cell, {kind}, 1.0, np.random.default_rng(0), most=1)
    here = arm.tool_pose()
    arm.move(Waypoint(Action.MOVE, "lower block B1 into slot L1-a", here))
    arm._held = "B1"
    arm.grip(0.035, f"{RELEASE} B1")
    moved = arm.move(
        Waypoint(Action.MOVE, f"{RETREAT} L1-a", Pose(here.x, here.y, here.z + 0.02, 0.0))
    )
    assert moved.ok, moved.failure
    return arm


def test_a_block_taken_away_leaves_the_cell_and_says_from_where():
    with Cell() as cell:
        arm = _placed("remove", cell)
        (fault,) = arm.injected
        assert fault.kind == "remove" and fault.effective
        assert fault.block not in cell.blocks and len(cell.blocks) == 1
        # B1 from its slot, or the loose B2 from the pick area
        assert (fault.block, fault.slot) in (("B1", "L1-a"), ("B2", None))


def test_a_placed_block_moved_by_hand_is_moved_and_its_slot_named():
    with Cell() as cell:
        arm = _placed("displace", cell)
        (fault,) = arm.injected
        assert (fault.kind, fault.block, fault.slot) == ("displace", "B1", "L1-a")
        pose, _ = cell.block_state("B1")
        moved = np.hypot(pose.x - SLOT.x, pose.y - SLOT.y)
        turned = abs(np.degrees(pose.yaw - SLOT.yaw))
        assert 0.0099 <= moved <= 0.0401 or 9.9 <= turned <= 45.1


def test_an_added_block_is_a_spare_in_the_pick_area_and_a_fault_only_if_it_stays_on_the_build():
    for seed in range(6):  # either place, and on the build it may roll off
        with Cell() as cell:
            cell.add_block("B1", BlockSpec(), SLOT)
            arm = FaultyManipulator(cell, {"add"}, 1.0, np.random.default_rng(0), most=1)
            arm.person = np.random.default_rng(seed)
            arm.in_slot["B1"] = "L1-a"
            arm._add()
            (fault,) = arm.injected
            assert fault.block == "X1" and "X1" in cell.blocks
            if fault.slot is None:
                assert not fault.effective and "pick area" in fault.detail
                continue
            assert fault.slot == "L1-a" and fault.effective
            arm.wait(1.0, "let it land")
            arm.capture()  # the frame after it landed tells where it rests
            (fault,) = arm.injected
            lowest = cell.client.getAABB(arm._body("X1"))[0][2]
            assert fault.effective == (lowest > 0.004)
            if fault.effective:  # on the build: on B1, the one standing block
                assert fault.slot == "L1-a" and "resting on block B1 in slot L1-a" in fault.detail


def test_a_block_dropped_over_a_covered_one_concerns_the_slot_of_the_block_it_lands_on():
    above = Pose(SLOT.x, SLOT.y, SLOT.z + 0.015, 0.0)  # B2 lies on B1, in line with it
    standing = {"B1": "L1-a", "B2": "L2-a"}
    for seed in range(12):
        with Cell() as cell:
            cell.add_block("B1", BlockSpec(), SLOT)
            cell.add_block("B2", BlockSpec(), above)
            arm = FaultyManipulator(
                cell, {"add"}, 1.0, np.random.default_rng(0), most=1, standing=standing.copy
            )
            arm.person = np.random.default_rng(seed)
            arm._add()
            (fault,) = arm.injected
            if "over block B1" not in fault.detail:
                continue
            assert fault.slot == "L1-a"  # before it lands, the block it was dropped over
            arm.wait(1.0, "let it land")
            arm.capture()
            (fault,) = arm.injected
            if fault.effective:
                assert fault.slot == "L2-a" and "resting on block B2 in slot L2-a" in fault.detail
                return
    pytest.fail("no seed dropped a block over B1 that stayed on the build")


def test_the_truth_checks_a_claim_about_a_slot():
    from assemblyrl.sim.scorer import slot_trouble
    from assemblyrl.structures.library import tower
    from assemblyrl.tasks import Tolerances
    from assemblyrl.workcell import CellLayout

    structure, layout = tower(), CellLayout()
    with Cell() as cell:
        slot = layout.slot_pose(structure.slot("L1-a"))
        cell.add_block("B1", BlockSpec(), slot)
        cell.add_block("B2", BlockSpec(), Pose(0.1, -0.25, 0.0075, 0.3))  # loose, far off

        def trouble(slot_id, filled):
            return slot_trouble(cell, structure, layout, Tolerances(), slot_id, filled)

        assert trouble("L1-a", True) is None  # a claim there is wrong: a false alarm
        assert trouble("L1-b", False) is None  # the empty slot is empty
        # believed empty, L1-a holds B1 within tolerance (a block the robot lost track of):
        # a claim that something lies in it, or stopped a block lowered into it, is right
        assert "block B1 stands in slot L1-a" in trouble("L1-a", False)
        assert "no block stands" in trouble("L1-b", True)  # believed placed: it is not
        # the block of slot L2-a, on B1 as the tower puts it but 6 mm off: L2-a's trouble,
        # not L1-a's
        upper = layout.slot_pose(structure.slot("L2-a"))
        cell.add_block("B3", BlockSpec(), Pose(upper.x + 0.006, upper.y, upper.z, upper.yaw))
        assert trouble("L1-a", True) is None and "no block stands" in trouble("L2-a", True)
        cell.remove_block("B3")
        # a loose block laid on B1's top: something rests on the block in L1-a
        cell.client.resetBasePositionAndOrientation(
            cell.block_body("B2"), (slot.x, slot.y, slot.z + 0.015), (0, 0, 0, 1)
        )
        assert "lies in slot L1-a or on its block" in trouble("L1-a", True)
        # B1 pushed 12 mm: no block stands in L1-a within tolerance
        cell.client.resetBasePositionAndOrientation(
            cell.block_body("B1"), (slot.x + 0.012, slot.y, slot.z), (0, 0, 0, 1)
        )
        assert "no block stands in slot L1-a" in trouble("L1-a", True)


def test_the_truth_checks_a_claim_that_something_lies_at_a_point():
    from assemblyrl.sim.scorer import lies_at
    from assemblyrl.structures.library import tower
    from assemblyrl.tasks import Tolerances
    from assemblyrl.workcell import CellLayout

    structure, layout = tower(), CellLayout()
    with Cell() as cell:
        slot = layout.slot_pose(structure.slot("L1-a"))
        cell.add_block("B1", BlockSpec(), slot)
        cell.add_block("B2", BlockSpec(), Pose(0.1, -0.25, 0.0075, 0.3))  # loose

        def seen(*point):
            return lies_at(cell, structure, layout, Tolerances(), point)

        assert "block B2 lies at" in seen(0.1, -0.25, 0.015)  # on the loose block's top
        # its end, 37.5 mm along its long axis, and 4 mm beyond it: the reading near an edge
        end = 0.0375 + 0.004
        assert "block B2" in seen(0.1 + end * math.cos(0.3), -0.25 + end * math.sin(0.3), 0.01)
        assert seen(0.1, -0.22, 0.015) is None  # 2 cm aside of its long side: nothing
        assert seen(0.1, -0.25, 0.03) is None  # 15 mm over its top: nothing
        assert seen(slot.x, slot.y, 0.015) is None  # B1 stands in its slot: nothing wrong


def test_the_truth_counts_a_claim_that_the_cell_holds_too_few_blocks():
    from assemblyrl.sim.scorer import blocks_short
    from assemblyrl.structures.library import tower
    from assemblyrl.tasks import Tolerances
    from assemblyrl.workcell import CellLayout

    structure, layout = tower(), CellLayout()  # 6 slots of one size
    with Cell() as cell:
        cell.add_block("B1", BlockSpec(), layout.slot_pose(structure.slot("L1-a")))
        for i in range(4):  # 4 loose for the 5 empty slots: one short
            cell.add_block(f"B{i + 2}", BlockSpec(), Pose(-0.3 + 0.06 * i, -0.2, 0.0075, 0.0))

        def short():
            return blocks_short(cell, structure, layout, Tolerances())

        assert "5 slots need" in short() and "4 lie about" in short()
        cell.add_block("B6", BlockSpec(), Pose(0.1, -0.25, 0.0075, 0.0))  # one more, anywhere
        assert short() is None
        # B1 pushed out of L1-a: 6 empty slots, 6 blocks standing in none
        cell.client.resetBasePositionAndOrientation(
            cell.block_body("B1"), (-0.2 + 0.02, 0.125, 0.0075), (0, 0, 0, 1)
        )
        assert short() is None
        cell.remove_block("B6")  # a person takes one away: short again
        assert "6 slots need" in short()


def test_a_hand_over_the_view_is_seen_and_the_frame_taken_again():
    with Cell(depth="stereo") as cell:
        arm = FaultyManipulator(cell, (), 0.0, np.random.default_rng(0))
        arm.person = np.random.default_rng(3)
        clean = arm.capture()
        hand = arm._hand_over(clean)
        (fault,) = arm.injected
        assert fault.kind == "occlude" and fault.slot is None
        share = float(fault.detail.split("%")[0].split()[-1]) / 100
        eye, rotation = camera_pose(arm.tool_pose(), arm.mount)
        points = back_project(hand.depth, arm.intrinsics, eye, rotation)
        assert 0.2 <= share <= 0.4 and occluded(hand, points, ceiling=0.1)
        points = back_project(clean.depth, arm.intrinsics, eye, rotation)
        assert not occluded(clean, points, ceiling=0.1)
        # the next frame is clear: taken again once, the scene as it is
        frame, seen, _ = clear_frame(arm, hand, ceiling=0.1)
        assert seen == 1 and not np.array_equal(frame.rgb, hand.rgb)


def test_what_stays_in_every_frame_is_part_of_the_scene_not_a_hand():
    class Blocked:
        """An arm whose camera always sees a hand (no depth reading over half the frame)."""

        def __init__(self, cell):
            self.cell, self.mount, self.intrinsics = cell, cell.mount, cell.camera

        def tool_pose(self):
            from assemblyrl.backends.sim import SimManipulator

            return SimManipulator(self.cell).tool_pose()

        def wait(self, seconds, label):
            from assemblyrl.types import ActionResult

            return ActionResult(True, 1)

        def capture(self):
            frame = self.cell.capture_frame()
            depth = frame.depth.copy()
            depth[:, : depth.shape[1] // 2] = np.nan
            return Frame(frame.rgb, depth)

    with Cell() as cell:
        arm = Blocked(cell)
        # taken again 3 times, then the last frame as it is: nothing counts as occluded
        frame, seen, steps = clear_frame(arm, arm.capture(), ceiling=0.1)
        assert seen == 0 and steps == 3 and np.isnan(frame.depth[:, 0]).all()


def test_a_miss_of_a_block_an_earlier_frame_of_the_search_showed_whole_changes_nothing():
    # every frame paints one of the two blocks under the camera out: the first paints out a
    # block no frame showed before; the second one the first showed whole changes nothing
    # unless it is the same block again; a new pick begins another search
    from assemblyrl.camera import camera_pose

    with Cell() as cell:
        arm = FaultyManipulator(cell, {"miss"}, 1.0, np.random.default_rng(0))
        eye, rotation = camera_pose(arm.tool_pose(), arm.mount)
        centre = eye - eye[2] / rotation[2, 2] * rotation[:, 2]  # under the camera's axis
        for block, dx in (("B1", -0.04), ("B2", 0.04)):
            cell.add_block(block, BlockSpec(), Pose(centre[0] + dx, centre[1], 0.0075, 0.0))
        for _ in range(4):
            arm.capture()
        shown: set[str] = set()
        for fault in arm.injected:
            assert fault.kind == "miss" and fault.effective == (fault.block not in shown)
            shown |= {"B1", "B2"} - {fault.block}  # the other was whole in that frame
        assert any(f.effective for f in arm.injected) and not all(f.effective for f in arm.injected)
        arm.grip(0.037, "open for block B1")  # a pick: the looks after it are another search
        arm.capture()
        assert arm.injected[-1].effective
