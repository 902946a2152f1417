"""The manipulator protocol every backend (simulator, Kinova Kortex) implements.

Poses are tool-point targets in the robot's world frame with the gripper pointing down; each
call blocks until the action is over and reports the control timesteps it took.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from assemblyrl.skills import Action, Waypoint
from assemblyrl.types import ActionResult, Pose


@runtime_checkable
class Manipulator(Protocol):
    """A robot arm with a parallel gripper and a wrist camera."""

    #: seconds per control timestep
    dt: float

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> Manipulator: ...

    def __exit__(self, *exc: object) -> None: ...

    def move_to(self, pose: Pose, speed: float, label: str) -> ActionResult:
        """Move the tool point in a straight line to `pose` at `speed` (m/s)."""
        ...

    def grip(self, width: float, label: str, min_hold: float | None = None) -> ActionResult:
        """Open or close the fingers to `width` (m); fail if they end under `min_hold`."""
        ...

    def gripper_width(self) -> float:
        """The distance between the fingers now (m)."""
        ...

    def wait(self, seconds: float, label: str) -> ActionResult:
        """Hold still for `seconds`."""
        ...

    def capture(self) -> np.ndarray:
        """An RGB image (H, W, 3, uint8) from the wrist camera."""
        ...

    def joint_state(self) -> np.ndarray:
        """Arm joint angles (rad)."""
        ...


def run_waypoints(backend: Manipulator, waypoints: Sequence[Waypoint]) -> tuple[int, str | None]:
    """Carry out waypoints in order; returns the timesteps taken and the first failure.

    A move that carries a block (its waypoint has `min_hold`) is checked afterwards: the
    fingers closing under `min_hold` means the block slipped out on the way.
    """
    steps = 0
    for waypoint in waypoints:
        if waypoint.action is Action.MOVE:
            result = backend.move_to(waypoint.pose, waypoint.speed, waypoint.label)
        else:
            result = backend.grip(waypoint.width, waypoint.label, waypoint.min_hold)
        steps += result.timesteps
        if not result.ok:
            return steps, result.failure
        if waypoint.action is Action.MOVE and waypoint.min_hold is not None:
            width = backend.gripper_width()
            if width < waypoint.min_hold:
                return steps, (
                    f"{waypoint.label}: the block slipped out of the fingers "
                    f"(they closed to {width * 1000:.1f} mm)"
                )
    return steps, None
