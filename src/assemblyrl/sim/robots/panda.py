"""The Franka Emika Panda, loaded through panda-gym's `Panda` robot."""

from __future__ import annotations

import numpy as np
from panda_gym.envs.robots.panda import Panda
from panda_gym.pybullet import PyBullet

from assemblyrl.sim.robots.base import ARMS, Arm, ArmModel, LoadedArm
from assemblyrl.types import Reach, Vec3

PANDA_BASE: Vec3 = (-0.6, 0.0, 0.0)


def panda_model(base_position: Vec3 = PANDA_BASE) -> ArmModel:
    """The Panda's facts; joint limits and torques are those of the URDF panda-gym loads."""
    return ArmModel(
        name="panda",
        urdf="franka_panda/panda.urdf",
        base_position=base_position,
        arm_joints=(0, 1, 2, 3, 4, 5, 6),
        finger_joints=(9, 10),
        ee_link=11,
        # panda-gym's neutral pose: the gripper points down above the table.
        home=(0.00, 0.41, 0.00, -1.85, 0.00, 2.26, 0.79),
        velocity_limits=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        forces=(87.0, 87.0, 87.0, 87.0, 12.0, 120.0, 120.0),
        # panda-gym squeezes with 170 N, which sinks the fingers into a light block and lets it
        # slide; 20 N (the URDF's effort limit) holds a 50 g block by friction without that.
        finger_force=20.0,
        finger_speed=0.05,
        max_opening=0.08,
        fingertip_depth=0.0114,
        # IK error grows past ~0.7 m from the base; keep targets inside that ring.
        reach=Reach(base=base_position, min_radius=0.25, max_radius=0.7, max_height=0.6),
    )


def load_panda(sim: PyBullet, base_position: Vec3 = PANDA_BASE) -> LoadedArm:
    """Load panda-gym's Panda into `sim` and return it with its model."""
    robot = Panda(sim, block_gripper=False, base_position=np.asarray(base_position))
    return LoadedArm(model=panda_model(base_position), body=sim._bodies_idx[robot.body_name])


ARMS["panda"] = Arm(model=panda_model, load=load_panda)
