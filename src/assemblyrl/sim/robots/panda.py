"""The Franka Emika Panda, loaded through panda-gym's `Panda` robot; its facts are
`assemblyrl.robots.panda`'s."""

from __future__ import annotations

import numpy as np
from panda_gym.envs.robots.panda import Panda
from panda_gym.pybullet import PyBullet

from assemblyrl.robots.panda import PANDA_BASE, panda_model
from assemblyrl.sim.robots.base import ARMS, Arm, LoadedArm
from assemblyrl.types import Vec3


def load_panda(sim: PyBullet, base_position: Vec3 = PANDA_BASE) -> LoadedArm:
    """Load panda-gym's Panda into `sim` and return it with its model."""
    robot = Panda(sim, block_gripper=False, base_position=np.asarray(base_position))
    return LoadedArm(model=panda_model(base_position), body=sim._bodies_idx[robot.body_name])


ARMS["panda"] = Arm(model=panda_model, load=load_panda)
