"""A two-finger parallel gripper: fingers tied together, force-limited, speed-limited.

The fingers are tied by a gear constraint (ratio -1) so they close symmetrically about the tool
point, which keeps a grasped block centred; their targets are ramped at a finger speed because
PyBullet does not enforce the URDF's velocity limit and a snapping finger kicks the block.
"""

from __future__ import annotations

import pybullet as p
from panda_gym.pybullet import PyBullet

from assemblyrl.sim.motion import Clock
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.types import ActionResult

STILL = 2e-5  # m per control step: fingers moving less than this have stopped
ARRIVED = 5e-4  # m: fingers this close to the target opening have reached it
# An unobstructed move ends within ARRIVED of its target (the fingers settle to ~0.4 mm), so
# twice that never fails a free move; a finger blocked by a block or a neighbour stops
# millimetres short, and 1 mm of shortfall still leaves most of the release and pregrasp
# margins (6 and 10 mm a side).
WIDTH_TOLERANCE = 1e-3


class Gripper:
    """Opens and closes the fingers of a loaded arm, counting every control step."""

    def __init__(self, sim: PyBullet, arm: LoadedArm, clock: Clock, max_steps: int = 50) -> None:
        self._client = sim.physics_client
        self.arm = arm
        self.model = arm.model
        self.clock = clock
        self.max_steps = max_steps
        left, right = self.model.finger_joints
        gear = self._client.createConstraint(
            arm.body, left, arm.body, right, p.JOINT_GEAR, (1, 0, 0), (0, 0, 0), (0, 0, 0)
        )
        self._client.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50)
        self._target = self.width()

    def width(self) -> float:
        """Distance between the fingers (m)."""
        states = self._client.getJointStates(self.arm.body, list(self.model.finger_joints))
        return sum(s[0] for s in states)

    def reset(self, width: float) -> None:
        for joint in self.model.finger_joints:
            self._client.resetJointState(self.arm.body, joint, width / 2, 0.0)
        self._target = width
        self._drive(width)

    def hold(self) -> None:
        """Command the fingers to stay where they are (after a simulator state was restored)."""
        self._target = self.width()
        self._drive(self._target)

    def _drive(self, width: float) -> None:
        joints = list(self.model.finger_joints)
        force = [self.model.finger_force] * len(joints)
        self.clock.command(self.arm.body, joints, [width / 2] * len(joints), force)

    def move(self, width: float, label: str, min_hold: float | None = None) -> ActionResult:
        """Ramp the fingers to `width` until they reach it or stop on an object.

        Args:
            width: target opening (m); 0 closes fully.
            label: name used in reports.
            min_hold: if given, the fingers are closing on a block: the action fails when they
                end closer than this (nothing was caught between them). Without it the action
                fails when the fingers end more than `WIDTH_TOLERANCE` from `width` (something
                blocked them).

        Returns:
            The action's result; a width outside the stroke fails at once, without moving.
        """
        stroke = self.model.max_opening
        if not 0.0 <= width <= stroke:  # also refuses nan
            failure = (
                f"{label}: {width * 1000:.1f} mm asked for, outside the gripper's stroke "
                f"of 0 to {stroke * 1000:.1f} mm"
            )
            return ActionResult(label, 0, failure, width=self.width())
        start = self.clock.timesteps
        # Ramp from where the fingers are: after squeezing a block the target sits at 0, and
        # ramping from there would spend steps "opening" fingers that do not move.
        self._target = self.width()
        per_step = 2 * self.model.finger_speed * self.clock.dt
        previous = self.width()
        for _ in range(self.max_steps):
            gap = width - self._target
            self._target += max(-per_step, min(per_step, gap))
            self._drive(self._target)
            self.clock.tick()
            current = self.width()
            arrived = abs(current - width) < ARRIVED
            if self._target == width and (arrived or abs(current - previous) < STILL):
                break
            previous = current
        current = self.width()
        return ActionResult(
            label,
            self.clock.timesteps - start,
            self._failure(width, current, label, min_hold),
            width=current,
        )

    @staticmethod
    def _failure(width: float, current: float, label: str, min_hold: float | None) -> str | None:
        if min_hold is not None:
            if current < min_hold:
                return f"{label}: the fingers closed to {current * 1000:.1f} mm, nothing was held"
            return None
        if abs(current - width) > WIDTH_TOLERANCE:
            return (
                f"{label}: the fingers stopped at {current * 1000:.1f} mm of the "
                f"{width * 1000:.1f} mm asked for"
            )
        return None
