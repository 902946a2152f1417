"""Simulated arms, registered by name."""

from assemblyrl.sim.robots import panda  # noqa: F401  (registers "panda")
from assemblyrl.sim.robots.base import ARMS, Arm, ArmModel, LoadedArm

__all__ = ["ARMS", "Arm", "ArmModel", "LoadedArm"]
