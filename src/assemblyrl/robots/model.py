"""An arm's published facts (`ArmModel`) and its limits at a speed scale (`ArmLimits`).

Pure data: the simulator loads an arm from these (`assemblyrl.sim.robots`), the real-arm backend
reads them (`backends.kortex`), and neither needs the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from assemblyrl.camera import DepthSensor, Intrinsics, WristMount
from assemblyrl.errors import ConfigError
from assemblyrl.structures.spec import Hand
from assemblyrl.types import Reach, Vec3
from assemblyrl.workcell import MIN_SPEED_SCALE


@dataclass(frozen=True)
class ArmLimits:
    """An arm's kinematic limits, already multiplied by the speed scale.

    Attributes:
        velocity, acceleration, jerk: per joint (rad/s, rad/s², rad/s³).
        cartesian: the tool point's speed, acceleration and jerk (m/s, m/s², m/s³).
        finger_speed: each finger's speed (m/s); the opening changes twice as fast.
        scale: the speed scale the published limits were multiplied by.
    """

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    cartesian: tuple[float, float, float]
    finger_speed: float
    scale: float = 1.0

    @classmethod
    def published(
        cls,
        velocity,
        acceleration,
        jerk,
        cartesian,
        finger_speed: float,
        scale: float = 1.0,
    ) -> ArmLimits:
        """The published limits, each multiplied by `scale` (MIN_SPEED_SCALE <= scale <= 1)."""
        if not MIN_SPEED_SCALE <= scale <= 1.0:  # also refuses nan
            raise ConfigError(f"the speed scale must be in [{MIN_SPEED_SCALE}, 1], got {scale}")

        def times(values) -> tuple[float, ...]:
            return tuple(float(v) * scale for v in values)

        return cls(
            times(velocity),
            times(acceleration),
            times(jerk),
            times(cartesian),  # type: ignore[arg-type]
            finger_speed * scale,
            scale,
        )

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.asarray(self.velocity), np.asarray(self.acceleration), np.asarray(self.jerk))


@dataclass(frozen=True)
class ArmModel:
    """Kinematic and actuation facts about one arm (in the simulator, as loaded in one
    PyBullet client; on the real arm, what the backend checks and reports).

    Attributes:
        name: registry name (`panda`, ...).
        urdf: file PyBullet loads (a path or a name on pybullet_data's search path).
        base_position: where the base stands in the world.
        arm_joints: indices of the revolute joints IK solves for, base to wrist.
        finger_joints: indices of the gripper's prismatic finger joints.
        ee_link: the link whose pose is the tool point (between the fingertips).
        home: arm joint angles at the start of an episode.
        velocity_limits: joint speed limits (rad/s), as published by the maker.
        acceleration_limits: joint acceleration limits (rad/s²).
        jerk_limits: joint jerk limits (rad/s³).
        cartesian_limits: the tool point's speed, acceleration and jerk limits (m/s, m/s²,
            m/s³).
        forces: maximal joint torques (N m) for position control.
        finger_force: squeezing force per finger (N).
        finger_speed: fastest finger closing/opening speed (m/s per finger; the opening
            changes twice as fast).
        max_opening: largest distance between the fingers (m).
        fingertip_depth: how far the fingertips reach below the tool point (m).
        reach: where the tool point can be placed precisely.
        max_payload: heaviest block the grip carries through a pick-and-place without
            slipping, with a safety margin (kg).
        finger_inset: how far a finger's inner face lies inside half the opening (m).
        finger_thickness: a finger's extent along the closing direction at its tip (m).
        finger_taper: thickness a finger gains per metre above its tip.
        finger_width: a finger's extent across the closing direction (m).
        hang: how far (m) a held block's lowest edge may hang below where the grasp put it
            (`Hand.hang`).
        wrist_mount: where the wrist camera sits in the tool frame.
        camera: the wrist camera's intrinsics.
        depth_sensor: the stereo depth sensor beside it (simulated with its errors).
    """

    name: str
    urdf: str
    base_position: Vec3
    arm_joints: tuple[int, ...]
    finger_joints: tuple[int, ...]
    ee_link: int
    home: tuple[float, ...]
    velocity_limits: tuple[float, ...]
    acceleration_limits: tuple[float, ...]
    jerk_limits: tuple[float, ...]
    cartesian_limits: tuple[float, float, float]
    forces: tuple[float, ...]
    finger_force: float
    finger_speed: float
    max_opening: float
    fingertip_depth: float
    reach: Reach
    max_payload: float
    finger_inset: float
    finger_thickness: float
    finger_taper: float
    finger_width: float
    hang: float = 0.0
    wrist_mount: WristMount = field(default_factory=WristMount)
    camera: Intrinsics = field(default_factory=Intrinsics)
    depth_sensor: DepthSensor = field(default_factory=DepthSensor)

    def limits(self, scale: float = 1.0) -> ArmLimits:
        """The published limits, each multiplied by `scale` (a lab's speed fraction)."""
        return ArmLimits.published(
            self.velocity_limits,
            self.acceleration_limits,
            self.jerk_limits,
            self.cartesian_limits,
            self.finger_speed,
            scale,
        )

    def hand(self) -> Hand:
        """The gripper's facts that structure validation checks blocks against."""
        return Hand(
            stroke=self.max_opening,
            payload=self.max_payload,
            fingertip_depth=self.fingertip_depth,
            finger_inset=self.finger_inset,
            finger_thickness=self.finger_thickness,
            finger_taper=self.finger_taper,
            finger_width=self.finger_width,
            hang=self.hang,
        )
