"""The Kinova Gen3 7-DOF with its vision module and a 2F-85-style gripper, from our own URDF,
loaded into PyBullet; its facts (limits, hand, camera) are `assemblyrl.robots.kinova_gen3`'s.
"""

from __future__ import annotations

import numpy as np
from panda_gym.pybullet import PyBullet

from assemblyrl.robots.kinova_gen3 import (  # noqa: F401  (their home before)
    FINGERS,
    GEN3_BASE,
    LINKS,
    URDF,
    gen3_model,
    urdf_path,
)
from assemblyrl.sim.robots.base import ARMS, Arm, LoadedArm
from assemblyrl.types import Vec3


def load_gen3(sim: PyBullet, base_position: Vec3 = GEN3_BASE) -> LoadedArm:
    """Load the Gen3 into `sim` (a fixed base on the table) and return it with its model."""
    model = gen3_model(base_position)
    sim.loadURDF(
        body_name="kinova_gen3",
        fileName=model.urdf,
        basePosition=np.asarray(base_position),
        useFixedBase=True,
    )
    body = sim._bodies_idx["kinova_gen3"]
    for finger in model.finger_joints:  # pads that hold a block by friction
        sim.physics_client.changeDynamics(body, finger, lateralFriction=1.0, spinningFriction=0.001)
    return LoadedArm(model=model, body=body)


ARMS["kinova"] = Arm(model=gen3_model, load=load_gen3)
