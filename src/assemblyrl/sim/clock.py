"""The simulated clock and the motion settings.

Every control step (1/25 s, panda-gym's rate: 20 physics steps of 2 ms) is counted by the clock;
within a step, controllers (arm and fingers) send a new target every physics step, as a real
arm's joint controllers do at 1 kHz, so a trajectory is followed smoothly, not in 40 ms jumps.
"""

from __future__ import annotations

from collections.abc import Callable

import pybullet as p
from panda_gym.pybullet import PyBullet

from assemblyrl.workcell import PROFILES, MotionConfig  # noqa: F401  (their home before)


class Clock:
    """Steps the physics and counts control steps.

    Controllers send targets every physics step, so a trajectory may end between two control
    steps and the next one starts right there. `timesteps` is the physics time elapsed in
    control steps, rounded up: an action's count is the difference of the counts before and
    after it, so the counts of consecutive actions add up to the episode's exactly.
    """

    def __init__(self, sim: PyBullet) -> None:
        self.sim = sim
        self.physics_steps = 0
        #: called after each full control step with the timestep count
        self.listeners: list[Callable[[int], None]] = []
        #: called after each physics step with the physics step count (traces)
        self.physics_listeners: list[Callable[[int], None]] = []
        #: called before each physics step: controllers sending their next target
        self.drivers: list[Callable[[], None]] = []
        #: when a list, every motor command is appended as (physics step, body, joints,
        #: keyword arguments), so the same physics can be replayed bare
        #: (benchmarks/sim_overhead.py)
        self.command_log: list | None = None

    def command(self, body, joints, targets, forces, velocities=None, gain=None) -> None:
        """Send position (and velocity) targets to motors, and log them if a log is kept."""
        kwargs = {"targetPositions": targets, "forces": forces}
        if velocities is not None:
            kwargs["targetVelocities"] = velocities
        if gain is not None:
            kwargs["positionGains"] = [gain] * len(joints)
        client = self.sim.physics_client
        client.setJointMotorControlArray(body, joints, p.POSITION_CONTROL, **kwargs)
        if self.command_log is not None:
            self.command_log.append((self.physics_steps, body, joints, kwargs))

    @property
    def dt(self) -> float:
        return self.sim.dt

    @property
    def physics_dt(self) -> float:
        return self.sim.timestep

    @property
    def timesteps(self) -> int:
        """Control steps elapsed, a started one counted whole."""
        return -(-self.physics_steps // self.sim.n_substeps)

    @property
    def elapsed(self) -> float:
        """Control steps elapsed, as a fraction (physics steps / physics steps per step)."""
        return self.physics_steps / self.sim.n_substeps

    @property
    def seconds(self) -> float:
        return self.physics_steps * self.physics_dt

    def tick(self, n: int = 1) -> None:
        """Run `n` control steps' worth of physics."""
        self.run(n * self.sim.n_substeps)

    def run(self, physics_steps: int) -> None:
        """Run the physics for `physics_steps` steps, controllers first in each."""
        client, per_step = self.sim.physics_client, self.sim.n_substeps
        for _ in range(physics_steps):
            for driver in self.drivers:
                driver()
            client.stepSimulation()
            self.physics_steps += 1
            for listener in self.physics_listeners:
                listener(self.physics_steps)
            if self.physics_steps % per_step == 0:
                for listener in self.listeners:
                    listener(self.physics_steps // per_step)
