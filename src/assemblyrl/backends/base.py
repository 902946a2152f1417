"""The manipulator protocol every backend (simulator, Kinova Kortex) implements.

Poses are tool-point targets in the robot's world frame with the gripper pointing down; each
call blocks until the action is over and reports the control timesteps it took. Two actions
may overlap: a move marked `through` is passed moving when the next move is given with it, and
a grip that does not wait runs while the arm moves on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from assemblyrl.camera import Frame, Intrinsics, WristMount
from assemblyrl.skills import Action, Waypoint
from assemblyrl.structures.spec import Hand
from assemblyrl.types import ActionResult, Pose, Vec3


@runtime_checkable
class Manipulator(Protocol):
    """A robot arm with a parallel gripper and a wrist camera (colour and depth)."""

    #: seconds per control timestep
    dt: float
    #: where the arm's base stands (world; yaws are chosen relative to it)
    base_position: Vec3
    #: the wrist camera's intrinsics and where it sits on the tool
    intrinsics: Intrinsics
    mount: WristMount
    #: how far the fingertips reach below the tool point (m)
    fingertip_depth: float
    #: the gripper's fingers (their footprint, to keep them clear of blocks beside a grasp)
    hand: Hand

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> Manipulator: ...

    def __exit__(self, *exc: object) -> None: ...

    def move(self, waypoint: Waypoint, following: Waypoint | None = None) -> ActionResult:
        """Move the tool point to `waypoint.pose` as its `motion` says (a free travel or a
        straight line); a `through` waypoint is passed moving toward `following`, the next
        move, when one is given, as is a travel with a `pass_speed` that another travel
        follows (at that speed: a frame taken on the move). A line keeps under its
        `max_speed`, if it has one. A backend that cannot pass a pose stops there."""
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

    def capture(self) -> Frame:
        """A frame from the wrist camera: RGB (H, W, 3, uint8) and depth (m)."""
        ...

    def tool_pose(self) -> Pose:
        """Where the tool point is now, and its yaw (the gripper pointing down)."""
        ...

    def joint_state(self) -> np.ndarray:
        """Arm joint angles (rad)."""
        ...

    def reaches(self, pose: Pose) -> bool:
        """Whether the tool can be sent to `pose` (pointing down), with room to spare: the
        loop chooses between views of one place with it. Nothing moves."""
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


@dataclass(frozen=True)
class Executed:
    """What carrying out a list of waypoints did.

    Attributes:
        timesteps: control timesteps taken, up to the end or the failure.
        failure: why it stopped early, or None.
        failed_at: the waypoint that failed.
        lost_hold: the failure was the fingers closing on nothing: an empty grasp, or a block
            that slipped out on the way (which a robot can recover from), not a move that
            could not be made.
    """

    timesteps: int
    failure: str | None = None
    failed_at: Waypoint | None = None
    lost_hold: bool = False


def run_waypoints(
    backend: Manipulator, waypoints: Sequence[Waypoint], following: Waypoint | None = None
) -> Executed:
    """Carry out waypoints in order, up to the first failure.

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
            empty = waypoint.action is Action.GRIP and waypoint.min_hold is not None
            empty = empty and result.width is not None and result.width < waypoint.min_hold
            return Executed(steps, result.failure, waypoint, lost_hold=empty)
        if waypoint.action is Action.MOVE and waypoint.min_hold is not None:
            width = backend.gripper_width()
            if width < waypoint.min_hold:
                return Executed(
                    steps,
                    f"{waypoint.label}: the block slipped out of the fingers "
                    f"(they closed to {width * 1000:.1f} mm)",
                    waypoint,
                    lost_hold=True,
                )
    return Executed(steps)
