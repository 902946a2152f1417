"""Every problem `validate` refuses, one test each, and the near misses it accepts."""

import math

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.structures import Structure, validate
from assemblyrl.types import BlockSpec, Reach, Slot

H = 0.015  # default block height
L = 0.075  # default block length


def on_table(slot_id: str, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> Slot:
    return Slot(slot_id, (x, y, H / 2), yaw)


def gate(top_y: float = 0.0) -> Structure:
    top = Slot("top", (0.0, top_y, 1.5 * H), math.pi / 2)
    return Structure("gate", (on_table("left", y=-0.03), on_table("right", y=0.03), top))


def refuse(structure: Structure, pattern: str, **kwargs) -> None:
    with pytest.raises(StructureError, match=pattern) as info:
        validate(structure, **kwargs)
    message = str(info.value)
    assert message.startswith(f"structure '{structure.name}': ")
    assert "\n" not in message


def test_valid_gate_passes():
    validate(gate())


def test_empty_structure():
    refuse(Structure("nothing", ()), "no slots")


def test_duplicate_ids():
    refuse(Structure("dup", (on_table("a"), on_table("a", x=0.1))), r"'a' is used by 2 slots")


def test_empty_id():
    refuse(Structure("blank", (on_table(""),)), r"slot #1 has id ''")


@pytest.mark.parametrize("size", [(0.075, 0.0, 0.015), (0.075, 0.025, -0.015)])
def test_non_positive_size(size):
    slot = Slot("a", (0.0, 0.0, 0.0075), 0.0, BlockSpec(size=size))
    refuse(Structure("flat", (slot,)), r"slot 'a' block size .* 3 positive numbers")


def test_non_positive_mass():
    slot = Slot("a", (0.0, 0.0, 0.0075), 0.0, BlockSpec(mass=0.0))
    refuse(Structure("light", (slot,)), r"slot 'a' block mass 0.0 kg must be positive")


def test_non_finite_position():
    slot = Slot("a", (math.nan, 0.0, 0.0075), 0.0)
    refuse(Structure("nan", (slot,)), r"slot 'a' position .* not 3 finite numbers")


def test_overlap_names_both_slots():
    structure = Structure("overlap", (on_table("a"), on_table("b", x=0.05)))
    refuse(structure, r"slots 'a' and 'b' overlap: .* 625 mm² in xy and 15.0 mm in z")


def test_crossed_blocks_overlap():
    structure = Structure("cross", (on_table("a"), on_table("b", yaw=math.pi / 2)))
    refuse(structure, r"slots 'a' and 'b' overlap")


def test_touching_and_slightly_penetrating_blocks_do_not_overlap():
    validate(Structure("touch", (on_table("a"), on_table("b", x=L))))
    validate(Structure("press", (on_table("a"), on_table("b", x=L - 0.0004))))
    refuse(Structure("press", (on_table("a"), on_table("b", x=L - 0.0006))), "overlap")


def test_floating_slot():
    structure = Structure("float", (on_table("base"), Slot("top", (0.0, 0.0, 2.5 * H), 0.0)))
    refuse(structure, r"slot 'top' is floating: its bottom is at z = 30.0 mm")


def test_slot_beside_a_lower_block_is_floating():
    lifted = Slot("side", (0.2, 0.0, 1.5 * H), 0.0)
    refuse(Structure("side", (on_table("base"), lifted)), r"slot 'side' is floating")


def test_slot_below_the_table():
    refuse(Structure("sunk", (Slot("a", (0.0, 0.0, 0.0), 0.0),)), r"slot 'a' goes below the table")


def test_centre_of_mass_outside_support():
    top = Slot("top", (0.05, 0.0, 1.5 * H), 0.0)  # overhangs its base by 50 mm
    refuse(
        Structure("tip", (on_table("base"), top)),
        r"slot 'top' would tip over: its centre of mass \(x, y\) = \(50.0 mm, 0.0 mm\) .* 'base'",
    )


def test_balance_needs_one_millimetre_margin():
    # The base ends at x = 37.5 mm: 2 mm inside is stable, 0.5 mm inside is not.
    stable = Slot("top", (0.0355, 0.0, 1.5 * H), 0.0)
    edge = Slot("top", (0.037, 0.0, 1.5 * H), 0.0)
    validate(Structure("ok", (on_table("base"), stable)))
    refuse(Structure("edge", (on_table("base"), edge)), r"slot 'top' would tip over")


def test_centre_over_the_gap_between_two_supports_is_stable():
    # The top's centre is over neither support, but inside the hull of both contacts.
    validate(gate())
    # Moved 50 mm along y it rests on 'right' alone, with its centre past that block's edge.
    refuse(gate(top_y=0.05), r"slot 'top' would tip over: .* support on 'right'$")


def test_after_unknown_slot():
    structure = Structure("g", gate().slots, after=(("roof", "left"),))
    refuse(structure, r"constraint 'roof' after 'left' names unknown slot 'roof'")


def test_after_not_a_pair():
    structure = Structure("g", gate().slots, after=(("top",),))
    refuse(structure, r"constraint \('top',\) is not a \(later, earlier\) pair")


def test_cycle_in_declared_constraints():
    structure = Structure("g", gate().slots, after=(("right", "left"), ("left", "right")))
    refuse(structure, r"cycle: '(left|right)' after '(left|right)' after")


def test_cycle_through_supports():
    structure = Structure("g", gate().slots, after=(("left", "top"),))
    refuse(structure, r"cycle: .*'top' after 'left'")


REACH = Reach(base=(0.0, 0.0, 0.0), min_radius=0.1, max_radius=0.8, max_height=0.6)


def test_out_of_reach_gives_the_distance():
    structure = Structure("far", (on_table("near"), on_table("far", x=2.0)))
    refuse(
        structure,
        r"slot 'far' is out of reach: .* is 2.400 m from the robot base",
        reach=REACH,
        build_origin=(0.4, 0.0, 0.0),
    )


def test_reach_uses_the_build_origin():
    validate(gate(), reach=REACH, build_origin=(0.4, 0.0, 0.0))
    refuse(gate(), r"slot 'left' is out of reach: .* is 0.030 m", reach=REACH)
    refuse(gate(), r"slot 'left' is out of reach", reach=REACH, build_origin=(0.4, 0.0, 0.6))


def test_plain_half_offset_wall_is_refused():
    # Why the built-in wall does not use a plain half-offset bond: the top course's end
    # blocks would have their centre of mass right at the edge of their support.
    pitch = L + 0.005
    bottom = [on_table(f"C1-{i}", x=(i - 2) * pitch) for i in (1, 2, 3)]
    middle = [Slot(f"C2-{i}", (s * pitch / 2, 0.0, 1.5 * H), 0.0) for i, s in ((1, -1), (2, 1))]
    top = [Slot(f"C3-{i}", ((i - 2) * pitch, 0.0, 2.5 * H), 0.0) for i in (1, 2, 3)]
    refuse(Structure("bond", (*bottom, *middle, *top)), r"slot 'C3-1' would tip over")
