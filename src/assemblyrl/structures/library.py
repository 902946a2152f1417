"""Built-in structures: a log-cabin tower, a running-bond wall and a pyramid, each parametric.

Every builder validates what it builds, so each structure handed out can be built block by
block with every block resting stably. `get_builtin` parses the command-line form
(``tower:4``, ``wall:3x3``, ``pyramid:4``) through the `BUILTINS` registry.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from assemblyrl.errors import StructureError
from assemblyrl.structures.checks import MAX_SLOTS
from assemblyrl.structures.spec import Structure, validate
from assemblyrl.types import BlockSpec, Slot

#: The Jenga-size block every built-in uses unless told otherwise.
JENGA = BlockSpec()

#: Gap (m) between neighbouring blocks of one course in walls and pyramids.
DEFAULT_GAP = 0.005

# In a wall, the end blocks of the short courses sit this fraction of a pitch inside the
# ends of the course below. A plain half-offset bond (0.5) would leave the end blocks of the
# course above with their centre of mass exactly on the edge of their support.
_WALL_END_INSET = 0.3


def _require_int(builder: str, name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise StructureError(f"{builder} needs {name} to be an integer >= {minimum}, got {value!r}")
    return int(value)


def _require_gap(builder: str, gap: float) -> float:
    if isinstance(gap, bool) or not isinstance(gap, (int, float)) or not 0 <= gap < math.inf:
        raise StructureError(f"{builder} needs gap to be a finite number >= 0 m, got {gap!r}")
    return float(gap)


def _course(course: int, xs: list[float], block: BlockSpec) -> tuple[Slot, ...]:
    """One course of blocks along x (yaw 0) at height ``course`` (1-based), ids C<k>-<i>."""
    z = _tidy(block.size[2] / 2 + (course - 1) * block.size[2])
    return tuple(
        Slot(f"C{course}-{i}", (_tidy(x), 0.0, z), 0.0, block) for i, x in enumerate(xs, start=1)
    )


def _tidy(value: float) -> float:
    """Round away float noise (below 1 pm) so that files and messages show clean numbers."""
    return round(float(value), 12) + 0.0


def _centred(count: int, pitch: float) -> list[float]:
    """``count`` centres ``pitch`` apart, symmetric about x = 0."""
    return [(i - (count - 1) / 2) * pitch for i in range(count)]


def _checked(structure: Structure) -> Structure:
    validate(structure)
    return structure


def tower(n_layers: int = 3, block: BlockSpec = JENGA) -> Structure:
    """A hollow log-cabin tower: two parallel blocks per layer, each layer turned 90°.

    Layer k (0-based) has its centres at z = h/2 + k·h. Even layers lie along x (yaw 0) at
    y = ±(length/2 − width/2), odd layers along y (yaw π/2) at x = ±(length/2 − width/2), so
    the outer edges of one layer are flush with the ends of the next. Ids are ``L<k>-a``
    (the negative side) and ``L<k>-b``, with k counted from 1.

    Args:
        n_layers: number of layers, at least 1.
        block: the block in every slot.

    Raises:
        StructureError: for a bad parameter, or a block too short to leave the blocks apart.
    """
    n_layers = _require_int("tower", "n_layers", n_layers, 1)
    length, width, height = block.size
    offset = length / 2 - width / 2
    slots = []
    for k in range(n_layers):
        z = height / 2 + k * height
        along_x = k % 2 == 0
        yaw = 0.0 if along_x else math.pi / 2
        for label, sign in (("a", -1.0), ("b", 1.0)):
            x, y = (0.0, sign * offset) if along_x else (sign * offset, 0.0)
            position = (_tidy(x), _tidy(y), _tidy(z))
            slots.append(Slot(f"L{k + 1}-{label}", position, yaw, block))
    return _checked(Structure(f"tower-{n_layers}", tuple(slots)))


def wall(
    n_layers: int = 3, n_bottom: int = 3, block: BlockSpec = JENGA, gap: float = DEFAULT_GAP
) -> Structure:
    """A running-bond wall along x: courses of n_bottom, n_bottom − 1, n_bottom, ... blocks.

    With pitch P = length + gap, the long courses (1st, 3rd, ...) have centres at
    x_i = (i − (C − 1)/2)·P. The short courses have C − 1 blocks whose two end blocks sit
    0.3·P inside the ends of the course below (x = ±((C − 1)/2 − 0.3)·P), the rest evenly
    spaced between, so every block keeps its centre of mass over its support. All blocks lie
    along x (yaw 0) at y = 0. Ids are ``C<course>-<i>``, both counted from 1, i from −x to +x.

    Args:
        n_layers: number of courses, at least 1.
        n_bottom: blocks in the bottom course, at least 2.
        block: the block in every slot.
        gap: gap between neighbouring blocks of a course (m).

    Raises:
        StructureError: for a bad parameter, or a wall that would not stand (a 2-block
            bottom course carries at most 2 courses: two blocks cannot both balance on one).
    """
    n_layers = _require_int("wall", "n_layers", n_layers, 1)
    n_bottom = _require_int("wall", "n_bottom", n_bottom, 2)
    pitch = block.size[0] + _require_gap("wall", gap)
    if n_bottom == 2 and n_layers > 2:
        raise StructureError(
            f"wall with n_bottom=2 can have at most 2 courses, got n_layers={n_layers}: "
            "the third course's two blocks cannot both balance on the single block below; "
            "use n_bottom >= 3"
        )
    outer = ((n_bottom - 1) / 2 - _WALL_END_INSET) * pitch
    short = [0.0] if n_bottom == 2 else list(np.linspace(-outer, outer, n_bottom - 1))
    slots: list[Slot] = []
    for course in range(1, n_layers + 1):
        xs = _centred(n_bottom, pitch) if course % 2 == 1 else short
        slots.extend(_course(course, xs, block))
    return _checked(Structure(f"wall-{n_layers}x{n_bottom}", tuple(slots)))


def pyramid(n_bottom: int = 3, block: BlockSpec = JENGA, gap: float = DEFAULT_GAP) -> Structure:
    """A pyramid along x: courses of n_bottom, n_bottom − 1, ..., 1 blocks.

    With pitch P = length + gap each course is centred on x = 0, so every block sits over
    the joint between two blocks of the course below. All blocks lie along x (yaw 0) at
    y = 0. Ids are ``C<course>-<i>``, both counted from 1, i from −x to +x.

    Args:
        n_bottom: blocks in the bottom course, at least 1.
        block: the block in every slot.
        gap: gap between neighbouring blocks of a course (m).

    Raises:
        StructureError: for a bad parameter.
    """
    n_bottom = _require_int("pyramid", "n_bottom", n_bottom, 1)
    pitch = block.size[0] + _require_gap("pyramid", gap)
    slots: list[Slot] = []
    for course in range(1, n_bottom + 1):
        slots.extend(_course(course, _centred(n_bottom - course + 1, pitch), block))
    return _checked(Structure(f"pyramid-{n_bottom}", tuple(slots)))


@dataclass(frozen=True)
class Builtin:
    """A registered built-in structure family.

    Attributes:
        build: the builder, called with the parsed integer parameters as keywords.
        params: the builder's parameter names, in the order ``name:AxB`` gives them.
        usage: the command-line form, for messages.
        summary: one line on what it builds.
        count: the number of slots the parameters give (at least), to refuse a huge
            structure before building it.
    """

    build: Callable[..., Structure]
    params: tuple[str, ...]
    usage: str
    summary: str
    count: Callable[..., int]


BUILTINS: Mapping[str, Builtin] = MappingProxyType(
    {
        "tower": Builtin(
            tower,
            ("n_layers",),
            "tower:N (N layers)",
            "hollow log-cabin tower, 2 blocks a layer",
            lambda n_layers: 2 * n_layers,
        ),
        "wall": Builtin(
            wall,
            ("n_layers", "n_bottom"),
            "wall:LxC (L courses, C blocks in the bottom course)",
            "running-bond wall, courses of C and C-1 blocks",
            lambda n_layers, n_bottom: n_layers * (n_bottom - 1),
        ),
        "pyramid": Builtin(
            pyramid,
            ("n_bottom",),
            "pyramid:N (N blocks in the bottom course)",
            "pyramid of N, N-1, ..., 1 blocks",
            lambda n_bottom: n_bottom * (n_bottom + 1) // 2,
        ),
    }
)


def get_builtin(spec: str) -> Structure:
    """Build a built-in structure from its command-line form.

    Args:
        spec: ``tower``, ``tower:N``, ``wall``, ``wall:LxC``, ``pyramid`` or ``pyramid:N``.

    Raises:
        StructureError: for an unknown name (the message lists the known ones) or bad
            parameters.
    """
    name, colon, arguments = spec.strip().partition(":")
    entry = BUILTINS.get(name.strip().lower())
    if entry is None:
        known = "; ".join(f"{key} or {b.usage}" for key, b in BUILTINS.items())
        raise StructureError(f"unknown built-in structure '{spec}'; known: {known}")
    if not colon:
        return entry.build()
    values = arguments.lower().split("x")
    if len(values) != len(entry.params) or not all(
        re.fullmatch(r"[0-9]+", v.strip()) for v in values
    ):
        raise StructureError(
            f"bad parameters '{arguments}' in built-in structure '{spec}'; expected {entry.usage}"
        )
    params = {key: int(v) for key, v in zip(entry.params, values, strict=True)}
    if entry.count(**params) > MAX_SLOTS:
        raise StructureError(
            f"built-in structure '{spec}' would have {entry.count(**params)} slots or more, "
            f"more than the {MAX_SLOTS} supported"
        )
    return entry.build(**params)
