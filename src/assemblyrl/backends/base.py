"""The manipulator protocol every backend (simulator, Kinova Kortex) implements.

Poses are tool-point targets in the robot's world frame with the gripper pointing down; each
call blocks until the action is over and reports the control timesteps it took. Two actions
may overlap: a move marked `through` is passed moving when the next move is given with it, and
a grip that does not wait runs while the arm moves on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from assemblyrl.skills import Action, Waypoint
from assemblyrl.types import ActionResult


@runtime_checkable
class Manipulator(Protocol):
    """A robot arm with a parallel gripper and a wrist camera."""

    #: seconds per control timestep
    dt: float

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> Manipulator: ...

    def __exit__(self, *exc: object) -> None: ...

    def move(self, waypoint: Waypoint, following: Waypoint | None = None) -> ActionResult:
        """Move the tool point to `waypoint.pose` as its `motion` says (a free travel or a
        straight line); a `through` waypoint is passed moving toward `following`, the next
        move, when one is given."""
        ...

    def grip(
        self, width: float, label: str, min_hold: float | None = None, wait: bool = True
    ) -> ActionResult:
        """Open or close the fingers to `width` (m); fail if they end under `min_hold`.

        With `wait` false the fingers move while the arm goes on; the next straight line (or
        grip, or wait) first waits for them and reports their failure, if any.
        """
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


def first_move(waypoints: Sequence[Waypoint]) -> Waypoint | None:
    """The first MOVE of a list (what a previous list's last `through` move blends into)."""
    return next((w for w in waypoints if w.action is Action.MOVE), None)


def next_move(waypoints: Sequence[Waypoint], following: Waypoint | None) -> Waypoint | None:
    """The move a `through` move blends into: the next MOVE, if only grips that do not wait
    come before it (`following` when the list ends first), else None."""
    for waypoint in waypoints:
        if waypoint.action is Action.MOVE:
            return waypoint
        if waypoint.wait:
            return None
    return following


def run_waypoints(
    backend: Manipulator, waypoints: Sequence[Waypoint], following: Waypoint | None = None
) -> tuple[int, str | None]:
    """Carry out waypoints in order; returns the timesteps taken and the first failure.

    Args:
        backend: the arm.
        waypoints: what to do.
        following: the move that comes after these (the next pick-and-place's first), which
            the last `through` move blends into; None ends at rest.

    A move that carries a block (its waypoint has `min_hold`) is checked afterwards: the
    fingers closing under `min_hold` means the block slipped out on the way.
    """
    steps = 0
    for i, waypoint in enumerate(waypoints):
        if waypoint.action is Action.MOVE:
            after = next_move(waypoints[i + 1 :], following) if waypoint.through else None
            result = backend.move(waypoint, after)
        else:
            result = backend.grip(
                waypoint.width, waypoint.label, waypoint.min_hold, wait=waypoint.wait
            )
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
