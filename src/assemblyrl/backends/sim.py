"""The simulated cell behind the `Manipulator` protocol."""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.sim.world import Cell
from assemblyrl.types import ActionResult, Pose


class SimManipulator:
    """Drives a `Cell`'s arm and gripper; the cell's clock counts every timestep."""

    def __init__(self, cell: Cell) -> None:
        self.cell = cell
        self.dt = cell.clock.dt

    def connect(self) -> None:
        """The cell is connected when it is built; nothing to do."""

    def close(self) -> None:
        self.cell.close()

    def __enter__(self) -> SimManipulator:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def move_to(self, pose: Pose, speed: float, label: str) -> ActionResult:
        return self.cell.controller.move_linear(pose, speed, label)

    def grip(self, width: float, label: str, min_hold: float | None = None) -> ActionResult:
        return self.cell.gripper.move(width, label, min_hold)

    def gripper_width(self) -> float:
        return self.cell.gripper.width()

    def wait(self, seconds: float, label: str) -> ActionResult:
        steps = math.ceil(seconds / self.dt - 1e-9)
        self.cell.clock.tick(steps)
        return ActionResult(label, steps)

    def capture(self) -> np.ndarray:
        return self.cell.capture()

    def joint_state(self) -> np.ndarray:
        return self.cell.controller.joint_positions()
