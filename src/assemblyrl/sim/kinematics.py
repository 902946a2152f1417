"""Inverse and forward kinematics on a kinematics-only PyBullet client."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client

from assemblyrl.sim.quiet import c_output_silenced
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.sim.signals import interrupts_deferred

IK_ITERATIONS = 100
IK_DAMPING = 0.01
# Where damped least squares ends farther than this from its target (a far or awkward pose;
# benchmarks/ik.py counts how often), it starts again from other seeds, always the same ones:
# the arm's usual posture for the target, home, then joint angles drawn from a generator
# seeded by the target, so a solution never depends on the run (TRAC-IK's, time-budgeted,
# does; benchmarks/ik.py compares it).
FALLBACK_POSITION = 1e-3  # m
FALLBACK_ANGLE = math.radians(1.0)
RESTARTS = 8


def down_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Orientation of a gripper pointing straight down, turned by `yaw` about world z."""
    return p.getQuaternionFromEuler((math.pi, 0.0, yaw))


def yaw_of(quaternion) -> float:
    """The heading of a frame's x axis about world z (rad): a tool's yaw."""
    rotation = np.asarray(p.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    return math.atan2(rotation[1, 0], rotation[0, 0])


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
        self._rates: tuple[float, ...] | None = None
        #: how often damped least squares missed and TRAC-IK was asked (for benchmarks)
        self.fallbacks = 0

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
        error, angle = self._errors(q, position, orientation)
        if error > FALLBACK_POSITION or angle > FALLBACK_ANGLE:
            self.fallbacks += 1
            for other in self._restart_seeds(position, orientation):
                candidate = self._ik(position, orientation, other)
                other_error, other_angle = self._errors(candidate, position, orientation)
                if (other_error, other_angle) < (error, angle):
                    q, error, angle = candidate, other_error, other_angle
                if error <= FALLBACK_POSITION and angle <= FALLBACK_ANGLE:
                    break
        return q, error, angle

    def track(self, position, orientation, seed: np.ndarray) -> np.ndarray:
        """One damped-least-squares solve from `seed`, without restarts.

        For servoing, where the target moves a little every control step and the next step
        corrects what this one missed: a restart could jump to another arm shape mid-motion.
        """
        return self._ik(position, orientation, seed)

    def _restart_seeds(self, position, orientation):
        """Seeds to start again from, the same for the same target."""
        yield self.posture(position, yaw_of(orientation))
        yield np.asarray(self.model.home, dtype=float)
        key = np.round(np.r_[position, orientation], 6).astype(np.float64)
        rng = np.random.default_rng(np.frombuffer(key.tobytes(), dtype=np.uint32))
        lower = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, math.pi)
        for _ in range(RESTARTS):
            yield rng.uniform(lower, upper)

    def chain(self) -> tuple[str, str, str]:
        """The arm's URDF file and the names of its base and tool links (for other solvers)."""
        urdf = self.model.urdf
        if not Path(urdf).is_absolute():
            urdf = str(Path(pybullet_data.getDataPath()) / urdf)
        base = self._client.getBodyInfo(self._body)[0].decode()
        tip = self._client.getJointInfo(self._body, self.model.ee_link)[12].decode()
        return urdf, base, tip

    def _errors(self, q: np.ndarray, position, orientation) -> tuple[float, float]:
        reached, quat = self.forward(q)
        return float(np.linalg.norm(reached - np.asarray(position))), quaternion_angle(
            quat, orientation
        )

    def posture(self, position, yaw: float) -> np.ndarray:
        """A seed for reaching `position` with the tool turned by `yaw`, gripper down: the home
        posture turned to face the point, its last joint turned for the yaw.

        For arms whose first and last joints turn about the vertical when the gripper points
        down (the Panda, the Gen3); how the tool's heading and yaw follow those two joints
        (their signs differ from arm to arm) is measured once at home.
        """
        home = np.asarray(self.model.home, dtype=float)
        if self._rates is None:
            self._rates = self._posture_rates(home)
        home_heading, home_yaw, heading_rate, yaw_rate_first, yaw_rate_last = self._rates
        bx, by, _ = self.model.base_position
        heading = math.atan2(position[1] - by, position[0] - bx)
        turn = _wrap(heading - home_heading) / heading_rate
        seed = home.copy()
        seed[0] = home[0] + turn
        # the yaw is not wrapped: skills choose it inside the wrist's range already
        seed[-1] = home[-1] + (yaw - home_yaw - yaw_rate_first * turn) / yaw_rate_last
        return np.clip(seed, self.lower, self.upper)

    def _posture_rates(self, home: np.ndarray, step: float = 1e-3) -> tuple[float, ...]:
        """At home: the tool's heading and yaw, and the signs of their rates with the first and
        last joint (how each turns them)."""

        def heading_and_yaw(q: np.ndarray) -> tuple[float, float]:
            position, quat = self.forward(q)
            bx, by, _ = self.model.base_position
            return math.atan2(position[1] - by, position[0] - bx), yaw_of(quat)

        heading, yaw = heading_and_yaw(home)
        first, last = home.copy(), home.copy()
        first[0] += step
        last[-1] += step
        heading_first, yaw_first = heading_and_yaw(first)
        _, yaw_last = heading_and_yaw(last)
        # vertical axes turn heading and yaw one for one: only the signs are measured, so
        # a seed does not depend on finite-difference noise
        return (
            heading,
            yaw,
            math.copysign(1.0, _wrap(heading_first - heading)),
            math.copysign(1.0, _wrap(yaw_first - yaw)),
            math.copysign(1.0, _wrap(yaw_last - yaw)),
        )


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2 * math.pi)


def _limits(lower: float, upper: float) -> tuple[float, float]:
    # URDF continuous joints load with lower > upper (0, -1): PyBullet does not limit them.
    if lower > upper:
        return (-math.inf, math.inf)
    return (lower, upper)
