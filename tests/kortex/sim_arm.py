"""The double's arm as a simulated Gen3: Kortex's actions carried out in PyBullet physics by
the simulator's own motion, its camera rendered (the tests' stand-in for the real arm)."""

from __future__ import annotations

import math

from assemblyrl.backends.kortex import FrameSource
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.camera import Frame
from assemblyrl.skills import Action, Motion, Waypoint
from assemblyrl.types import Pose


class SimGen3:
    """`_device` arm protocol: reach, pose, grip, finger, joints (base frame, degrees)."""

    def __init__(self, sim: SimManipulator) -> None:
        self.sim = sim
        self.base = sim.base_position
        self.opening = sim.cell.arm.model.max_opening

    def reach(self, target, speed: float, stopped) -> str | None:
        x, y, z, _, _, theta_z = target
        pose = Pose(x + self.base[0], y + self.base[1], z + self.base[2], math.radians(theta_z))
        # a Cartesian reach_pose moves the tool in a straight line, across the cell too: so
        # does the double (the simulator's free joint-space travel, which it used across the
        # cell before, can dip from a low start through the build, as the arm would not)
        done = self.sim.move(Waypoint(Action.MOVE, "kortex reach", pose, speed, motion=Motion.LINE))
        return done.failure

    def pose(self):
        here = self.sim.tool_pose()
        b = self.base
        return (here.x - b[0], here.y - b[1], here.z - b[2], 180.0, 0.0, math.degrees(here.yaw))

    def grip(self, value: float) -> None:
        self.sim.grip((1.0 - value) * self.opening, "kortex gripper")

    def finger(self) -> float:
        return 1.0 - self.sim.gripper_width() / self.opening

    @property
    def joints(self):
        return [math.degrees(a) for a in self.sim.joint_state()]


class SimFrames(FrameSource):
    """The simulated wrist camera's frames, as the vision module's streams would serve."""

    def __init__(self, sim: SimManipulator) -> None:
        self.sim = sim

    def open(self) -> None:
        pass

    def read(self) -> Frame:
        return self.sim.capture()

    def close(self) -> None:
        pass
