"""Time-optimal, jerk-limited trajectories (Ruckig) within an arm's published limits.

Two kinds of motion, both of which can start and end moving, so consecutive moves blend
without stopping:

- free travel in joint space, each joint within its velocity, acceleration and jerk limits;
- straight Cartesian lines (descents to a block or slot, lifts from them) as a path sampled by
  IK and timed along its length, so no joint passes its limits and the tool stays within the
  Cartesian ones.

Pure numpy and Ruckig: the controller in `sim.motion` executes what is planned here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from ruckig import (
    ControlInterface,
    InputParameter,
    Result,
    Ruckig,
    RuckigError,
    Trajectory,
)

from assemblyrl.robots.model import ArmLimits
from assemblyrl.workcell import MIN_SPEED_SCALE  # noqa: F401  (imported from here)

#: a wrist turn counts as this much path per radian when a line also turns the tool (m/rad)
TURN_LENGTH = 0.033
#: IK samples along a straight line are at most this far apart (m)
LINE_SAMPLE = 0.002
#: the slowest speed scale: a hundredth of the published limits (an episode of minutes)


@dataclass(frozen=True)
class JointState:
    """Where the joints are and how they move (rad, rad/s, rad/s²)."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    @classmethod
    def at_rest(cls, q) -> JointState:
        q = np.asarray(q, dtype=float)
        return cls(q, np.zeros_like(q), np.zeros_like(q))

    @property
    def moving(self) -> bool:
        return bool(np.any(np.abs(self.dq) > 1e-9) or np.any(np.abs(self.ddq) > 1e-9))


#: a joint velocity or acceleration this small (rad/s, rad/s²) is rounding, not motion
ROUNDING = 1e-12


class PlanningFailed(Exception):
    """No trajectory within the limits: the message says why."""


def _ruckig(
    dofs: int,
    dt: float,
    start: tuple,
    target: tuple,
    limits: tuple,
    bounds: tuple | None = None,
    min_duration: float = 0.0,
) -> Trajectory:
    """A time-optimal trajectory (Ruckig plans it; `dt` is the control cycle it is
    executed at)."""
    inp = InputParameter(dofs)
    inp.current_position, inp.current_velocity, inp.current_acceleration = start
    inp.target_position, inp.target_velocity = target
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits
    if bounds is not None:
        inp.min_position, inp.max_position = bounds
    if min_duration > 0.0:
        inp.minimum_duration = min_duration
    try:
        return _calculate(inp, dt, "trajectory")
    except PlanningFailed:
        # a joint at rest up to rounding is at rest: Ruckig's synchronisation fails on a start
        # at its target moving at 1e-16 rad/s ("error in step 2 ... t sync: 0.000000"; the
        # look at the build of seed 20800's cube columns ended its episode there)
        _, velocity, acceleration = start
        rest = [0.0 if abs(v) < ROUNDING else v for v in velocity]
        still = [0.0 if abs(a) < ROUNDING else a for a in acceleration]
        if (rest, still) == (list(velocity), list(acceleration)):
            raise
        inp.current_velocity, inp.current_acceleration = rest, still
        return _calculate(inp, dt, "trajectory")


def _calculate(inp: InputParameter, dt: float, what: str) -> Trajectory:
    """Ruckig's trajectory for `inp`, or `PlanningFailed` saying why there is none."""
    dofs = inp.degrees_of_freedom
    trajectory = Trajectory(dofs)
    try:
        result = Ruckig(dofs, dt).calculate(inp, trajectory)
    # Ruckig raises on invalid input (a velocity past its limit) and on results its Python
    # binding cannot name (a duration past its range)
    except (RuckigError, ValueError) as exc:
        raise PlanningFailed(str(exc).strip().splitlines()[0]) from None
    if result not in (Result.Working, Result.Finished):
        raise PlanningFailed(f"Ruckig found no {what} ({result.name})")
    return trajectory


class JointTrajectory:
    """Free travel in joint space: joint positions, velocities and accelerations over time."""

    def __init__(self, trajectory: Trajectory) -> None:
        self._trajectory = trajectory
        self.duration = float(trajectory.duration)

    def at(self, t: float) -> JointState:
        q, dq, ddq = self._trajectory.at_time(min(max(t, 0.0), self.duration))
        return JointState(np.asarray(q), np.asarray(dq), np.asarray(ddq))

    def peaks(self) -> tuple[np.ndarray, np.ndarray]:
        """Each joint's highest |velocity| and |acceleration| over the trajectory (sampled)."""
        ts = np.linspace(0.0, self.duration, max(2, int(self.duration / 0.002) + 1))
        states = [self.at(t) for t in ts]
        return (
            np.max([np.abs(s.dq) for s in states], axis=0),
            np.max([np.abs(s.ddq) for s in states], axis=0),
        )


