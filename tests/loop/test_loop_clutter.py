"""The clutter recovery: something no block's face explains is gripped at its top and let go
high, so that it falls flat."""

from __future__ import annotations

import pytest
from loop_fakes import FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.perception import Clutter
from assemblyrl.types import Pose


def test_something_no_block_explains_standing_high_is_gripped_at_its_top_and_let_go_high():
    # D2 is dropped and lands on its end: a look sees no block, but something 75 mm high and
    # 15 mm wide at its top. It is gripped 10 mm below its top, lifted a block's length
    # higher than a carry travels (it may hang by its whole length) and let go half a
    # length higher than low over a clear spot, so it falls over; the next look finds it flat
    standing = Clutter(Pose(-0.25, 0.0, 0.075, 0.3), 0.015, 0.004)
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, clutter=[[], [standing], [standing], [standing]])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "clutter" in [r.trigger for r in done.recoveries]
    (grip,) = [w.pose for w in sent if w.label == "descend to block clutter"]
    assert grip.position[:2] == pytest.approx((-0.25, 0.0)) and grip.z < 0.075
    (aside,) = [w.pose for w in sent if w.label == "carry block clutter aside"]
    (carry,) = [w.pose for w in sent if w.label == "carry block D1 above slot L1-a"]
    assert aside.z >= carry.z + 0.075
    (let_go,) = [w.pose for w in sent if w.label == "lower block clutter"]
    # its lowest point may be a block's length below the fingers: let go half a length up
    assert let_go.z >= 0.075 + 0.075 / 2
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_something_standing_where_the_arm_cannot_reach_is_left_not_tried():
    # the wall's slip seed 30910: something 145 mm high seen by the arm's own base, where the
    # grip's first move took a joint past its limit and the episode ended; it is noticed and
    # left where it is, and the run goes on
    near = FakeArm().base_position[:2]
    standing = Clutter(Pose(near[0] + 0.04, near[1], 0.145, 0.0), 0.015, 0.004)
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, clutter=[[], [standing], [standing], [standing]])
    arm = FakeArm(drops=(1,), min_reach=0.15)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    reach = [r for r in done.recoveries if r.trigger == "clutter"]
    assert reach and all("out of the arm's reach" in r.detail for r in reach)
    assert not any("block clutter" in label for label in arm.log)
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}
