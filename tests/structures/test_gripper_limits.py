"""Validation refuses blocks the gripper cannot hold and slots its fingers cannot reach."""

from pathlib import Path

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.sim.robots import ARMS
from assemblyrl.structures import Structure, resolve_structure, validate
from assemblyrl.structures.spec import Hand
from assemblyrl.types import BlockSpec, Slot

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PANDA = ARMS["panda"].model().hand()
CUBE = BlockSpec(size=(0.025, 0.025, 0.025))


def refused(structure: Structure, pattern: str) -> str:
    with pytest.raises(StructureError, match=pattern) as caught:
        validate(structure, hand=PANDA)
    message = str(caught.value)
    assert "\n" not in message
    return message


def single(block: BlockSpec, name: str = "one") -> Structure:
    return Structure(name, (Slot("a", (0.0, 0.0, block.size[2] / 2), 0.0, block),))


def pair(gap: float, block: BlockSpec = CUBE, after=()) -> Structure:
    """Two blocks side by side across their width (the fingers' closing direction)."""
    width = block.size[1]
    slots = (
        Slot("a", (0.0, 0.0, block.size[2] / 2), 0.0, block),
        Slot("b", (0.0, width + gap, block.size[2] / 2), 0.0, block),
    )
    return Structure("pair", slots, after)


def test_the_panda_hand_is_its_arms_facts():
    model = ARMS["panda"].model()
    assert isinstance(PANDA, Hand)
    assert PANDA.stroke == model.max_opening == 0.08
    assert PANDA.payload == model.max_payload
    assert PANDA.fingertip_depth == model.fingertip_depth


@pytest.mark.parametrize(
    "name", ["tower", "wall", "pyramid", "tower:1", "tower:4", "wall:2x2", "wall:4x4", "pyramid:4"]
)
def test_builtins_fit_the_gripper(name):
    structure = resolve_structure(name)
    validate(structure, ARMS["panda"].model().reach, (-0.2, 0.15, 0.0), PANDA)


def test_the_gate_example_fits_the_gripper():
    validate(resolve_structure(str(EXAMPLES / "gate.yaml")), hand=PANDA)


def test_a_block_wider_than_the_stroke_allows_is_refused():
    message = refused(single(BlockSpec(size=(0.075, 0.07, 0.015))), "slot 'a' block is 70.0 mm")
    assert "fingers must open 82.0 mm, beyond the gripper's 80.0 mm stroke" in message
    validate(single(BlockSpec(size=(0.075, 0.068, 0.015))), hand=PANDA)  # 68 + 12 mm fits


def test_the_smaller_side_is_the_width_whatever_the_axes():
    validate(single(BlockSpec(size=(0.025, 0.075, 0.015))), hand=PANDA)


def test_a_block_heavier_than_the_payload_is_refused():
    refused(
        single(BlockSpec(mass=1.0)),
        r"slot 'a' block weighs 1\.000 kg, more than the 0\.300 kg the gripper's grip holds",
    )
    validate(single(BlockSpec(mass=PANDA.payload)), hand=PANDA)


def test_a_block_too_thin_for_the_fingertips_is_refused():
    message = refused(single(BlockSpec(size=(0.075, 0.025, 0.005))), "slot 'a' block is 5.0 mm")
    assert "too thin to grasp" in message and "at least 6.6 mm high" in message
    validate(single(BlockSpec(size=(0.075, 0.025, 0.007))), hand=PANDA)


def test_a_grid_of_cubes_is_refused_naming_both_slots():
    slots = tuple(
        Slot(f"c{i}{j}", (i * 0.03, j * 0.03, 0.0125), 0.0, CUBE)
        for i in range(3)
        for j in range(3)
    )
    message = refused(Structure("grid", slots), "slot 'c00' is too close to slot 'c01'")
    assert "gap 5.0 mm" in message and "leave at least 24.7 mm free beside it" in message


def test_finger_clearance_is_measured_along_the_closing_direction():
    # 24.7 mm is what the fingers, opened 10 mm wider than the block, reach beyond its sides
    refused(pair(0.023), "slot 'a' is too close to slot 'b'")
    validate(pair(0.025), hand=PANDA)
    # along the block's length the fingers (22 mm wide) are in the middle: 5 mm is plenty
    long_pair = Structure(
        "row",
        (
            Slot("a", (0.0, 0.0, 0.0075), 0.0, BlockSpec()),
            Slot("b", (0.08, 0.0, 0.0075), 0.0, BlockSpec()),
        ),
    )
    validate(long_pair, hand=PANDA)


def test_only_slots_that_may_already_be_filled_count():
    # A tall block beside a short one: released after the short one, the tall one's fingertips
    # are above the short block; released before it, the short one's fingers hit the tall one.
    tall = BlockSpec(size=(0.075, 0.025, 0.06))
    short = BlockSpec()
    slots = (
        Slot("short", (0.0, 0.0, 0.0075), 0.0, short),
        Slot("tall", (0.0, 0.035, 0.03), 0, tall),
    )
    refused(Structure("free order", slots), "slot 'short' is too close to slot 'tall'")
    validate(Structure("tall last", slots, after=(("tall", "short"),)), hand=PANDA)


def test_without_a_hand_only_geometry_is_checked():
    validate(single(BlockSpec(mass=5.0)))
