"""The registry of simulated arms: each arm's facts (`assemblyrl.robots`) and how to load it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from assemblyrl.robots.model import ArmModel


@dataclass
class LoadedArm:
    """An arm loaded into the physics client: its model and its body id there."""

    model: ArmModel
    body: int


@dataclass(frozen=True)
class Arm:
    """A registered arm: its facts (no physics needed) and how to load it into a client."""

    model: Callable[[], ArmModel]
    load: Callable[..., LoadedArm]


#: robot name -> Arm
ARMS: dict[str, Arm] = {}


def as_array(values: tuple[float, ...]) -> np.ndarray:
    return np.asarray(values, dtype=float)
