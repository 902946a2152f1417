"""Inverse kinematics, Cartesian straight-line motion under joint speed limits, and the clock.

Every control step (1/25 s, panda-gym's rate: 20 physics steps of 2 ms) goes through `Clock.tick`,
so a move, a gripper action, a retreat or a wait is counted the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data
from panda_gym.pybullet import PyBullet
from pybullet_utils import bullet_client

from assemblyrl.sim.quiet import c_output_silenced
from assemblyrl.sim.robots.base import LoadedArm, as_array
from assemblyrl.sim.signals import interrupts_deferred
from assemblyrl.types import ActionResult, Pose, wrap_angle

POSITION_TOLERANCE = 0.002  # m: a waypoint counts as reached within 2 mm ...
ANGLE_TOLERANCE = math.radians(2.0)  # ... and 2 degrees
IK_ITERATIONS = 100
IK_DAMPING = 0.01
# Shortest step, as a fraction of the path step a move asks for, the speed limiter tries: if a
# step this short still needs a joint faster than its limit, the IK solution jumps (a
# singularity or a branch change) and no shorter step would help.
MIN_STEP_FRACTION = 1e-3
# IK may put a joint a hair past its limit (damped least squares does not clamp); within this
# the command is clamped to the limit, where the joint's stop would hold it anyway, and the
# move's end check still decides whether the target was reached. Beyond it, the move fails.
LIMIT_TOLERANCE = 0.01  # rad


class Clock:
    """Steps the physics one control step at a time and counts the steps."""

    def __init__(self, sim: PyBullet) -> None:
        self.sim = sim
        self.timesteps = 0
        self.physics_steps = 0
        self.listeners: list[Callable[[int], None]] = []
        #: when a list, every motor command is appended as (timestep, body, joints, targets,
        #: forces), so the same physics can be replayed bare (benchmarks/sim_overhead.py)
        self.command_log: list | None = None

    def command(self, body: int, joints: list[int], targets: list[float], forces) -> None:
        """Send position targets to motors (and log them if a log is kept)."""
        client = self.sim.physics_client
        client.setJointMotorControlArray(
            body, joints, p.POSITION_CONTROL, targetPositions=targets, forces=forces
        )
        if self.command_log is not None:
            self.command_log.append((self.timesteps, body, joints, targets, forces))

    @property
    def dt(self) -> float:
        return self.sim.dt

    @property
    def seconds(self) -> float:
        return self.timesteps * self.dt

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.sim.step()
            self.timesteps += 1
            self.physics_steps += self.sim.n_substeps
            for listener in self.listeners:
                listener(self.timesteps)


def down_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Orientation of a gripper pointing straight down, turned by `yaw` about world z."""
    return p.getQuaternionFromEuler((math.pi, 0.0, yaw))


def quaternion_angle(q1, q2) -> float:
    """Angle (rad) of the rotation between two unit quaternions (x, y, z, w)."""
    dot = abs(float(np.dot(q1, q2)))
    return 2.0 * math.acos(min(1.0, dot))


