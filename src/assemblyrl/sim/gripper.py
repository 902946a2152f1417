"""A two-finger parallel gripper: fingers tied together, force-limited, speed-limited.

The fingers are tied by a gear constraint (ratio -1) so they close symmetrically about the tool
point, which keeps a grasped block centred; their targets are ramped at a finger speed because
PyBullet does not enforce the URDF's velocity limit and a snapping finger kicks the block.
"""

from __future__ import annotations

import math

import pybullet as p
from panda_gym.pybullet import PyBullet

from assemblyrl.sim.clock import Clock
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.types import ActionResult

STILL = 2e-5  # m per control step: fingers moving less than this have stopped
ARRIVED = 5e-4  # m: fingers this close to the target opening have reached it
# An unobstructed move ends within ARRIVED of its target (the fingers settle to ~0.4 mm), so
# twice that never fails a free move; a finger blocked by a block or a neighbour stops
# millimetres short, and 1 mm of shortfall still leaves most of the release and pregrasp
# margins (6 and 10 mm a side).
WIDTH_TOLERANCE = 1e-3
SQUEEZE = 2e-3  # m: a closing target this far inside the block holds it with full force
# m per control step: squeezing fingers creep into the block's contact (0.1-0.3 mm a step);
# a tenth of a free finger's 4 mm step means they stopped on it
STOPPED = 4e-4


