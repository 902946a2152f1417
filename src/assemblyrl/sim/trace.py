"""A per-physics-step trace of the arm, and its check against the arm's limits.

The trace is what anyone can check a run's motion with: measured joint positions and the
finger opening at every physics step (2 ms), as CSV with the header
``t,q1,...,q7,gripper_width`` (seconds since the episode started, radians, metres).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from assemblyrl.sim.world import Cell

#: finite differences for joint speeds span this long (s) ...
VELOCITY_WINDOW = 0.010
#: ... and accelerations are speed changes over this long (s): the mean acceleration there
ACCELERATION_WINDOW = 0.040


class JointTrace:
    """Records the arm's measured joints and finger opening after every physics step."""

    def __init__(self) -> None:
        self._rows: list[tuple[float, ...]] = []
        self._cell: Cell | None = None
        self._start = 0

    def attach(self, cell: Cell) -> None:
        """Start recording (t = 0 now, the episode's start)."""
        self._cell, self._start = cell, cell.clock.physics_steps
        self._joints = len(cell.arm.model.arm_joints)
        self._record(self._start)
        cell.clock.physics_listeners.append(self._record)

    def _record(self, physics_step: int) -> None:
        cell = self._cell
        t = (physics_step - self._start) * cell.clock.physics_dt
        q = cell.controller.joint_positions()
        self._rows.append((t, *q, cell.gripper.width()))

    def array(self) -> np.ndarray:
        """(steps, 1 + joints + 1): time, joint positions, finger opening."""
        return np.asarray(self._rows, dtype=float)

    def csv(self) -> bytes:
        header = ["t", *(f"q{i + 1}" for i in range(self._joints)), "gripper_width"]
        buffer = io.StringIO()
        buffer.write(",".join(header) + "\n")
        np.savetxt(buffer, self.array(), delimiter=",", fmt="%.6f")
        return buffer.getvalue().encode()


@dataclass(frozen=True)
class TraceCheck:
    """The highest joint speed and acceleration in a trace, as fractions of the limits.

    Attributes:
        velocity: per joint, max |dq/dt| over `VELOCITY_WINDOW` finite differences / limit.
        acceleration: per joint, max |mean acceleration over `ACCELERATION_WINDOW`| / limit.
    """

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]

    @property
    def worst_velocity(self) -> float:
        return max(self.velocity)

    @property
    def worst_acceleration(self) -> float:
        return max(self.acceleration)


def check_trace(trace: np.ndarray, velocity_limits, acceleration_limits) -> TraceCheck:
    """Joint speeds and accelerations measured from a trace (`JointTrace.array()` or its CSV
    read back), against the given limits."""
    t, q = trace[:, 0], trace[:, 1:-1]
    dt = float(np.median(np.diff(t)))
    k = max(1, round(VELOCITY_WINDOW / dt))
    m = max(1, round(ACCELERATION_WINDOW / dt))
    velocity = (q[k:] - q[:-k]) / (k * dt)
    acceleration = (velocity[m:] - velocity[:-m]) / (m * dt)
    return TraceCheck(
        tuple(np.max(np.abs(velocity), axis=0) / np.asarray(velocity_limits)),
        tuple(np.max(np.abs(acceleration), axis=0) / np.asarray(acceleration_limits)),
    )