class IKSolver:
    """Damped-least-squares IK on a kinematics-only PyBullet client, seeded from given joints.

    A separate client keeps the solver's joint resets out of the physics; seeding from the
    current joints (not a rest pose) keeps solutions continuous along a path, and many
    iterations with small damping reach far targets that PyBullet's defaults miss.
    """

    def __init__(self, arm: LoadedArm) -> None:
        self.model = arm.model
        with c_output_silenced(), interrupts_deferred():
            self._client = bullet_client.BulletClient(connection_mode=p.DIRECT)
        self._client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._body = self._client.loadURDF(
            self.model.urdf, self.model.base_position, useFixedBase=True
        )
        self._movable = [
            j
            for j in range(self._client.getNumJoints(self._body))
            if self._client.getJointInfo(self._body, j)[2] != p.JOINT_FIXED
        ]
        self._arm_slots = [self._movable.index(j) for j in self.model.arm_joints]
        self._damping = [IK_DAMPING] * len(self._movable)
        info = [self._client.getJointInfo(self._body, j) for j in self.model.arm_joints]
        #: URDF names of the arm joints, for messages
        self.joint_names = tuple(i[1].decode() for i in info)
        #: (lower, upper) position limits of the arm joints (rad), +-inf for continuous joints
        self.joint_limits = tuple(_limits(i[8], i[9]) for i in info)
        self.lower = np.asarray([low for low, _ in self.joint_limits])
        self.upper = np.asarray([high for _, high in self.joint_limits])

    def close(self) -> None:
        if self._client.isConnected():
            self._client.disconnect()

    def _set(self, q: np.ndarray) -> None:
        for joint, angle in zip(self.model.arm_joints, q, strict=True):
            self._client.resetJointState(self._body, joint, float(angle))

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, tuple[float, ...]]:
        """Tool-point position and orientation for arm joints `q`."""
        self._set(q)
        state = self._client.getLinkState(
            self._body, self.model.ee_link, computeForwardKinematics=True
        )
        return np.asarray(state[4]), state[5]

    def _ik(self, position, orientation, seed: np.ndarray) -> np.ndarray:
        self._set(seed)
        solution = self._client.calculateInverseKinematics(
            self._body,
            self.model.ee_link,
            list(position),
            list(orientation),
            jointDamping=self._damping,
            maxNumIterations=IK_ITERATIONS,
            residualThreshold=1e-7,
        )
        return np.asarray([solution[i] for i in self._arm_slots])

    def solve(self, position, orientation, seed: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Joints putting the tool point at `position`/`orientation`, starting from `seed`.

        Returns:
            (arm joints, position error in m, orientation error in rad) of the solution.
        """
        q = self._ik(position, orientation, seed)
        reached, quat = self.forward(q)
        return q, float(np.linalg.norm(reached - position)), quaternion_angle(quat, orientation)


def _limits(lower: float, upper: float) -> tuple[float, float]:
    # URDF continuous joints load with lower > upper (0, -1): PyBullet does not limit them.
    if lower > upper:
        return (-math.inf, math.inf)
    return (lower, upper)


@dataclass
class MotionLimits:
    """Speed limits and patience of the Cartesian controller."""

    settle_steps: int = 25  # control steps allowed after a path ends to reach the target
    joint_speed_fraction: float = 0.9  # stay this far inside the URDF's joint speed limits


class ArmController:
    """Moves the tool point along straight Cartesian lines, solving IK every control step."""

    def __init__(self, sim: PyBullet, arm: LoadedArm, clock: Clock) -> None:
        self.sim = sim
        self.arm = arm
        self.model = arm.model
        self.clock = clock
        self.ik = IKSolver(arm)
        self.limits = MotionLimits()
        self._client = sim.physics_client
        self._velocity_limits = as_array(self.model.velocity_limits)
        self._forces = list(self.model.forces)
        self.command = self.joint_positions()

    def close(self) -> None:
        self.ik.close()

    def joint_positions(self) -> np.ndarray:
        states = self._client.getJointStates(self.arm.body, list(self.model.arm_joints))
        return np.asarray([s[0] for s in states])

    def reset(self, q: np.ndarray) -> None:
        """Put the arm at joints `q` at rest (episode start only; never during a task)."""
        for joint, angle in zip(self.model.arm_joints, q, strict=True):
            self._client.resetJointState(self.arm.body, joint, float(angle), 0.0)
        self.command = np.asarray(q, dtype=float)
        self._drive(self.command)

    def hold(self) -> None:
        """Command the arm to stay where it is (after a simulator state was restored)."""
        self.command = self.joint_positions()
        self._drive(self.command)

    def tool_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        state = self._client.getLinkState(
            self.arm.body, self.model.ee_link, computeForwardKinematics=True
        )
        return np.asarray(state[4]), state[5]

    def tool_yaw(self) -> float:
        _, quat = self.tool_pose()
        rotation = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return math.atan2(rotation[1, 0], rotation[0, 0])

    def _drive(self, q: np.ndarray) -> None:
        self.clock.command(self.arm.body, list(self.model.arm_joints), list(q), self._forces)

    def _error(self, position: np.ndarray, orientation) -> tuple[float, float]:
        reached, quat = self.tool_pose()
        return float(np.linalg.norm(reached - position)), quaternion_angle(quat, orientation)

    def move_linear(self, target: Pose, speed: float, label: str) -> ActionResult:
        """Move the tool point in a straight line to `target` (gripper down, turned by yaw).

        The line is followed at `speed` (m/s) or slower where a joint would pass its speed
        limit; yaw turns at a rate proportional to progress. IK is solved each control step,
        seeded from the previous command. The move fails, without sending the command, where
        no step short enough keeps every joint within its speed limit or where a command
        would pass a joint's position limit.
        """
        start_steps = self.clock.timesteps
        start, _ = self.tool_pose()
        start_yaw = self.tool_yaw()
        goal = np.asarray(target.position)
        turn = wrap_angle(target.yaw - start_yaw)
        distance = float(np.linalg.norm(goal - start))
        # Turning the wrist also takes time: count 0.3 rad of turn as 1 cm of path.
        length = max(distance, abs(turn) * 0.033, 1e-9)
        max_step = speed * self.clock.dt / length
        progress = 0.0
        while progress < 1.0:
            step = min(max_step, 1.0 - progress)
            q, fraction, failure = self._limited_step(start, goal, start_yaw, turn, progress, step)
            q, beyond = self._within_limits(q)
            failure = failure or beyond
            if failure is not None:
                return self._stopped(goal, down_quaternion(target.yaw), label, start_steps, failure)
            progress += step * fraction
            self.command = q
            self._drive(q)
            self.clock.tick()
        return self._settle(goal, down_quaternion(target.yaw), label, start_steps)

    def _limited_step(self, start, goal, start_yaw, turn, progress, step):
        """IK for the next point on the path, shortened so no joint passes its speed limit.

        Returns:
            (joints, fraction of `step` they advance, None), or a failure naming the joint
            in the last place when even a step of `MIN_STEP_FRACTION` is too fast.
        """
        allowed = self._velocity_limits * self.limits.joint_speed_fraction
        fraction = 1.0
        while True:
            s = progress + step * fraction
            point = start + s * (goal - start)
            quat = down_quaternion(start_yaw + s * turn)
            q, _, _ = self.ik.solve(point, quat, self.command)
            speeds = np.abs(q - self.command) / self.clock.dt
            ratio = float(np.max(speeds / allowed))
            if ratio <= 1.0:
                return q, fraction, None
            if fraction <= MIN_STEP_FRACTION or not math.isfinite(ratio):
                return q, fraction, self._too_fast(speeds, allowed, fraction)
            fraction = max(fraction / (ratio * 1.05), MIN_STEP_FRACTION)

    def _too_fast(self, speeds: np.ndarray, allowed: np.ndarray, fraction: float) -> str:
        j = int(np.argmax(speeds / allowed))
        return (
            f"joint {self.ik.joint_names[j]} would have to turn at {speeds[j]:.2f} rad/s, beyond "
            f"its limit of {allowed[j]:.3f} rad/s ({self.limits.joint_speed_fraction:.0%} of "
            f"{self._velocity_limits[j]:.3f} rad/s), even on a step cut to {fraction:.1e} of "
            "the path step"
        )

    def _within_limits(self, q: np.ndarray) -> tuple[np.ndarray, str | None]:
        """`q` clamped into the joints' position limits, and why it cannot be, or None.

        A joint up to `LIMIT_TOLERANCE` past its limit is clamped; further is a failure.
        """
        lower, upper = self.ik.lower, self.ik.upper
        beyond = (q < lower - LIMIT_TOLERANCE) | (q > upper + LIMIT_TOLERANCE)
        if not beyond.any():
            return np.clip(q, lower, upper), None
        j = int(np.argmax(beyond))
        side, limit = ("lower", lower[j]) if q[j] < lower[j] else ("upper", upper[j])
        return q, (
            f"joint {self.ik.joint_names[j]} would go to {q[j]:.3f} rad, beyond its {side} "
            f"limit of {limit:.3f} rad"
        )

    def _stopped(self, goal, quat, label: str, start_steps: int, reason: str) -> ActionResult:
        """A move abandoned before a command it must not send: the arm holds its last one."""
        pos_err, ang_err = self._error(goal, quat)
        steps = self.clock.timesteps - start_steps
        failure = (
            f"{label}: the arm stopped {pos_err * 1000:.1f} mm and {math.degrees(ang_err):.1f} "
            f"deg from its target: {reason}"
        )
        return ActionResult(label, steps, failure, pos_err, ang_err)

    def _settle(self, goal, quat, label: str, start_steps: int) -> ActionResult:
        q, ik_pos_err, ik_ang_err = self.ik.solve(goal, quat, self.command)
        q, beyond = self._within_limits(q)
        if beyond is not None:
            return self._stopped(goal, quat, label, start_steps, beyond)
        self.command = q
        self._drive(q)
        pos_err, ang_err = self._error(goal, quat)
        for _ in range(self.limits.settle_steps):
            if pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE:
                break
            self.clock.tick()
            pos_err, ang_err = self._error(goal, quat)
        steps = self.clock.timesteps - start_steps
        failure = None
        if pos_err > POSITION_TOLERANCE or ang_err > ANGLE_TOLERANCE:
            failure = (
                f"{label}: the arm stopped {pos_err * 1000:.1f} mm and "
                f"{math.degrees(ang_err):.1f} deg from its target (IK residual "
                f"{ik_pos_err * 1000:.1f} mm, {math.degrees(ik_ang_err):.1f} deg)"
            )
        return ActionResult(label, steps, failure, pos_err, ang_err)
