"""The simulated cell behind the `Manipulator` protocol."""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.camera import Frame
from assemblyrl.sim.kinematics import yaw_of
from assemblyrl.sim.world import Cell
from assemblyrl.skills import Motion, Waypoint
from assemblyrl.types import ActionResult, Pose

#: after their target stops, the fingers take this long to reach it (s; measured: 10-20 ms)
FINGERS_CATCH_UP = 0.03


class SimManipulator:
    """Drives a `Cell`'s arm and gripper; the cell's clock counts every timestep.

    Under the `constant` motion profile every action runs on its own, from rest to rest (a
    grip that need not wait still does, a `through` move still stops).
    """

    def __init__(self, cell: Cell) -> None:
        self.cell = cell
        self.dt = cell.clock.dt
        self.base_position = tuple(cell.arm.model.base_position)
        self.intrinsics = cell.camera
        self.mount = cell.mount
        self.fingertip_depth = cell.arm.model.fingertip_depth
        self.hand = cell.arm.model.hand()
        self._optimal = cell.motion.profile == "optimal"

    def connect(self) -> None:
        """The cell is connected when it is built; nothing to do."""

    def close(self) -> None:
        self.cell.close()

    def __enter__(self) -> SimManipulator:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def move(self, waypoint: Waypoint, following: Waypoint | None = None) -> ActionResult:
        arm, pose, label = self.cell.controller, waypoint.pose, waypoint.label
        if not self._optimal:
            waited = self._finish_grip(label)
            if waited is not None and not waited.ok:
                return waited
            moved = arm.move_linear(pose, waypoint.speed, label)
            return _after(waited, moved)
        if waypoint.motion is Motion.TRAVEL:
            into = (
                following.pose
                if following is not None and following.motion is Motion.LINE
                else None
            )
            gripper = self.cell.gripper
            fingers = 0.0
            if gripper.pending is not None:  # long enough for the fingers to get there too
                fingers = gripper.remaining_seconds() + FINGERS_CATCH_UP
            # a travel into a travel passes its pose, if it has a pass speed
            passes = following is not None and following.motion is Motion.TRAVEL
            toward = following.pose if passes and waypoint.pass_speed > 0 else None
            return arm.travel(pose, label, into, fingers, toward, waypoint.pass_speed)
        # a straight line goes near blocks: the fingers must be where they were sent first
        waited = self._finish_grip(label)
        if waited is not None and not waited.ok:
            return waited
        return _after(waited, arm.line(pose, label, following is not None, waypoint.max_speed))

    def grip(
        self, width: float, label: str, min_hold: float | None = None, wait: bool = True
    ) -> ActionResult:
        earlier = self._finish_grip(label)
        if earlier is not None and not earlier.ok:
            return earlier
        gripper = self.cell.gripper
        if wait or not self._optimal:
            stopped = self.cell.controller.stop()
            done = gripper.move(width, label, min_hold)
            return _after(earlier, done, stopped)
        refused = gripper.start(width, label)
        return refused if refused is not None else ActionResult(label, 0)

    def _finish_grip(self, label: str) -> ActionResult | None:
        """Wait for a started gripper action, braking the arm first if there is anything to
        wait for (the arm may not hover on between trajectories)."""
        gripper = self.cell.gripper
        if gripper.pending is None:
            return None
        stopped = 0 if gripper.settled() else self.cell.controller.stop()
        done = gripper.finish()
        return ActionResult(done.label, done.timesteps + stopped, done.failure, width=done.width)

    def gripper_width(self) -> float:
        return self.cell.gripper.width()

    def wait(self, seconds: float, label: str) -> ActionResult:
        earlier = self._finish_grip(label)
        if earlier is not None and not earlier.ok:
            return earlier
        stopped = self.cell.controller.stop()
        steps = math.ceil(seconds / self.dt - 1e-9)
        self.cell.clock.tick(steps)
        return _after(earlier, ActionResult(label, steps), stopped)

    def capture(self) -> Frame:
        return self.cell.capture_frame()

    def tool_pose(self) -> Pose:
        position, quaternion = self.cell.controller.tool_pose()
        return Pose(*(float(v) for v in position), yaw_of(quaternion))

    def reaches(self, pose: Pose) -> bool:
        return self.cell.controller.reaches(pose)

    def joint_state(self) -> np.ndarray:
        return self.cell.controller.joint_positions()


def _after(earlier: ActionResult | None, result: ActionResult, extra: int = 0) -> ActionResult:
    """`result` with the timesteps of what had to finish before it added."""
    before = (earlier.timesteps if earlier is not None else 0) + extra
    if before == 0:
        return result
    return ActionResult(
        result.label,
        result.timesteps + before,
        result.failure,
        result.position_error,
        result.angle_error,
        result.width,
    )
