"""Structures: target slots, the blocks that fill them, and the order they can be built in.

A `Structure` comes from a built-in family (`tower`, `wall`, `pyramid`, or `get_builtin` with
their command-line form) or from a YAML/JSON file (`load_structure`); `resolve_structure`
takes either. Every structure handed out has passed `validate`; call it again with the
robot's `Reach` and `Hand` (its gripper's limits) once the robot is known.
"""

from assemblyrl.structures.io import (
    StructureSpec,
    load_structure,
    resolve_structure,
    save_structure,
)
from assemblyrl.structures.library import BUILTINS, get_builtin, pyramid, tower, wall
from assemblyrl.structures.spec import Hand, Structure, validate

__all__ = [
    "BUILTINS",
    "Hand",
    "Structure",
    "StructureSpec",
    "get_builtin",
    "load_structure",
    "pyramid",
    "resolve_structure",
    "save_structure",
    "tower",
    "validate",
    "wall",
]
