"""The world model: beliefs change only through its event methods, readers get frozen
snapshots, and nothing in it assumes one arm."""

from __future__ import annotations

import dataclasses

import pytest

from assemblyrl.loop.world import Belief, Sighting, WorldModel, same_place
from assemblyrl.metrics import Verdict
from assemblyrl.structures import resolve_structure
from assemblyrl.types import BlockPose, Pose
from assemblyrl.workcell import CellLayout

STRUCTURE = resolve_structure("tower:1")  # two slots, L1-a then L1-b


def world(agents=("arm",)) -> WorldModel:
    return WorldModel(STRUCTURE, CellLayout(), agents)


def verdict_for(w: WorldModel, slot_id: str) -> Verdict:
    pose = w.layout.slot_pose(STRUCTURE.slot(slot_id))
    return Verdict(slot_id, pose, 0.0, 0.0, True)


def test_a_block_found_is_loose_until_taken_then_believed_where_it_is_placed():
    w = world()
    w.fed(STRUCTURE.ids)
    block = BlockPose("D1", Pose(-0.2, -0.2, 0.0075, 0.3))
    w.found([block])
    assert list(w.loose) == ["D1"] and w.empty(STRUCTURE) == ["L1-a", "L1-b"]
    assert w.taken("D1") == block and not w.loose
    verdict = verdict_for(w, "L1-a")
    w.in_place(block, verdict)
    assert w.placed["L1-a"].pose == verdict.pose and w.verdicts["L1-a"] is verdict
    assert w.empty(STRUCTURE) == ["L1-b"]
    assert w.standing == [(verdict.pose, block.spec)]
    w.knocked("L1-a")
    assert w.empty(STRUCTURE) == ["L1-a", "L1-b"] and "L1-a" in w.verdicts


def test_a_snapshot_does_not_change_with_the_world_and_cannot_be_changed():
    w = world()
    w.fed(["L1-a"])
    before = w.snapshot()
    w.fed(["L1-b"])
    w.placed_in("L1-a", BlockPose("D1", Pose(0.0, 0.0, 0.0075, 0.0)))
    w.set_down("D2", Pose(0.1, 0.1, 0.0075, 0.0))
    assert before.active == {"L1-a"} and not before.placed and not before.aside
    after = w.snapshot()
    assert isinstance(after, Belief) and set(after.placed) == {"L1-a"} and "D2" in after.aside
    with pytest.raises(dataclasses.FrozenInstanceError):
        after.placed = {}
    with pytest.raises(TypeError):
        after.placed["L1-b"] = after.placed["L1-a"]  # a read-only mapping
    assert after.empty(STRUCTURE) == ["L1-b"]  # readers ask a snapshot what they ask the world


def test_what_each_arm_holds_is_kept_per_arm():
    w = world(agents=("left", "right"))
    assert w.holds == {"left": None, "right": None}
    w.grasped("left", "D1")
    w.grasped("right", "D2")
    w.grasped("left", None)
    assert w.snapshot().holds == {"left": None, "right": "D2"}


def test_set_aside_spots_last_until_the_next_search():
    w = world()
    w.set_down("D1", Pose(0.1, 0.1, 0.0075, 0.0))
    w.sighted(Sighting())
    assert not w.aside
    w.set_down("D1", Pose(0.1, 0.1, 0.0075, 0.0))
    w.found([])
    assert not w.aside


def test_blocked_descents_and_slides_are_counted_where_they_happened():
    w = world()
    block = BlockPose("D1", Pose(-0.2, -0.2, 0.0075, 0.3))
    w.descent_blocked((-0.2, -0.2))
    w.descent_blocked((-0.205, -0.2))  # 5 mm off: the same block
    w.descent_blocked((0.1, 0.1))
    assert w.blocked_at(block) == 2
    w.slid_away((-0.2, -0.2))
    assert w.slid_from((-0.2, -0.21)) == 1 and w.slid_from((0.0, 0.0)) == 0


def test_a_loose_block_lying_in_an_empty_slot_must_go_first():
    w = world()
    slot = STRUCTURE.slot("L1-a")
    place = w.layout.slot_pose(slot)
    knocked = BlockPose("D1", Pose(place.x + 0.02, place.y, place.z, place.yaw))
    elsewhere = BlockPose("D2", Pose(-0.2, -0.2, place.z, 0.3))
    w.found([elsewhere, knocked])
    assert w.in_slot("L1-a") == knocked and w.in_slots(knocked) and not w.in_slots(elsewhere)


def test_sightings_a_block_apart_in_plan_or_a_course_apart_in_height_are_two_blocks():
    a = Pose(0.0, 0.0, 0.0075, 0.0)
    assert same_place(a, Pose(0.01, 0.0, 0.0075, 0.0))
    assert not same_place(a, Pose(0.02, 0.0, 0.0075, 0.0))
    assert not same_place(a, Pose(0.0, 0.0, 0.0225, 0.0))  # resting on it
