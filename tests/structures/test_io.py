"""Structure files: round trips, the example files, and every error a user can make."""

import math
import re
from pathlib import Path

import pytest

from assemblyrl.errors import StructureError
from assemblyrl.structures import (
    Structure,
    load_structure,
    pyramid,
    resolve_structure,
    save_structure,
    tower,
    validate,
    wall,
)
from assemblyrl.types import BlockSpec, Reach, Slot

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BAD = EXAMPLES / "bad"

SLOT = "{id: a, position: [0.0, 0.0, 0.0075], yaw_deg: 0}"


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refuse(path: Path, pattern: str) -> str:
    with pytest.raises(StructureError, match=pattern) as info:
        load_structure(path)
    message = str(info.value)
    assert message.startswith(str(path))
    assert "\n" not in message
    return message


def test_gate_example():
    gate = load_structure(EXAMPLES / "gate.yaml")
    assert gate.name == "gate"
    assert gate.ids == ("left", "right", "top")
    assert gate.slot("top").yaw == math.pi / 2
    assert gate.slot("top").position == (0.0, 0.0, 0.0225)
    assert gate.slot("left").block == BlockSpec()
    assert gate.after == (("right", "left"),)
    assert gate.supports["top"] == {"left", "right"}


MIXED = Structure(
    "mixed",
    (
        Slot("a", (0.0, 0.0, 0.0075), 0.1234567),
        Slot("b", (0.2, 0.0, 0.01), math.pi / 3, BlockSpec((0.05, 0.05, 0.02), 0.08)),
        Slot("c", (0.2, 0.0, 0.0275), -math.pi / 6, BlockSpec((0.05, 0.05, 0.015), 0.07)),
    ),
    after=(("b", "a"),),
)


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
@pytest.mark.parametrize("structure", [MIXED, tower(4), wall(5, 4), pyramid(3)], ids=str)
def test_round_trip_is_exact(tmp_path, structure, suffix):
    path = tmp_path / f"out{suffix}"
    save_structure(structure, path)
    assert load_structure(path) == structure
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temp file left behind


def test_save_overwrites_and_writes_readable_yaml(tmp_path):
    path = tmp_path / "gate.yaml"
    path.write_text("old", encoding="utf-8")
    save_structure(load_structure(EXAMPLES / "gate.yaml"), path)
    text = path.read_text(encoding="utf-8")
    assert "yaw_deg: 90.0" in text
    assert "after:\n- [right, left]" in text


def test_save_refuses_other_suffixes_and_invalid_structures(tmp_path):
    with pytest.raises(StructureError, match=r"must end with \.yaml, \.yml, \.json"):
        save_structure(tower(), tmp_path / "tower.txt")
    floating = Structure("f", (Slot("a", (0.0, 0.0, 0.1), 0.0),))
    with pytest.raises(StructureError, match="floating"):
        save_structure(floating, tmp_path / "f.yaml")
    assert not list(tmp_path.iterdir())


def test_save_creates_missing_folders(tmp_path):
    save_structure(tower(), tmp_path / "missing" / "tower.yaml")
    assert load_structure(tmp_path / "missing" / "tower.yaml") == tower()


def test_save_where_no_folder_can_be_made(tmp_path):
    (tmp_path / "a_file").write_text("not a folder")
    with pytest.raises(StructureError, match="cannot write"):
        save_structure(tower(), tmp_path / "a_file" / "tower.yaml")


def test_defaults_and_overrides(tmp_path):
    text = (
        "block: {size: [0.05, 0.05, 0.02], mass: 0.1}\n"
        "slots:\n"
        "  - {id: a, position: [0, 0, 1e-2]}\n"
        "  - {id: b, position: [0.2, 0, 0.01], yaw: 0.5, block: {mass: 0.2}}\n"
    )
    structure = load_structure(write(tmp_path, text, "blocks.yaml"))
    assert structure.name == "blocks"
    assert structure.slot("a") == Slot(
        "a", (0.0, 0.0, 0.01), 0.0, BlockSpec((0.05, 0.05, 0.02), 0.1)
    )
    assert structure.slot("b").yaw == 0.5
    assert structure.slot("b").block == BlockSpec((0.05, 0.05, 0.02), 0.2)


