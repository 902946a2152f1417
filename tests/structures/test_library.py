"""Built-in structures: exact layouts, parametric counts, and the command-line form."""

import math

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.structures import BUILTINS, get_builtin, pyramid, tower, validate, wall
from assemblyrl.types import BlockSpec


def test_default_tower_layout():
    structure = tower()
    assert structure.name == "tower-3"
    assert [(s.id, s.position, s.yaw) for s in structure.slots] == [
        ("L1-a", (0.0, -0.025, 0.0075), 0.0),
        ("L1-b", (0.0, 0.025, 0.0075), 0.0),
        ("L2-a", (-0.025, 0.0, 0.0225), math.pi / 2),
        ("L2-b", (0.025, 0.0, 0.0225), math.pi / 2),
        ("L3-a", (0.0, -0.025, 0.0375), 0.0),
        ("L3-b", (0.0, 0.025, 0.0375), 0.0),
    ]
    assert all(slot.block == BlockSpec() for slot in structure.slots)


@pytest.mark.parametrize("n_layers", [1, 2, 4, 7])
def test_tower_has_two_blocks_a_layer(n_layers):
    structure = tower(n_layers)
    assert len(structure.slots) == 2 * n_layers
    validate(structure)


def test_tower_with_a_block_too_short_for_two_apart():
    with pytest.raises(StructureError, match="overlap"):
        tower(2, BlockSpec(size=(0.04, 0.025, 0.015)))


def test_default_wall_layout():
    structure = wall()
    assert structure.name == "wall-3x3"
    assert [(s.id, s.position) for s in structure.slots] == [
        ("C1-1", (-0.08, 0.0, 0.0075)),
        ("C1-2", (0.0, 0.0, 0.0075)),
        ("C1-3", (0.08, 0.0, 0.0075)),
        ("C2-1", (-0.056, 0.0, 0.0225)),
        ("C2-2", (0.056, 0.0, 0.0225)),
        ("C3-1", (-0.08, 0.0, 0.0375)),
        ("C3-2", (0.0, 0.0, 0.0375)),
        ("C3-3", (0.08, 0.0, 0.0375)),
    ]
    assert all(slot.yaw == 0.0 for slot in structure.slots)


def test_wall_course_sizes():
    structure = wall(5, 4)
    assert len(structure.slots) == 4 + 3 + 4 + 3 + 4
    courses = [slot.id.split("-")[0] for slot in structure.slots]
    assert [courses.count(f"C{k}") for k in range(1, 6)] == [4, 3, 4, 3, 4]


@pytest.mark.parametrize("n_bottom", [3, 4, 5, 6])
@pytest.mark.parametrize("n_layers", [1, 2, 3, 4, 6])
def test_wall_family_validates(n_layers, n_bottom):
    structure = wall(n_layers, n_bottom)
    expected = sum(n_bottom if k % 2 == 0 else n_bottom - 1 for k in range(n_layers))
    assert len(structure.slots) == expected
    validate(structure)  # no overlaps, nothing floating, every block balanced


def test_wall_of_two_carries_at_most_two_courses():
    assert len(wall(2, 2).slots) == 3
    with pytest.raises(StructureError, match="n_bottom=2 can have at most 2 courses"):
        wall(3, 2)


def test_wall_with_too_wide_a_gap_is_refused():
    wall(3, 3, gap=0.03)
    # Gaps wider than the blocks' overlap leave the middle of the top course unsupported.
    with pytest.raises(StructureError, match="slot 'C3-2' is floating"):
        wall(3, 3, gap=0.05)


@pytest.mark.parametrize("n_bottom", [1, 2, 3, 5])
def test_pyramid_courses(n_bottom):
    structure = pyramid(n_bottom)
    assert len(structure.slots) == n_bottom * (n_bottom + 1) // 2
    top = structure.slots[-1]
    assert top.id == f"C{n_bottom}-1"
    assert top.position[0] == 0.0
    if n_bottom > 1:
        assert structure.supports[top.id] == {f"C{n_bottom - 1}-1", f"C{n_bottom - 1}-2"}


def test_pyramid_of_three_supports():
    assert {key: set(value) for key, value in pyramid().supports.items()} == {
        "C1-1": set(),
        "C1-2": set(),
        "C1-3": set(),
        "C2-1": {"C1-1", "C1-2"},
        "C2-2": {"C1-2", "C1-3"},
        "C3-1": {"C2-1", "C2-2"},
    }


@pytest.mark.parametrize(
    ("spec", "count", "name"),
    [
        ("tower", 6, "tower-3"),
        ("tower:4", 8, "tower-4"),
        ("wall", 8, "wall-3x3"),
        ("wall:3x3", 8, "wall-3x3"),
        ("wall:5x4", 18, "wall-5x4"),
        ("pyramid", 6, "pyramid-3"),
        ("pyramid:4", 10, "pyramid-4"),
        (" Wall:2X5 ", 9, "wall-2x5"),
    ],
)
def test_get_builtin(spec, count, name):
    structure = get_builtin(spec)
    assert len(structure.slots) == count
    assert structure.name == name


def test_registry_lists_the_families():
    assert set(BUILTINS) == {"tower", "wall", "pyramid"}


def test_unknown_builtin_lists_the_known_ones():
    with pytest.raises(StructureError, match=r"unknown built-in structure 'castle'.*tower.*wall"):
        get_builtin("castle")


@pytest.mark.parametrize(
    ("spec", "pattern"),
    [
        ("tower:0", r"tower needs n_layers to be an integer >= 1, got 0"),
        ("wall:3x1", r"wall needs n_bottom to be an integer >= 2, got 1"),
        ("wall:abc", r"bad parameters 'abc' .* expected wall:LxC"),
        ("wall:3", r"bad parameters '3' .* expected wall:LxC"),
        ("tower:", r"bad parameters '' .* expected tower:N"),
        ("tower:-1", r"bad parameters '-1'"),
        ("pyramid:2x2", r"bad parameters '2x2' .* expected pyramid:N"),
    ],
)
def test_bad_builtin_parameters(spec, pattern):
    with pytest.raises(StructureError, match=pattern):
        get_builtin(spec)


def test_builders_refuse_bad_arguments():
    with pytest.raises(StructureError, match="n_layers"):
        tower(True)
    with pytest.raises(StructureError, match="gap"):
        wall(gap=-0.001)
    with pytest.raises(StructureError, match="n_bottom"):
        pyramid(0)
