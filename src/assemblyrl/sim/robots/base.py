"""What the simulated cell needs to know about a robot arm, and the registry of arms."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from assemblyrl.types import Reach, Vec3


@dataclass(frozen=True)
class ArmModel:
    """Kinematic and actuation facts about one arm, as loaded in one PyBullet client.

    Attributes:
        name: registry name (`panda`, ...).
        urdf: file PyBullet loads (a path or a name on pybullet_data's search path).
        base_position: where the base stands in the world.
        arm_joints: indices of the revolute joints IK solves for, base to wrist.
        finger_joints: indices of the gripper's prismatic finger joints.
        ee_link: the link whose pose is the tool point (between the fingertips).
        home: arm joint angles at the start of an episode.
        velocity_limits: joint speed limits (rad/s), enforced by the motion controller.
        forces: maximal joint torques (N m) for position control.
        finger_force: squeezing force per finger (N).
        finger_speed: finger closing/opening speed (m/s per finger).
        max_opening: largest distance between the fingers (m).
        fingertip_depth: how far the fingertips reach below the tool point (m).
        reach: where the tool point can be placed precisely.
    """

    name: str
    urdf: str
    base_position: Vec3
    arm_joints: tuple[int, ...]
    finger_joints: tuple[int, ...]
    ee_link: int
    home: tuple[float, ...]
    velocity_limits: tuple[float, ...]
    forces: tuple[float, ...]
    finger_force: float
    finger_speed: float
    max_opening: float
    fingertip_depth: float
    reach: Reach


@dataclass
class LoadedArm:
    """An arm loaded into the physics client: its model and its body id there."""

    model: ArmModel
    body: int


@dataclass(frozen=True)
class Arm:
    """A registered arm: its facts (no physics needed) and how to load it into a client."""

    model: Callable[[], ArmModel]
    load: Callable[..., LoadedArm]


#: robot name -> Arm
ARMS: dict[str, Arm] = {}


def as_array(values: tuple[float, ...]) -> np.ndarray:
    return np.asarray(values, dtype=float)
