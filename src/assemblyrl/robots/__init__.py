"""The arms' published facts: kinematics, limits, hand and wrist camera; pure data, no physics.

One module per arm (`panda`, `kinova_gen3`). The simulator loads each into PyBullet and keeps
the registry (`assemblyrl.sim.robots.ARMS`); the real-arm backend reads the Gen3's from here, so
the real arm never needs the simulator.
"""

from assemblyrl.robots.model import ArmLimits, ArmModel

__all__ = ["ArmLimits", "ArmModel"]