def test_missing_file(tmp_path):
    refuse(tmp_path / "nope.yaml", "no such structure file")


def test_broken_yaml_gives_the_line():
    refuse(BAD / "broken.yaml", r"broken YAML at line 6, column \d+")


def test_broken_json_gives_the_line(tmp_path):
    refuse(write(tmp_path, '{"slots": [\n  {"id": "a",}\n]}', "s.json"), r"broken JSON at line 2")


def test_duplicate_yaml_key(tmp_path):
    refuse(write(tmp_path, f"slots: [{SLOT}]\nslots: []\n"), r"line 2.*duplicate key 'slots'")


def test_top_level_not_a_mapping(tmp_path):
    refuse(write(tmp_path, "- a\n- b\n"), r"the top level must be a mapping with keys name")
    refuse(write(tmp_path, ""), r"the top level must be a mapping")


def test_unknown_slot_key():
    refuse(BAD / "unknown_key.yaml", r"slot 'a' \(#1\): unknown key 'colour'; allowed keys: id, ")


def test_unknown_top_level_key(tmp_path):
    refuse(write(tmp_path, f"slot: [{SLOT}]\n"), r"unknown key 'slot'; allowed keys: name, block")


def test_unknown_block_key(tmp_path):
    text = f"block: {{size: [0.075, 0.025, 0.015], weight: 1}}\nslots: [{SLOT}]\n"
    refuse(write(tmp_path, text), r"field 'block': unknown key 'weight'; allowed keys: size, mass")


def test_non_number():
    refuse(
        BAD / "non_number.yaml",
        r"slot 'a' \(#1\): field 'position\[1\]' must be a number, got 'abc'",
    )


@pytest.mark.parametrize(
    ("value", "pattern"),
    [
        ("true", r"field 'yaw_deg' must be a number, got True"),
        ("'90'", r"field 'yaw_deg' must be a number, got '90'"),
        (".inf", r"field 'yaw_deg' must be finite, got inf"),
        (".nan", r"field 'yaw_deg' must be finite"),
    ],
)
def test_bad_numbers(tmp_path, value, pattern):
    text = f"slots:\n  - {{id: a, position: [0, 0, 0.0075], yaw_deg: {value}}}\n"
    refuse(write(tmp_path, text), r"slot 'a' \(#1\): " + pattern)


def test_wrong_length():
    refuse(
        BAD / "wrong_length.yaml", r"slot 'a' \(#1\): field 'position' must be a list of 3 numbers"
    )


def test_wrong_block_size_length(tmp_path):
    text = "slots:\n  - {id: a, position: [0, 0, 0.0075], block: {size: [0.075, 0.025]}}\n"
    refuse(
        write(tmp_path, text), r"slot 'a' \(#1\): field 'block': field 'size' must be a list of 3"
    )


@pytest.mark.parametrize("value", ["7", "''", "[a]"])
def test_bad_ids(tmp_path, value):
    text = f"slots:\n  - {SLOT}\n  - {{id: {value}, position: [0.1, 0, 0.0075]}}\n"
    refuse(write(tmp_path, text), r"slot #2: field 'id' must be a non-empty string")


def test_missing_fields(tmp_path):
    refuse(write(tmp_path, "name: x\n"), r"missing required field 'slots'")
    refuse(
        write(tmp_path, "slots: [{id: a}]\n"), r"slot 'a' \(#1\): missing required field 'position'"
    )
    refuse(
        write(tmp_path, "slots: [{position: [0, 0, 0.0075]}]\n"),
        r"slot #1: missing required field 'id'",
    )


def test_both_yaw_fields(tmp_path):
    text = "slots: [{id: a, position: [0, 0, 0.0075], yaw: 0, yaw_deg: 0}]\n"
    refuse(write(tmp_path, text), r"slot 'a' \(#1\): give either 'yaw_deg' or 'yaw'")


