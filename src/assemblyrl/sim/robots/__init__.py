"""Simulated arms, registered by name."""

from assemblyrl.sim.robots import kinova_gen3, panda  # noqa: F401  (register "kinova", "panda")
from assemblyrl.sim.robots.base import ARMS, Arm, ArmModel, LoadedArm

__all__ = ["ARMS", "Arm", "ArmModel", "LoadedArm"]
