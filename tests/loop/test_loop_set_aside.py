"""The set-aside recovery: a block is picked up and set down where nothing lies and the arm
reaches; one that falls on its way is looked for where it fell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from loop_fakes import FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.loop.recovery import push_over
from assemblyrl.loop.recovery.set_aside import ASIDE_BEYOND, ASIDE_CLEARANCE, aside_spot, free_spot
from assemblyrl.perception import Leaned
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockPose, BlockSpec, Pose
from assemblyrl.workcell import CellLayout


def test_a_block_that_falls_on_its_way_aside_is_noticed_and_looked_for_where_it_fell():
    # as below, D2 leans after a drop and is carried aside; on that carry too it slips out:
    # the robot notices (a fault it would otherwise not be matched to) and looks again
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1, 2))
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    dropped = [(r.slot, r.block) for r in done.recoveries if r.trigger == "dropped"]
    assert dropped == [("L1-b", "D2"), (None, "D2")]
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_on_its_side_with_no_room_to_push_it_is_set_down_where_there_is(monkeypatch):
    # D2 lies on a side where no side is free to push from (the room check says so), with
    # room for the fingers to grip it across its thickness
    lying = BlockPose("D2", Pose(-0.2, 0.0, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    monkeypatch.setattr(push_over, "_room", lambda point, known: False)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "push block D2 over" not in arm.log and "carry block D2 aside" in arm.log
    aside = next(i for i, w in enumerate(sent) if w.label == "carry block D2 aside")
    descent = sent[aside - 2]
    assert descent.label == "descend to block D2"
    assert descent.pose.z == pytest.approx(0.0125 + 0.006)  # gripped across its thickness
    down = next(w.pose for w in sent if w.label == "lower block D2")
    assert down.z == pytest.approx(0.006 + 0.0125 + 0.003)  # set down on its side, low


def test_a_block_is_set_aside_where_the_arm_reaches():
    # the spot farthest from the one other block is in the pick area's corner nearest the
    # arm's base, 0.39 m from it; an arm that reaches no nearer than 0.42 m sets it down
    # elsewhere, clear too
    layout = CellLayout()
    block = BlockPose("D2", Pose(-0.2, 0.1, 0.0125, 0.0))
    others = [(Pose(*layout.pick_center, 0.0075, 0.0), BlockSpec())]
    anywhere = free_spot(layout, block, others)
    base = FakeArm().base_position[:2]
    assert math.dist(anywhere, base) < 0.42
    reaches = lambda xy: math.dist(xy, base) >= 0.42  # noqa: E731
    spot = free_spot(layout, block, others, reaches)
    assert math.dist(spot, base) >= 0.42
    assert math.dist(spot, layout.pick_center) - 0.075 >= ASIDE_CLEARANCE
    assert free_spot(layout, block, others, lambda xy: False) is None


def test_a_block_with_no_room_in_the_pick_area_is_set_down_beside_it_clear_of_the_slots():
    # a pick area blocks fill (a person added some): D9, on the build, goes beside it, within
    # ASIDE_BEYOND of its edges, clear of every block and of every slot's place
    layout = CellLayout()
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    full = [
        (Pose(float(x), float(y), 0.0075, 0.0), BlockSpec())
        for x in np.linspace(cx - sx / 2 + 0.04, cx + sx / 2 - 0.04, 6)
        for y in np.linspace(cy - sy / 2 + 0.04, cy + sy / 2 - 0.04, 4)
    ]
    block = BlockPose("D9", Pose(-0.2, 0.125, 0.0225, 0.0))
    assert free_spot(layout, block, full) is None
    structure = resolve_structure("tower:2")
    spot = aside_spot(layout, structure, block, full, lambda xy: True)
    assert spot is not None
    inside = abs(spot[0] - cx) <= sx / 2 and abs(spot[1] - cy) <= sy / 2
    assert not inside
    assert abs(spot[0] - cx) <= sx / 2 + ASIDE_BEYOND and abs(spot[1] - cy) <= sy / 2 + ASIDE_BEYOND
    half = 0.075 / 2
    for pose, spec in full + [(layout.slot_pose(s), s.block) for s in structure.slots]:
        assert math.dist(spot, pose.position[:2]) - half - max(spec.size[:2]) / 2 >= ASIDE_CLEARANCE


def test_a_block_is_never_set_aside_where_it_lies():
    # the wall's slip seed 30837: a block seen resting on another (hidden under it, merged
    # with it in the image: no block the robot knows) lay at the pick area's free corner, was
    # set aside to that same corner, onto the same block, and seen there again, search after
    # search, until the structure was given up. Where it lies is taken as no room
    layout = CellLayout()
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    half = 0.0375
    corner = (cx - sx / 2 + half, cy - sy / 2 + half)  # the first spot of the grid
    on_top = BlockPose("D4", Pose(*corner, 0.0225, 0.0), BlockSpec())
    spot = free_spot(layout, on_top, [])
    assert spot is not None
    assert math.dist(spot, corner) >= 2 * half + ASIDE_CLEARANCE - 1e-9
