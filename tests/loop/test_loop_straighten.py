"""Straightening what a search saw lying awkwardly: leaning blocks and blocks resting on
others are set down flat, or left for the next look where the fingers cannot come down."""

from __future__ import annotations

import math

import pytest
from loop_fakes import FakeArm, FakeEyes, blocks, logged_moves, run

from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.perception import Leaned
from assemblyrl.types import BlockPose, Pose


def test_a_leaning_block_is_set_down_flat_where_there_is_room_and_looked_for_again():
    # D2 leans 30 degrees against L1-a's block after a drop
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]  # a whole search without D2 flat
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("leaning") == 1
    at = arm.log.index("grasp block D2")
    assert arm.log[at - 1] == "descend to block D2" and "carry block D2 aside" in arm.log[at:]
    down = next(w.pose for w in sent if w.label == "lower block D2")
    # let go low over the pick area, clear of the other loose block (D1 is at x -0.2)
    length, height, tilt = 0.075, 0.015, math.radians(30)
    lowest = length / 2 * math.sin(tilt) + height / 2 * math.cos(tilt)
    assert down.z == pytest.approx(0.006 + lowest + 0.003, abs=1e-6)
    assert abs(down.y + 0.2) <= 0.135 and math.dist(down.position[:2], (-0.2, -0.2)) > 0.075
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_resting_on_another_is_set_aside_when_a_block_is_missing():
    # D1 was dropped onto D2, hiding it: a whole search sees only D1, one block up
    on_top = BlockPose("D1", Pose(-0.1, -0.2, 0.0225, 0.0))
    looks = [blocks("D1", "D2"), [on_top], [on_top], [on_top], blocks("D1", "D2")]
    arm = FakeArm(drops=(0,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("stacked") == 1
    aside = next(
        i
        for i, w in enumerate(sent)
        if w.label.startswith("carry block D1/") and "aside" in w.label
    )
    assert sent[aside - 2].pose.z == pytest.approx(0.0225 + 0.006)  # gripped where it rests
    assert sent[aside + 1].pose.z == pytest.approx(0.006 + 0.0075 + 0.003)  # let go low
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_leaning_block_the_fingers_cannot_come_down_to_is_left_for_the_next_look():
    # D2 leans after a drop; the descent to it is blocked once (on something beside it)
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], [], [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1,), blocked_descents=(2,))  # D1's, D2's, then the one to set aside
    eyes = FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning], [leaning]])
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    triggers = [r.trigger for r in done.recoveries]
    assert triggers[0] == "dropped" and triggers.count("leaning") == 2
    assert triggers[triggers.index("leaning") + 1] == "blocked"
    # it rose from the blocked descent, and the next look's leaning block was set aside
    at = arm.log.index("descend to block D2", arm.log.index("carry block D2 above slot L1-b"))
    assert arm.log[at + 1] == "rise to look again"
    assert "carry block D2 aside" in arm.log[at:]
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_blocks_seen_lying_awkwardly_in_the_last_search_are_straightened_and_looked_for_again():
    # D2 leans after a drop, seen in the second search and again in the fourth, the last
    # of `max_looks`: it is straightened once more and the next search finds it flat (it
    # used to end the episode: the blocks a search saw lying were not counted as found)
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    views = 3  # a search short of a block: the pick area, then the two views beyond it
    looks = [blocks("D1", "D2"), *[[]] * (4 * views), blocks("D2")]
    seen = [[]] * (1 + views) + [[leaning]] + [[]] * (2 * views - 1) + [[leaning]]
    arm = FakeArm(drops=(1,))
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=seen))
    triggers = [r.trigger for r in done.recoveries]
    assert done.failure is None, (done.failure, triggers)
    assert triggers.count("leaning") == 2 and "cannot finish" not in triggers
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}
