"""The dismantle recovery: searches that come short of blocks placed and lost again (a look
found them out of their slots, and no search has seen every block since) have each picked
where its slot is, highest first, and set aside, before the robot says the structure cannot
be finished."""

from __future__ import annotations

import math
from dataclasses import dataclass

from loop_fakes import FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.structures import resolve_structure
from assemblyrl.types import ActionResult, BlockPose, Pose
from assemblyrl.workcell import CellLayout

TOWER = resolve_structure("tower:2")  # L1-a, L1-b, then L2-a, L2-b on them


@dataclass
class HeapEyes(FakeEyes):
    """Eyes that never see block `lost` again once it is let go in its slot (it lies in a
    heap on the build that no look makes out) until the arm has let go of it aside."""

    arm: FakeArm | None = None
    lost: str = "D3"
    later: tuple = ()  # the blocks still loose then, not yet carried

    def look(self, backend, view, specs, known=(), build=None):
        if f"let go of block {self.lost}" in self.arm.log:
            aside = BlockPose(self.lost, Pose(-0.1, -0.25, 0.0075, 0.0))
            self.looks = [[aside, *blocks(*self.later)]]
        elif f"release block {self.lost}" in self.arm.log:
            self.looks = [blocks(*self.later)]
        return super().look(backend, view, specs, known, build)


def heap(structure=TOWER, lost="D3", ids=("D1", "D2", "D3", "D4"), arm=None):
    """An episode whose block `lost`, let go in its slot, is seen covered there (its glance,
    its slot's view, and again once what rests on it was looked for: then it is knocked)."""
    arm = arm or FakeArm()
    sent = logged_moves(arm)
    before = ids.index(lost)
    eyes = HeapEyes(
        [blocks(*ids)],
        hidden=[0.0] * before + [0.9] * 3,
        offsets=[0.0] * before + [0.03] * 3,
        arm=arm,
        lost=lost,
        later=ids[before + 1 :],
    )
    done, *_ = run(arm=arm, eyes=eyes, structure=structure)
    return done, arm, sent


def test_a_block_lost_on_the_build_is_picked_where_it_was_placed_and_built_again():
    done, arm, sent = heap()
    assert done.failure is None, done.failure
    knocked = [(r.slot, r.block) for r in done.recoveries if r.trigger == "knocked"]
    assert knocked == [("L2-a", "D3")]
    # the searches came short of it before it was picked where its slot is; none said the
    # structure could not be finished
    triggers = [r.trigger for r in done.recoveries]
    assert "too few blocks" in triggers and "cannot finish" not in triggers
    slot = CellLayout().slot_pose(TOWER.slot("L2-a"))
    descents = [w.pose for w in sent if w.label == "descend to block D3"]
    blind = [p for p in descents if math.dist(p.position[:2], slot.position[:2]) < 1e-9]
    assert len(blind) == 1
    assert blind[0].z > slot.z  # gripped at its own height, on the course below
    # set aside in the pick area, found there by the next search and built in again
    assert "let go of block D3" in arm.log
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L2-a", "L2-a", "L2-b"]


def test_a_blind_pick_that_closes_on_nothing_is_tried_once_noticed_as_nothing():
    arm = FakeArm()
    grip = arm.grip

    def nothing_where_d3_was_placed(width, label, min_hold=None, wait=True):
        if label == "grasp block D3" and "release block D3" in arm.log:
            arm.log.append(label)
            arm.width = 0.0
            return ActionResult(label, 1, f"{label}: nothing was held", width=0.0)
        return grip(width, label, min_hold, wait)

    arm.grip = nothing_where_d3_was_placed
    done, arm, _ = heap(arm=arm)
    placed = arm.log.index("release block D3")
    assert arm.log[placed:].count("grasp block D3") == 1
    assert done.failure is not None and "cannot be finished" in done.failure
    noticed = [(r.trigger, r.block) for r in done.recoveries]
    assert ("empty grasp", "D3") not in noticed and ("dropped", "D3") not in noticed
    assert noticed[-1] == ("cannot finish", None)


def test_a_block_lost_from_the_table_is_left_to_the_search():
    # tower:1 has no course above the table: nothing is picked blind, and the robot gives up
    # once the searches come short three times alike
    done, arm, _ = heap(resolve_structure("tower:1"), "D2", ("D1", "D2"))
    assert done.failure is not None and "cannot be finished" in done.failure
    placed = arm.log.index("release block D2")
    assert "grasp block D2" not in arm.log[placed:]