class Gripper:
    """Opens and closes the fingers of a loaded arm, counting every control step.

    A gripper action can be started and left to run while the arm moves (`start`), then
    waited for and checked (`finish`); `move` does both at once. The fingers' target is ramped
    every physics step at `finger_speed`.
    """

    def __init__(
        self, sim: PyBullet, arm: LoadedArm, clock: Clock, finger_speed: float, max_steps: int = 50
    ) -> None:
        self._client = sim.physics_client
        self.arm = arm
        self.model = arm.model
        self.clock = clock
        self.finger_speed = finger_speed
        self.max_steps = max_steps
        left, right = self.model.finger_joints
        gear = self._client.createConstraint(
            arm.body, left, arm.body, right, p.JOINT_GEAR, (1, 0, 0), (0, 0, 0), (0, 0, 0)
        )
        self._client.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50)
        self._target = self.width()
        self._goal = self._target
        #: the action started and not yet finished: (width, label)
        self.pending: tuple[float, str] | None = None
        clock.drivers.append(self._ramp)

    def width(self) -> float:
        """Distance between the fingers (m)."""
        states = self._client.getJointStates(self.arm.body, list(self.model.finger_joints))
        return sum(s[0] for s in states)

    def reset(self, width: float) -> None:
        for joint in self.model.finger_joints:
            self._client.resetJointState(self.arm.body, joint, width / 2, 0.0)
        self._target = self._goal = width
        self.pending = None
        self._drive(width)

    def hold(self) -> None:
        """Command the fingers to stay where they are (after a simulator state was restored)."""
        self._target = self._goal = self.width()
        self.pending = None
        self._drive(self._target)

    def snapshot(self) -> tuple:
        """What `restore` needs, besides the simulator state, to go on with a started action."""
        return (self._target, self._goal, self.pending)

    def restore(self, snapshot: tuple) -> None:
        self._target, self._goal, self.pending = snapshot
        self._drive(self._target)

    def command(self, width: float) -> None:
        """Send the fingers to `width` at once, outside any action (for fault injection: a
        grip that gives way, then closes on whatever is left)."""
        self._target = self._goal = width
        self.pending = None
        self._drive(width)

    def _drive(self, width: float) -> None:
        joints = list(self.model.finger_joints)
        force = [self.model.finger_force] * len(joints)
        self.clock.command(self.arm.body, joints, [width / 2] * len(joints), force)

    def _ramp(self) -> None:
        if self._target == self._goal:
            return
        per_step = 2 * self.finger_speed * self.clock.physics_dt
        self._target += max(-per_step, min(per_step, self._goal - self._target))
        self._drive(self._target)

    def remaining_seconds(self) -> float:
        """How long the started action's ramp still runs (s)."""
        return abs(self._goal - self._target) / (2 * self.finger_speed)

    def settled(self) -> bool:
        """True if the started action's fingers are where it sent them (nothing to wait for)."""
        if self.pending is None:
            return True
        return self._target == self._goal and abs(self.width() - self._goal) < ARRIVED

    def start(self, width: float, label: str) -> ActionResult | None:
        """Start moving the fingers to `width` without waiting; a failure if it is refused.

        A width outside the stroke fails at once, without moving.
        """
        stroke = self.model.max_opening
        if not 0.0 <= width <= stroke:  # also refuses nan
            failure = (
                f"{label}: {width * 1000:.1f} mm asked for, outside the gripper's stroke "
                f"of 0 to {stroke * 1000:.1f} mm"
            )
            return ActionResult(label, 0, failure, width=self.width())
        # Ramp from where the fingers are: after squeezing a block the target sits at 0, and
        # ramping from there would spend steps "opening" fingers that do not move.
        self._target = self.width()
        self._goal = width
        self.pending = (width, label, width > self.width())  # the width, its label, opening?
        return None

    def finish(self, min_hold: float | None = None) -> ActionResult:
        """Wait until the started action's fingers reach their width or stop on an object.

        Args:
            min_hold: if given, the fingers are closing on a block: the action fails when they
                end closer than this (nothing was caught between them). Without it the action
                fails when the fingers end more than `WIDTH_TOLERANCE` from the width asked
                for (something blocked them); fingers that open may end wider.
        """
        assert self.pending is not None, "finish() without a started gripper action"
        width, label, opening = self.pending
        start = self.clock.timesteps
        per_step = round(self.clock.dt / self.clock.physics_dt)
        # the opening over the last control step, checked every physics step: the action
        # ends at the physics step the fingers arrive or stop, not at the next control step
        history: list[float] = []
        # patience: the ramp's own time (long at a small speed scale) and `max_steps` more
        ramp = math.ceil(self.remaining_seconds() / self.clock.physics_dt)
        done = False
        for _ in range(ramp + self.max_steps * per_step):
            current = self.width()
            history.append(current)
            # fingers squeezing a block stop before their ramp does: once the target is past
            # them by SQUEEZE the motors push with their full force, and the grip is made
            squeezing = self._target < current - SQUEEZE
            ramped = self._target == self._goal or squeezing
            still = STOPPED if squeezing else STILL
            stopped = len(history) > per_step and abs(current - history[-1 - per_step]) < still
            if ramped and (abs(current - width) < ARRIVED or stopped):
                done = True
                break
            self.clock.run(1)
        current = self.width()
        self.pending = None
        failure = self._failure(width, current, label, min_hold, opening)
        if not done:  # neither there nor stopped: never report a grip that is still going on
            failure = (
                f"{label}: the fingers were still moving at {current * 1000:.1f} mm after "
                f"{self.clock.timesteps - start} timesteps"
            )
        return ActionResult(label, self.clock.timesteps - start, failure, width=current)

    def move(self, width: float, label: str, min_hold: float | None = None) -> ActionResult:
        """Ramp the fingers to `width` until they reach it or stop on an object (see `finish`).

        Returns:
            The action's result; a width outside the stroke fails at once, without moving.
        """
        refused = self.start(width, label)
        return refused if refused is not None else self.finish(min_hold)

    @staticmethod
    def _failure(
        width: float, current: float, label: str, min_hold: float | None, opening: bool
    ) -> str | None:
        if min_hold is not None:
            if current < min_hold:
                return f"{label}: the fingers closed to {current * 1000:.1f} mm, nothing was held"
            return None
        # fingers that open are asked to open at least so far: wider is no failure
        off = width - current if opening else abs(current - width)
        if off > WIDTH_TOLERANCE:
            return (
                f"{label}: the fingers stopped at {current * 1000:.1f} mm of the "
                f"{width * 1000:.1f} mm asked for"
            )
        return None
