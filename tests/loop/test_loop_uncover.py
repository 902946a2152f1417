"""The uncover recovery: what rests on the build, hiding a placed block, is set aside and the
blocks it hid are looked at again."""

from __future__ import annotations

import pytest
from loop_fakes import FakeArm, FakeEyes, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockPose, Pose
from assemblyrl.viewpoints import inspection_view
from assemblyrl.workcell import CellLayout


def test_a_knocked_block_taken_out_uncovers_the_ones_it_rested_on_for_a_look():
    # tower:2: L1-a, L1-b, then L2-a on both; the fourth carry (L2-b) drops its block, and
    # the look again finds L2-a's block knocked 30 mm: the blocks it rested on are looked at
    structure = resolve_structure("tower:2")
    loose = [BlockPose(b, Pose(-0.3 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in
             enumerate(("D1", "D2", "D3", "D4"))]  # fmt: skip
    eyes = FakeEyes([loose, [*loose[3:], BlockPose("K", Pose(-0.1, -0.2, 0.0075, 0.0))]],
                    offsets=[0.0, 0.0, 0.0, 0.03, 0.0, 0.0])  # fmt: skip
    done, _, _, verdicts = run(arm=FakeArm(drops=(3,)), eyes=eyes, structure=structure)
    assert done.failure is None
    looked = [(v.slot, v.ok) for v in verdicts]
    assert looked[:3] == [("L1-a", True), ("L1-b", True), ("L2-a", True)]
    # after the drop: L2-a knocked, then L1-a and L1-b (now uncovered) looked at again
    assert looked[3:6] == [("L2-a", False), ("L1-a", True), ("L1-b", True)]
    assert [r.trigger for r in done.recoveries][:2] == ["dropped", "knocked"]
    # L2-a's block is somewhere about the build until a look finds it: the views of L1-a and
    # L1-b clear it as if it stood (lower, the way between them could sweep through it)

    after = [view for target, view in eyes.views if target.z < 0.01][-2:]
    for slot, view in zip(("L1-a", "L1-b"), after, strict=True):
        clear = inspection_view(structure, CellLayout(), FakeArm(), slot, ["L2-a"], view.yaw)
        lower = inspection_view(structure, CellLayout(), FakeArm(), slot, [], view.yaw)
        assert view.z == pytest.approx(clear.z) and view.z > lower.z + 0.01


def test_a_block_hidden_by_one_fallen_on_it_stays_placed_until_that_one_is_set_aside():
    # tower:2: the fourth carry (L2-b) drops its block onto L2-a's: the look again sees 30 %
    # of L2-a's top hidden by something resting on it, and the rest 30 mm off. L2-a stays
    # filled (so L1-a and L1-b, under it, stay covered, not judged from their hidden tops);
    # the look over the build finds the block resting there, which is set aside, and L2-a
    # is looked at again: in place
    structure = resolve_structure("tower:2")
    loose = [BlockPose(b, Pose(-0.3 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in
             enumerate(("D1", "D2", "D3", "D4"))]  # fmt: skip
    on_top = BlockPose("R", Pose(-0.2, 0.15, 0.0375, 0.4))  # on L2-a's block, turned
    aside = BlockPose("A", Pose(-0.1, -0.2, 0.0075, 0.0))
    # what shows of L2-a's top is seen 30 mm off, 30 % of it hidden
    eyes = FakeEyes(
        [loose, [on_top], [aside]], offsets=[0.0] * 3 + [0.03], hidden=[0.0] * 3 + [0.3]
    )
    arm = FakeArm(drops=(3,))
    done, _, _, verdicts = run(arm=arm, eyes=eyes, structure=structure)
    assert done.failure is None
    assert [(v.slot, v.ok, v.hidden) for v in verdicts][3:5] == [
        ("L2-a", False, True),
        ("L2-a", True, False),
    ]
    assert [r.trigger for r in done.recoveries] == ["dropped", "covered", "stacked"]
    assert "carry block R/2 aside" in arm.log
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L2-a", "L2-b"]
    # the look over the build finds nothing to take off, and L2-a is still hidden: it is
    # emptied as a knocked one is (then L1-a and L1-b are looked at), not believed placed
    eyes = FakeEyes(
        [loose, [], [aside, BlockPose("K", Pose(-0.1, -0.25, 0.0075, 0.0))]],
        offsets=[0.0] * 3 + [0.03, 0.03],
        hidden=[0.0] * 3 + [0.3, 0.3],
    )
    done, _, _, verdicts = run(arm=FakeArm(drops=(3,)), eyes=eyes, structure=structure)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries][:3] == ["dropped", "covered", "knocked"]
    assert [(v.slot, v.hidden) for v in verdicts][3:7] == [
        ("L2-a", True),
        ("L2-a", True),
        ("L1-a", False),
        ("L1-b", False),
    ]
    assert [s for _, s in done.order][3:] == ["L2-a", "L2-b"]
    # the block that fell lies on its side on L2-a's: it is set aside, gripped across its
    # thickness, and L2-a, looked at again, is in place
    on_side = BlockPose("S", Pose(-0.2, 0.15, 0.0425, 0.4))  # its 25 mm width standing
    eyes = FakeEyes(
        [loose, [], [aside]],
        offsets=[0.0] * 3 + [0.03],
        hidden=[0.0] * 3 + [0.3],
        fallen=[[], [on_side], []],
    )
    arm = FakeArm(drops=(3,))
    done, _, _, verdicts = run(arm=arm, eyes=eyes, structure=structure)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "covered", "fallen"]
    assert "lies on a side on the build" in done.recoveries[2].detail
    assert "carry block S aside" in arm.log
    assert [(v.slot, v.ok) for v in verdicts][3:5] == [("L2-a", False), ("L2-a", True)]
