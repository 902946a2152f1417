"""Load and save structures as YAML or JSON, with errors that name the file, slot and field.

The format (lengths in metres, in the build frame; yaw in degrees, or ``yaw`` in radians)::

    name: gate
    block: {size: [0.075, 0.025, 0.015], mass: 0.05}   # default for every slot (optional)
    slots:
      - {id: left, position: [0.0, -0.03, 0.0075], yaw_deg: 0}
      - {id: right, position: [0.0, 0.03, 0.0075], yaw_deg: 0}
      - {id: top, position: [0.0, 0.0, 0.0225], yaw_deg: 90, block: {mass: 0.05}}
    after: [[right, left]]                               # optional: right after left

A block given in a slot overrides the default block field by field.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from assemblyrl.errors import StructureError
from assemblyrl.inputs import quote, read_input_file, show_path
from assemblyrl.outputs import atomic_write_text
from assemblyrl.structures.library import BUILTINS, JENGA, get_builtin
from assemblyrl.structures.spec import Structure, validate
from assemblyrl.types import BlockSpec, Slot

SUFFIXES = (".yaml", ".yml", ".json")

#: A structure file is a few kilobytes; anything this large is not one (and would be slow).
MAX_STRUCTURE_BYTES = 4 << 20
#: Names and slot ids appear in every message and report, so they are kept short and printable.
MAX_NAME_CHARS = 80
MAX_ID_CHARS = 64

_TOP_KEYS = ("name", "block", "slots", "after")
_SLOT_KEYS = ("id", "position", "yaw_deg", "yaw", "block")
_BLOCK_KEYS = ("size", "mass")


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that reads 1e-3 as a number (as YAML 1.2 does) and refuses
    duplicate keys, which plain PyYAML would silently overwrite."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        self.flatten_mapping(node)  # resolve << merge keys first, as SafeLoader does
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, (str, int, float)):
                continue  # SafeLoader reports unhashable keys itself
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _mapping(value: Any, where: str, what: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    """Check that a value is a mapping (its keys are checked by `_check_keys`)."""
    if not isinstance(value, dict):
        raise StructureError(
            f"{where}: {what} must be a mapping with keys {', '.join(allowed)}, got {_got(value)}"
        )
    return value


def _check_keys(value: dict[str, Any], where: str, allowed: tuple[str, ...]) -> None:
    unknown = [key for key in value if key not in allowed]
    if unknown:
        raise StructureError(
            f"{where}: unknown key {quote(unknown[0])}; allowed keys: {', '.join(allowed)}"
        )


def _got(value: Any) -> str:
    return "nothing (the file is empty)" if value is None else quote(value)


def _label(value: Any, where: str, field: str, limit: int) -> str:
    """A name or slot id: a non-empty string of printable characters, at most `limit` long."""
    if not isinstance(value, str) or not value.strip():
        raise StructureError(
            f"{where}: field '{field}' must be a non-empty string, got {quote(value)}"
        )
    if not value.isprintable() or len(value) > limit:
        raise StructureError(
            f"{where}: field '{field}' must be at most {limit} printable characters (no tabs "
            f"or line breaks), got {quote(value)}"
        )
    return value


def _required(mapping: dict[str, Any], key: str, where: str) -> Any:
    if key not in mapping:
        raise StructureError(f"{where}: missing required field '{key}'")
    return mapping[key]


def _number(value: Any, where: str, field: str) -> float:
    """A finite int or float (not a bool, not a string) as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StructureError(f"{where}: field '{field}' must be a number, got {quote(value)}")
    try:
        number = float(value)  # an int with hundreds of digits overflows here
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise StructureError(f"{where}: field '{field}' must be finite, got {quote(value)}")
    return number