def test_a_yaw_past_a_full_turn_is_refused_as_degrees_written_for_radians(tmp_path):
    text = "slots: [{id: a, position: [0, 0, 0.0075], yaw: 90}]\n"
    message = refuse(write(tmp_path, text), r"slot 'a' \(#1\): field 'yaw' is 90 rad")
    assert message.endswith("for degrees write yaw_deg: 90")
    turned = "slots: [{id: a, position: [0, 0, 0.0075], yaw: -6.2}]\n"  # within a turn: radians
    assert load_structure(write(tmp_path, turned)).slots[0].yaw == -6.2


@pytest.mark.parametrize("name", ["tower.txt", "mine", "wall.yaml.bak"])
def test_only_the_listed_suffixes_are_structure_files(tmp_path, name):
    path = write(tmp_path, f"slots: [{SLOT}]\n", name)
    suffixes = re.escape("ends with .yaml, .yml or .json, not")
    message = refuse(path, "a structure file's name " + suffixes)
    assert message.endswith("rename it (YAML .yaml, JSON .json)")
    with pytest.raises(StructureError, match=suffixes):
        resolve_structure(str(path))  # an existing file of another name: the same refusal


def test_bad_after(tmp_path):
    refuse(
        write(tmp_path, f"slots: [{SLOT}]\nafter: [[a]]\n"),
        r"after #1 must be a \[later, earlier\]",
    )
    refuse(write(tmp_path, f"slots: [{SLOT}]\nafter: [[b, a]]\n"), r"unknown slot 'b'")


def test_floating():
    refuse(BAD / "floating.yaml", r"structure 'floating': slot 'top' is floating")


def test_overlap():
    refuse(BAD / "overlap.yaml", r"structure 'overlap': slots 'a' and 'b' overlap")


def test_unstable():
    refuse(BAD / "unstable.yaml", r"structure 'unstable': slot 'top' would tip over")


def test_unreachable_example():
    structure = load_structure(BAD / "unreachable.yaml")  # geometrically fine
    reach = Reach(base=(0.0, 0.0, 0.0), min_radius=0.1, max_radius=0.8, max_height=0.6)
    validate(structure)
    with pytest.raises(StructureError, match=r"slot 'far' is out of reach: .* 2.400 m from"):
        validate(structure, reach=reach, build_origin=(0.4, 0.0, 0.0))


def test_resolve_builtin_and_files(tmp_path, monkeypatch):
    assert resolve_structure("wall:5x4") == wall(5, 4)
    assert resolve_structure(str(EXAMPLES / "gate.yaml")).name == "gate"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tower").write_text(f"slots: [{SLOT}]\n", encoding="utf-8")
    assert resolve_structure("tower") == tower()  # a built-in name wins over a bare file name


def test_resolve_missing_file(tmp_path):
    with pytest.raises(StructureError, match="no such structure file"):
        resolve_structure(str(tmp_path / "castle.yml"))


def test_resolve_neither():
    with pytest.raises(StructureError, match=r"'castle' is neither a built-in structure \(tower"):
        resolve_structure("castle")


def test_resolve_a_path_and_a_structure(tmp_path):
    path = tmp_path / "gate.yaml"
    save_structure(load_structure(EXAMPLES / "gate.yaml"), path)
    assert resolve_structure(path) == resolve_structure(str(path))  # a Path is always a file
    with pytest.raises(StructureError, match="no such structure file"):
        resolve_structure(tmp_path / "tower")  # even named as a built-in
    mine = wall(2, 2)
    assert resolve_structure(mine) is mine  # a Structure is taken as it is, once checked
    floating = Structure("floating", [Slot("a", (0.0, 0.0, 0.1), 0.0)])
    with pytest.raises(StructureError, match="floating"):
        resolve_structure(floating)


def test_resolve_refuses_other_values():
    with pytest.raises(StructureError, match=r"^a structure is a built-in's name .* got int 3$"):
        resolve_structure(3)


def test_duplicate_json_key(tmp_path):
    text = '{"slots": [{"id": "a", "id": "b", "position": [0, 0, 0.0075]}]}'
    refuse(write(tmp_path, text, "s.json"), r"duplicate key 'id' in a JSON object")