def plan_travel(
    start: JointState,
    target_q: np.ndarray,
    target_dq: np.ndarray,
    limits: ArmLimits,
    dt: float,
    bounds: tuple[np.ndarray, np.ndarray],
    min_duration: float = 0.0,
    slow_down: float = 1.0,
) -> JointTrajectory:
    """Time-optimal joint motion from `start` to `target_q`, arriving with `target_dq`.

    Args:
        slow_down: divide the velocity limits by this, the accelerations by its square and
            the jerks by its cube (the same path, traversed slower), when the tool would
            otherwise pass its Cartesian limits.
    """
    velocity, acceleration, jerk = limits.arrays()
    scaled = (velocity / slow_down, acceleration / slow_down**2, jerk / slow_down**3)
    lower, upper = bounds
    finite = np.isfinite(lower) & np.isfinite(upper)
    clip = (np.where(finite, lower, -1e3), np.where(finite, upper, 1e3))
    return JointTrajectory(
        _ruckig(
            len(target_q),
            dt,
            (list(start.q), list(start.dq), list(start.ddq)),
            (list(target_q), list(target_dq)),
            tuple(list(x) for x in scaled),
            tuple(list(x) for x in clip),
            min_duration,
        )
    )


class LinePath:
    """A straight tool-point line sampled by IK: joint positions as a function of path length.

    `s` runs from 0 to `length` (metres of travel, plus `TURN_LENGTH` per radian of wrist
    turn); joints between samples are interpolated linearly, which is within a fraction of a
    millimetre of the line at `LINE_SAMPLE` spacing.
    """

    def __init__(self, s: np.ndarray, q: np.ndarray) -> None:
        self.s = s
        self.q = q
        self.length = float(s[-1])
        ds = np.diff(s)
        self._slopes = np.diff(q, axis=0) / ds[:, None]

    @classmethod
    def sample(
        cls,
        length: float,
        solve: Callable[[float], np.ndarray],
    ) -> LinePath:
        """IK solutions at evenly spaced path lengths; `solve(fraction)` seeds from the last."""
        n = max(4, math.ceil(length / LINE_SAMPLE) + 1)
        fractions = np.linspace(0.0, 1.0, n)
        q = np.asarray([solve(f) for f in fractions])
        return cls(fractions * max(length, 1e-9), q)

    def slope(self, s: float) -> np.ndarray:
        """dq/ds at path length `s` (rad/m)."""
        i = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self._slopes) - 1))
        return self._slopes[i]

    def joints(self, s: float) -> np.ndarray:
        return np.asarray([np.interp(s, self.s, self.q[:, j]) for j in range(self.q.shape[1])])

    def path_limits(self, limits: ArmLimits) -> tuple[float, float, float]:
        """The fastest speed, acceleration and jerk along the path that keep every joint within
        its limits and the tool within the Cartesian ones.

        The joints' rates are the path rate times dq/ds, so the path rate is bounded by each
        joint's limit over its steepest |dq/ds|. Curvature terms (d²q/ds² times the path speed
        squared) are left out: along these short lines they are small, and the traces check it.
        """
        steepest = np.max(np.abs(self._slopes), axis=0)
        steepest = np.where(steepest > 1e-9, steepest, 1e-9)
        velocity, acceleration, jerk = limits.arrays()
        v_max, a_max, j_max = limits.cartesian
        return (
            min(v_max, float(np.min(velocity / steepest))),
            min(a_max, float(np.min(acceleration / steepest))),
            min(j_max, float(np.min(jerk / steepest))),
        )


class LineTrajectory:
    """A straight line timed along its length by a one-dimensional Ruckig profile."""

    def __init__(self, path: LinePath, trajectory: Trajectory) -> None:
        self.path = path
        self._trajectory = trajectory
        self.duration = float(trajectory.duration)

    def at(self, t: float) -> JointState:
        s, ds, dds = (x[0] for x in self._trajectory.at_time(min(max(t, 0.0), self.duration)))
        s = min(max(s, 0.0), self.path.length)
        slope = self.path.slope(s)
        return JointState(self.path.joints(s), slope * ds, slope * dds)

    def end_speed(self) -> float:
        return float(self._trajectory.at_time(self.duration)[1][0])


def plan_line(
    path: LinePath, v_start: float, v_end: float, limits: ArmLimits, dt: float
) -> LineTrajectory:
    """Time-optimal motion along `path`, entering at `v_start` and leaving at `v_end` (m/s)."""
    v_max, a_max, j_max = path.path_limits(limits)
    v_start = min(max(v_start, 0.0), v_max)
    v_end = min(max(v_end, 0.0), v_max)
    trajectory = _ruckig(
        1,
        dt,
        ([0.0], [v_start], [0.0]),
        ([path.length], [v_end]),
        ([v_max], [a_max], [j_max]),
    )
    return LineTrajectory(path, trajectory)


def blend_speed(path: LinePath, limits: ArmLimits) -> float:
    """The speed a blended move passes between a travel and a line at (m/s): what the line
    reaches from rest over half its length, so it can still brake to a stop within it."""
    v_max, a_max, _ = path.path_limits(limits)
    return min(v_max, math.sqrt(a_max * path.length))


def plan_stop(start: JointState, limits: ArmLimits, dt: float) -> JointTrajectory:
    """The quickest jerk-limited brake from a moving state to rest, wherever that ends."""
    dofs = len(start.q)
    inp = InputParameter(dofs)
    inp.control_interface = ControlInterface.Velocity
    inp.current_position, inp.current_velocity = list(start.q), list(start.dq)
    inp.current_acceleration = list(start.ddq)
    inp.target_velocity, inp.target_acceleration = [0.0] * dofs, [0.0] * dofs
    velocity, acceleration, jerk = limits.arrays()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = (
        list(velocity),
        list(acceleration),
        list(jerk),
    )
    return JointTrajectory(_calculate(inp, dt, "brake"))
