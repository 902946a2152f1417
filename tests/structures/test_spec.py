"""Support derivation, build orders and feasibility on small exact structures."""

import math

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.structures import Structure, tower, wall
from assemblyrl.types import BlockSpec, Slot

H = 0.015  # default block height

LEFT = Slot("left", (0.0, -0.03, H / 2), 0.0)
RIGHT = Slot("right", (0.0, 0.03, H / 2), 0.0)
TOP = Slot("top", (0.0, 0.0, 1.5 * H), math.pi / 2)


def gate(**kwargs) -> Structure:
    return Structure("gate", (LEFT, RIGHT, TOP), **kwargs)


def test_gate_supports():
    assert dict(gate().supports) == {
        "left": frozenset(),
        "right": frozenset(),
        "top": frozenset({"left", "right"}),
    }


def test_tower_supports_alternate_layers():
    supports = tower(4).supports
    assert supports["L1-a"] == supports["L1-b"] == frozenset()
    for layer in (2, 3, 4):
        below = frozenset({f"L{layer - 1}-a", f"L{layer - 1}-b"})
        assert supports[f"L{layer}-a"] == supports[f"L{layer}-b"] == below


def test_wall_supports_running_bond():
    assert {key: set(value) for key, value in wall(3, 3).supports.items()} == {
        "C1-1": set(),
        "C1-2": set(),
        "C1-3": set(),
        "C2-1": {"C1-1", "C1-2"},
        "C2-2": {"C1-2", "C1-3"},
        "C3-1": {"C2-1"},
        "C3-2": {"C2-1", "C2-2"},
        "C3-3": {"C2-2"},
    }


def test_contact_needs_touching_faces_within_one_millimetre():
    close = Slot("top", (0.0, 0.0, H / 2 + H + 0.0008), math.pi / 2)
    far = Slot("top", (0.0, 0.0, H / 2 + H + 0.0015), math.pi / 2)
    assert Structure("s", (LEFT, RIGHT, close)).supports["top"] == {"left", "right"}
    assert Structure("s", (LEFT, RIGHT, far)).supports["top"] == frozenset()


def test_contact_needs_more_than_one_square_millimetre():
    base = Slot("base", (0.0, 0.0, H / 2), 0.0)
    # Corner to corner: the footprints share a 0.5 mm x 1 mm = 0.5 mm² patch.
    corner = Slot("corner", (0.0745, 0.024, 1.5 * H), 0.0)
    patch = Slot("patch", (0.0745, 0.0, 1.5 * H), 0.0)  # 0.5 mm x 25 mm strip
    assert Structure("s", (base, corner)).supports["corner"] == frozenset()
    assert Structure("s", (base, patch)).supports["patch"] == {"base"}


def test_contact_polygon_is_the_footprint_intersection():
    contact = gate().contacts["top"]["left"]
    assert contact.min(axis=0) == pytest.approx([-0.0125, -0.0375])
    assert contact.max(axis=0) == pytest.approx([0.0125, -0.0175])


def test_predecessors_are_supports_and_declared():
    structure = gate(after=(("right", "left"),))
    assert structure.predecessors("right") == {"left"}
    assert structure.predecessors("left") == frozenset()
    assert structure.predecessors("top") == {"left", "right"}


def test_bottom_up_order_breaks_ties_by_height_then_file_order():
    assert Structure("g", (TOP, RIGHT, LEFT)).bottom_up_order() == ("right", "left", "top")
    assert gate().bottom_up_order() == ("left", "right", "top")


def test_bottom_up_order_follows_declared_constraints():
    assert gate(after=(("left", "right"),)).bottom_up_order() == ("right", "left", "top")


def test_bottom_up_order_respects_every_predecessor():
    structure = wall(5, 4)
    order = structure.bottom_up_order()
    assert sorted(order) == sorted(structure.ids)
    position = {slot_id: i for i, slot_id in enumerate(order)}
    for slot_id in structure.ids:
        for earlier in structure.predecessors(slot_id):
            assert position[earlier] < position[slot_id]


def test_bottom_up_order_reports_a_cycle():
    structure = gate(after=(("right", "left"), ("left", "right")))
    with pytest.raises(StructureError, match=r"'gate'.*cycle: '(left|right)' after"):
        structure.bottom_up_order()


def test_feasible_follows_supports_and_declared_order():
    structure = gate(after=(("right", "left"),))
    assert structure.feasible(frozenset()) == ("left",)
    assert structure.feasible(frozenset({"left"})) == ("right",)
    assert structure.feasible(frozenset({"left", "right"})) == ("top",)
    assert structure.feasible(frozenset(structure.ids)) == ()
    assert gate().feasible(frozenset()) == ("left", "right")


def test_feasible_refuses_unknown_slots():
    with pytest.raises(StructureError, match="no slot 'roof'"):
        gate().feasible(frozenset({"roof"}))


def test_slot_lookup_and_ids():
    structure = gate()
    assert structure.ids == ("left", "right", "top")
    assert structure.slot("top") is TOP
    with pytest.raises(StructureError, match=r"'gate' has no slot 'roof'.*left, right, top"):
        structure.slot("roof")


def test_lists_become_tuples():
    structure = Structure("gate", [LEFT, RIGHT, TOP], [["right", "left"]])
    assert structure.slots == (LEFT, RIGHT, TOP)
    assert structure.after == (("right", "left"),)
    assert hash(structure) == hash(gate(after=(("right", "left"),)))


def test_translated_moves_every_slot():
    moved = gate().translated((0.5, -0.1, 0.02))
    assert moved.slot("top").position == pytest.approx((0.5, -0.1, 1.5 * H + 0.02))
    assert moved.slot("top").yaw == TOP.yaw
    assert moved.slot("left").block == BlockSpec()
    assert gate().slot("top").position == TOP.position