def _vector(value: Any, length: int, where: str, field: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != length:
        raise StructureError(
            f"{where}: field '{field}' must be a list of {length} numbers, got {quote(value)}"
        )
    return tuple(_number(v, where, f"{field}[{i}]") for i, v in enumerate(value))


def load_structure(path: str | os.PathLike[str]) -> Structure:
    """Read a structure file (JSON for ``.json``, YAML for ``.yaml`` or ``.yml``) and validate
    it.

    Raises:
        StructureError: one line naming the file, and where it applies the slot id or index
            and the field: for a missing or broken file, a wrong key or value, or anything
            `validate` refuses.
    """
    path = Path(path)
    text = _read(path)  # first: a missing or unreadable file says so, whatever its name
    if path.suffix.lower() not in SUFFIXES:
        raise StructureError(
            f"{show_path(path)}: a structure file's name ends with .yaml, .yml or .json, not "
            f"'{path.suffix or '(none)'}'; rename it (YAML .yaml, JSON .json)"
        )
    data = _parse(path, text)
    structure = _structure_from(path, data)
    try:
        validate(structure)
    except StructureError as exc:
        raise StructureError(f"{show_path(path)}: {exc}") from None
    return structure


def _read(path: Path) -> str:
    data = read_input_file(path, "structure file", StructureError, MAX_STRUCTURE_BYTES)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise StructureError(
            f"{show_path(path)}: not a text file (byte {exc.start} is not UTF-8); a structure "
            "file is YAML or JSON text"
        ) from None


def _parse(path: Path, text: str) -> Any:
    where = show_path(path)
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text, object_pairs_hook=_json_object(where))
        return yaml.load(text, Loader=_Loader)
    except json.JSONDecodeError as exc:
        raise StructureError(
            f"{where}: broken JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    except yaml.YAMLError as exc:
        raise StructureError(f"{where}: broken YAML{_yaml_where(exc)}") from None
    except RecursionError:
        raise StructureError(f"{where}: nested too deeply to be a structure file") from None
    except (ValueError, OverflowError) as exc:  # a 5000-digit number, a 30th of February
        raise StructureError(f"{where}: unreadable value: {quote(str(exc))}") from None


def _json_object(where: str):
    """A JSON object hook that refuses duplicate keys, which `json` would overwrite."""

    def build(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        result: dict[str, Any] = {}
        for key, value in pairs:
            if key in result:
                raise StructureError(f"{where}: duplicate key {quote(key)} in a JSON object")
            result[key] = value
        return result

    return build


def _yaml_where(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    problem = quote(" ".join(problem.split()))[1:-1]
    if mark is None:
        return f": {problem}"
    return f" at line {mark.line + 1}, column {mark.column + 1}: {problem}"


def _structure_from(path: Path, data: Any) -> Structure:
    where = show_path(path)
    top = _mapping(data, where, "the top level", _TOP_KEYS)
    _check_keys(top, where, _TOP_KEYS)
    name = _label(top.get("name", path.stem[:MAX_NAME_CHARS]), where, "name", MAX_NAME_CHARS)
    default = _block(top["block"], JENGA, f"{where}: field 'block'") if "block" in top else JENGA
    entries = _required(top, "slots", where)
    if not isinstance(entries, list):
        raise StructureError(
            f"{where}: field 'slots' must be a list of slots, got {quote(entries)}"
        )
    slots = tuple(_slot(entry, i, default, where) for i, entry in enumerate(entries, start=1))
    after = _after(top.get("after", []), where)
    return Structure(name, slots, after)


def _slot(entry: Any, number: int, default: BlockSpec, file: str) -> Slot:
    where = f"{file}: slot #{number}"
    entry = _mapping(entry, where, "a slot", _SLOT_KEYS)
    slot_id = _label(_required(entry, "id", where), where, "id", MAX_ID_CHARS)
    where = f"{file}: slot '{slot_id}' (#{number})"
    _check_keys(entry, where, _SLOT_KEYS)
    position = _vector(_required(entry, "position", where), 3, where, "position")
    if "yaw_deg" in entry and "yaw" in entry:
        raise StructureError(f"{where}: give either 'yaw_deg' or 'yaw' (radians), not both")
    if "yaw" in entry:
        yaw = _number(entry["yaw"], where, "yaw")
        if abs(yaw) > math.tau:  # degrees written where radians go (yaw: 90)
            raise StructureError(
                f"{where}: field 'yaw' is {yaw:g} rad, more than a full turn; 'yaw' is in "
                f"radians: for degrees write yaw_deg: {yaw:g}"
            )
    else:
        yaw = math.radians(_number(entry.get("yaw_deg", 0.0), where, "yaw_deg"))
    block = (
        _block(entry["block"], default, f"{where}: field 'block'") if "block" in entry else default
    )
    return Slot(slot_id, position, yaw, block)


def _block(value: Any, default: BlockSpec, where: str) -> BlockSpec:
    block = _mapping(value, where, "a block", _BLOCK_KEYS)
    _check_keys(block, where, _BLOCK_KEYS)
    size = _vector(block["size"], 3, where, "size") if "size" in block else default.size
    mass = _number(block["mass"], where, "mass") if "mass" in block else default.mass
    return BlockSpec(size, mass)


def _after(value: Any, where: str) -> tuple[tuple[str, str], ...]:
    if not isinstance(value, list):
        raise StructureError(f"{where}: field 'after' must be a list of [later, earlier] pairs")
    pairs = []
    for i, pair in enumerate(value, start=1):
        ok = isinstance(pair, list) and len(pair) == 2
        if not ok or not all(isinstance(name, str) and name for name in pair):
            raise StructureError(
                f"{where}: after #{i} must be a [later, earlier] pair of slot ids, "
                f"got {quote(pair)}"
            )
        pairs.append((pair[0], pair[1]))
    return tuple(pairs)


def save_structure(structure: Structure, path: str | os.PathLike[str]) -> None:
    """Validate a structure and write it atomically (temp file, then rename).

    Loading the file gives back an equal `Structure`.

    Args:
        structure: the structure to save.
        path: where to write; ``.json`` writes JSON, ``.yaml`` or ``.yml`` writes YAML.

    Raises:
        StructureError: for another suffix, or an invalid structure.
    """
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise StructureError(f"{path}: a structure file must end with {', '.join(SUFFIXES)}")
    validate(structure)
    data = _to_data(structure)
    if path.suffix.lower() == ".json":
        text = json.dumps(data, indent=2) + "\n"
    else:
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    _write_atomic(path, text)


def _write_atomic(path: Path, text: str) -> None:
    try:
        atomic_write_text(path, text)
    except OSError as exc:
        raise StructureError(f"{path}: cannot write the structure file: {exc}") from None


def _to_data(structure: Structure) -> dict[str, Any]:
    default = Counter(slot.block for slot in structure.slots).most_common(1)[0][0]
    data: dict[str, Any] = {"name": structure.name, "block": _block_data(default)}
    data["slots"] = [_slot_data(slot, default) for slot in structure.slots]
    if structure.after:
        data["after"] = [list(pair) for pair in structure.after]
    return data


def _slot_data(slot: Slot, default: BlockSpec) -> dict[str, Any]:
    data: dict[str, Any] = {"id": slot.id, "position": [float(v) for v in slot.position]}
    degrees = math.degrees(slot.yaw)
    # Degrees are easier to read, but only kept where they convert back to the same radians.
    for candidate in (round(degrees, 9), degrees):
        if math.radians(candidate) == slot.yaw:
            data["yaw_deg"] = candidate
            break
    else:
        data["yaw"] = float(slot.yaw)
    if slot.block != default:
        data["block"] = _block_data(slot.block)
    return data


def _block_data(block: BlockSpec) -> dict[str, Any]:
    return {"size": [float(v) for v in block.size], "mass": float(block.mass)}


def names_file(spec: object) -> bool:
    """Whether `resolve_structure(spec)` reads a file (rather than building a built-in or
    taking a `Structure` as it is)."""
    if isinstance(spec, os.PathLike):
        return True
    if not isinstance(spec, str):
        return False
    text = spec.strip()
    if Path(text).suffix.lower() in SUFFIXES:
        return True
    return text.partition(":")[0].strip().lower() not in BUILTINS and Path(text).is_file()


def _file_shown(spec: str | os.PathLike[str]) -> str:
    return show_path(spec if isinstance(spec, os.PathLike) else spec.strip())


@contextlib.contextmanager
def naming_the_file(spec: object) -> Iterator[None]:
    """Structure errors raised inside name the file `spec` is, if it is one.

    Validation against a robot happens after loading, on the Structure alone; this puts the
    file's name back in front of its messages.
    """
    try:
        yield
    except StructureError as exc:
        if not names_file(spec) or str(exc).startswith(_file_shown(spec)):
            raise
        raise StructureError(f"{_file_shown(spec)}: {exc}") from None


#: what names a structure: a built-in's name or a file's (a str), a file (a path), or the
#: `Structure` itself
StructureSpec = str | os.PathLike[str] | Structure


def resolve_structure(spec: StructureSpec) -> Structure:
    """A structure from a command-line argument or a caller's value.

    A `Structure` is checked (`validate`) and taken as it is; a path (`pathlib.Path`) is a
    structure file. A string ending with ``.yaml``, ``.yml`` or ``.json`` is a file; otherwise
    a known built-in name (``tower``, ``wall:3x3``, ...) is the built-in; otherwise an
    existing file is loaded.

    Raises:
        StructureError: if the spec is none of these, or the structure is invalid.
    """
    if isinstance(spec, Structure):
        validate(spec)
        return spec
    if isinstance(spec, os.PathLike):
        return load_structure(spec)
    if not isinstance(spec, str):
        raise StructureError(
            "a structure is a built-in's name (tower, wall:3x3), a structure file or a "
            f"Structure, got {type(spec).__name__} {quote(spec)}"
        )
    text = spec.strip()
    if not text:
        raise StructureError("the structure is empty; name a built-in (tower, wall:3x3) or a file")
    path = Path(text)
    if path.suffix.lower() in SUFFIXES:
        return load_structure(path)
    if text.partition(":")[0].strip().lower() in BUILTINS:
        return get_builtin(text)
    if path.exists():  # a folder or a pipe, too: say what is wrong with it
        return load_structure(path)
    raise StructureError(
        f"'{spec}' is neither a built-in structure ({', '.join(BUILTINS)}; e.g. tower:4, "
        f"wall:3x3) nor a structure file (ending with {', '.join(SUFFIXES)})"
    )


def structure_json(spec: StructureSpec) -> str | dict[str, Any]:
    """How a request's structure is written into a run's ``config.json``: a name or a file as
    given, a `Structure` as the data a structure file holds (so the run can be repeated)."""
    if isinstance(spec, Structure):
        return _to_data(spec)
    return os.fspath(spec) if isinstance(spec, os.PathLike) else spec


def structure_label(spec: StructureSpec) -> str:
    """A request's structure in one word for a report: the name or file as given, or the
    `Structure`'s name."""
    if isinstance(spec, Structure):
        return spec.name
    return os.fspath(spec) if isinstance(spec, os.PathLike) else spec
