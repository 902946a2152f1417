"""Inverse and forward kinematics on a kinematics-only PyBullet client."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client

from assemblyrl.sim.quiet import c_output_silenced
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.sim.signals import interrupts_deferred

IK_ITERATIONS = 100
IK_DAMPING = 0.01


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
        self._home_yaw: float | None = None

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

        Damped least squares converges to the solution nearest its seed: seeding from the
        previous joints keeps a path continuous, seeding from `posture` picks the arm's
        usual shape wherever it has spare freedom.

        Returns:
            (arm joints, position error in m, orientation error in rad) of the solution.
        """
        q = self._ik(position, orientation, seed)
        reached, quat = self.forward(q)
        return q, float(np.linalg.norm(reached - position)), quaternion_angle(quat, orientation)

    def posture(self, position, yaw: float) -> np.ndarray:
        """A seed for reaching `position` with the tool turned by `yaw`, gripper down: the home
        posture turned to face the point, its last joint turned for the yaw.

        For arms whose first and last joints turn about the vertical when the gripper points
        down (the Panda, the Gen3), so the tool's yaw moves with the first joint and against
        the last.
        """
        home = np.asarray(self.model.home, dtype=float)
        if self._home_yaw is None:
            _, quat = self.forward(home)
            rotation = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
            self._home_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
        bx, by, _ = self.model.base_position
        seed = home.copy()
        seed[0] = math.atan2(position[1] - by, position[0] - bx)
        seed[-1] = home[-1] + seed[0] - (yaw - self._home_yaw)
        return np.clip(seed, self.lower, self.upper)


def _limits(lower: float, upper: float) -> tuple[float, float]:
    # URDF continuous joints load with lower > upper (0, -1): PyBullet does not limit them.
    if lower > upper:
        return (-math.inf, math.inf)
    return (lower, upper)
