"""The arm controller: time-optimal travels and straight lines executed at the physics rate.

Trajectories are planned in `sim.trajectory` (Ruckig) and followed with position and velocity
targets every physics step; the `Clock` (`sim.clock`) counts the control steps they take.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from panda_gym.pybullet import PyBullet

from assemblyrl.sim.clock import Clock
from assemblyrl.sim.constant import move_constant
from assemblyrl.sim.kinematics import IKSolver, down_quaternion, quaternion_angle, yaw_of
from assemblyrl.sim.robots.base import LoadedArm
from assemblyrl.sim.trajectory import (
    TURN_LENGTH,
    ArmLimits,
    JointState,
    LinePath,
    PlanningFailed,
    blend_speed,
    plan_line,
    plan_stop,
    plan_travel,
)
from assemblyrl.types import ActionResult, Pose, wrap_angle

POSITION_TOLERANCE = 0.002  # m: a waypoint counts as reached within 2 mm ...
ANGLE_TOLERANCE = math.radians(2.0)  # ... and 2 degrees
# IK may put a joint a hair past its limit (damped least squares does not clamp); within this
# the command is clamped to the limit, where the joint's stop would hold it anyway, and the
# move's end check still decides whether the target was reached. Beyond it, the move fails.
LIMIT_TOLERANCE = 0.01  # rad
#: a pose counts as reachable (`ArmController.reaches`) with every joint this far (rad) inside
#: its limits: one at a limit ends a move millimetres short
REACH_MARGIN = 0.05
SETTLE_STEPS = 25  # control steps allowed after a path ends to reach its target
# The motors follow a trajectory with position and velocity targets (velocity feed-forward);
# PyBullet's default position gain of 0.1 tracks within a milliradian, and stiffer gains
# overshoot the planned accelerations (0.5 passes joint 2's by 25 %).
TRACKING_GAIN = 0.1
# A travel between blocks (one that leaves or enters a straight line moving) may not pass this
# far below the lower of its two ends: where it would, the joint-space path sags toward what
# stands below, and the move fails before it starts.
MAX_SAG = 0.003  # m
# A waypoint the arm passes moving (no contact there: above a block or a slot) may be passed
# this far off, the tracking lag of a heavy load at speed; the same bound as a travel's sag.
# Waypoints it stops at are reached within POSITION_TOLERANCE.
PASS_TOLERANCE = MAX_SAG
# Plan this far inside the joint speed and acceleration limits: the joints track a trajectory
# with a small lag, and its catching up would otherwise pass the speed limits by about 0.6 % and
# (joint 2, which carries the arm's weight) the acceleration limit by up to 8 %.
VELOCITY_MARGIN = 0.99
ACCELERATION_MARGIN = 0.97
SAMPLE_SECONDS = 0.01  # how finely planned travels are checked against the Cartesian limits
# IK samples 2 mm apart along a line move the joints by milliradians; a jump this large is a
# change of branch (an IK restart landing elsewhere), which a straight line must not take.
MAX_JUMP = 0.2  # rad
#: a line starts from the motion the arm has only if at most this fraction of the joints'
#: speed is across the line's direction (else the part across would be dropped at once)
ACROSS_LINE = 0.05


class ArmController:
    """Moves the tool point: time-optimal travels and straight lines, or the constant profile.

    `reference` is the state the arm is commanded to be in; a move that passes its end with
    velocity (`through`) leaves it moving, and the next move starts from it. Anything that
    needs the arm at rest first brakes it (`stop`).
    """

    def __init__(
        self,
        sim: PyBullet,
        arm: LoadedArm,
        clock: Clock,
        limits: ArmLimits,
        profile: str = "optimal",
    ) -> None:
        self.sim = sim
        self.arm = arm
        self.model = arm.model
        self.clock = clock
        self.limits = limits
        #: what trajectories are planned within: the limits, a margin inside
        self.plan_limits = replace(
            limits,
            velocity=tuple(v * VELOCITY_MARGIN for v in limits.velocity),
            acceleration=tuple(a * ACCELERATION_MARGIN for a in limits.acceleration),
        )
        self.profile = profile
        self.ik = IKSolver(arm)
        self._client = sim.physics_client
        self._forces = list(self.model.forces)
        self._trajectory = None
        self._t = 0.0
        self._overrun = 0.0  # how far past its end the last trajectory's last step went (s)
        self.reference = JointState.at_rest(self.joint_positions())
        clock.drivers.append(self._drive)

    def close(self) -> None:
        self.ik.close()

    # -- state -------------------------------------------------------------------------------

    def joint_positions(self) -> np.ndarray:
        states = self._client.getJointStates(self.arm.body, list(self.model.arm_joints))
        return np.asarray([s[0] for s in states])

    def reset(self, q: np.ndarray) -> None:
        """Put the arm at joints `q` at rest (episode start only; never during a task)."""
        for joint, angle in zip(self.model.arm_joints, q, strict=True):
            self._client.resetJointState(self.arm.body, joint, float(angle), 0.0)
        self.hold_at(np.asarray(q, dtype=float))

    def hold(self) -> None:
        """Command the arm to stay where it is (after a simulator state was restored at rest)."""
        self.hold_at(self.joint_positions())

    def hold_at(self, q: np.ndarray) -> None:
        """Command the joints to `q` at rest and keep them there (no trajectory running)."""
        self._trajectory = None
        self.reference = JointState.at_rest(q)
        self._send(self.reference)

    def snapshot(self) -> tuple[JointState, float]:
        """What `restore` needs, besides the simulator state, to continue a blended move."""
        return self.reference, self._overrun

    def restore(self, snapshot: tuple[JointState, float]) -> None:
        self._trajectory = None
        self.reference, self._overrun = snapshot
        self._send(self.reference)

    def tool_pose(self) -> tuple[np.ndarray, tuple[float, ...]]:
        state = self._client.getLinkState(
            self.arm.body, self.model.ee_link, computeForwardKinematics=True
        )
        return np.asarray(state[4]), state[5]

    def tool_yaw(self) -> float:
        return yaw_of(self.tool_pose()[1])

    def _send(self, state: JointState) -> None:
        gain = None if self.profile == "constant" else TRACKING_GAIN
        velocities = None if self.profile == "constant" else list(state.dq)
        joints = list(self.model.arm_joints)
        self.clock.command(self.arm.body, joints, list(state.q), self._forces, velocities, gain)

    def _drive(self) -> None:
        if self._trajectory is None:
            return
        self._t += self.clock.physics_dt
        self._send(self._trajectory.at(self._t))

    def _follow(self, trajectory) -> int:
        """Run a planned trajectory to its end; returns the control steps it took.

        A trajectory rarely ends on a physics step: the last step overshoots its end by a
        fraction of a step. A trajectory that continues a moving one starts that far into
        itself, so the targets run on without a jump (which would kick the joints).
        """
        start = self.clock.timesteps
        lead = self._overrun if self.reference.moving else 0.0
        dt = self.clock.physics_dt
        steps = max(0, math.ceil((trajectory.duration - lead) / dt - 1e-9))
        self._trajectory, self._t = trajectory, lead
        self.clock.run(steps)
        self._trajectory = None
        self._overrun = lead + steps * dt - trajectory.duration
        self.reference = trajectory.at(trajectory.duration)
        self._send(self.reference)
        return self.clock.timesteps - start

    # -- moves -------------------------------------------------------------------------------

    def move_linear(self, target: Pose, speed: float, label: str) -> ActionResult:
        """The constant profile's straight line at `speed` (m/s), from rest to rest."""
        self.stop()
        return move_constant(self, target, speed, label)

    def travel(
        self,
        target: Pose,
        label: str,
        into: Pose | None = None,
        min_duration: float = 0.0,
        toward: Pose | None = None,
        pass_speed: float = 0.0,
    ) -> ActionResult:
        """Free, time-optimal joint motion to `target`, taking at least `min_duration` (s).

        With `into`, the arm passes `target` moving toward `into` at the speed the straight
        line to it starts with, so the line follows without a stop. With `toward` (a travel's
        target) and `pass_speed`, it passes `target` with the tool moving at `pass_speed`
        (m/s) along the joint-space direction to `toward`, so the next travel needs no stop.
        """
        start_steps = self.clock.timesteps
        quat = down_quaternion(target.yaw)
        seed = self.ik.posture(target.position, target.yaw)
        goal, ik_pos, ik_ang = self.ik.solve(target.position, quat, seed)
        goal, failure = self.within_limits(goal)
        if failure is None and (ik_pos > POSITION_TOLERANCE or ik_ang > ANGLE_TOLERANCE):
            failure = f"no joint solution reaches it (IK residual {ik_pos * 1000:.1f} mm)"
        arrive = np.zeros_like(goal)
        if failure is None and into is not None:
            path, failure = line_path(self.ik, target, into, goal)
            if path is not None:
                arrive = path.slope(0.0) * blend_speed(path, self.plan_limits)
        elif failure is None and toward is not None and pass_speed > 0.0:
            arrive = self._passing_velocity(goal, toward, pass_speed)
        blended = into is not None
        if failure is None:
            trajectory, failure = self._plan_travel(goal, arrive, min_duration)
            if failure is not None and (np.any(arrive) or self.reference.moving):
                # a travel on from a pass, or one that would pass its end (into a line, or on
                # into a travel), that would sag or leave the limits: brake first and end at
                # rest (a line after it starts from rest)
                self.stop()
                arrive, blended = np.zeros_like(goal), False
                trajectory, failure = self._plan_travel(goal, arrive, min_duration)
        if failure is not None:
            self.stop()
            return self.stopped(target.position, quat, label, start_steps, failure)
        self._follow(trajectory)
        if not blended:
            return self.settle(target.position, quat, label, start_steps)
        return self._passed(target.position, quat, label, start_steps)

    def _passing_velocity(self, goal: np.ndarray, toward: Pose, speed: float) -> np.ndarray:
        """Joint velocity at `goal` heading straight (in joint space) for `toward`'s joints,
        scaled so the tool point moves at `speed` (m/s); zero where `toward` is `goal`."""
        # seeded as that travel will be, so this heads for the joints it will go to
        seed = self.ik.posture(toward.position, toward.yaw)
        q_next, _, _ = self.ik.solve(toward.position, down_quaternion(toward.yaw), seed)
        step = np.asarray(q_next) - goal
        norm = float(np.linalg.norm(step))
        if norm < 1e-6:
            return np.zeros_like(goal)
        unit, h = step / norm, 1e-4
        here, _ = self.ik.forward(goal)
        there, _ = self.ik.forward(goal + h * unit)
        tool_per_rad = float(np.linalg.norm(there - here)) / h
        if tool_per_rad < 1e-9:
            return np.zeros_like(goal)
        return unit * (speed / tool_per_rad)

    def line(
        self, target: Pose, label: str, through: bool = False, max_speed: float | None = None
    ) -> ActionResult:
        """Straight tool-point line to `target`, time-optimal along its length (the tool at
        most `max_speed` m/s fast, if given).

        It starts at the speed the arm already has along it (after a blended travel) and, with
        `through`, leaves `target` moving so the next move blends with it.
        """
        limits = self.plan_limits
        if max_speed is not None:
            v_max, a_max, j_max = limits.cartesian
            limits = replace(limits, cartesian=(min(v_max, max_speed), a_max, j_max))
        start_steps = self.clock.timesteps
        quat = down_quaternion(target.yaw)
        here = self._reference_pose()
        path, failure = line_path(self.ik, here, target, self.reference.q)
        if failure is None and self.reference.moving:
            # a line can only go on from a motion along it: one across it brakes first
            slope = path.slope(0.0)
            along = np.dot(self.reference.dq, slope) / max(np.dot(slope, slope), 1e-12)
            across = self.reference.dq - along * slope
            if np.linalg.norm(across) > ACROSS_LINE * np.linalg.norm(self.reference.dq):
                self.stop()
                path, failure = line_path(self.ik, here, target, self.reference.q)
        if failure is None:
            slope = path.slope(0.0)
            entry = float(np.dot(self.reference.dq, slope) / max(np.dot(slope, slope), 1e-12))
            leave = blend_speed(path, limits) if through else 0.0
            try:
                trajectory = plan_line(path, entry, leave, limits, self.clock.dt)
            except PlanningFailed as exc:
                failure = str(exc)
        if failure is not None:
            self.stop()
            return self.stopped(target.position, quat, label, start_steps, failure)
        self._follow(trajectory)
        if not through:
            return self.settle(target.position, quat, label, start_steps)
        return self._passed(target.position, quat, label, start_steps)

    def servo(self, q: np.ndarray, seconds: float) -> None:
        """Head for joints `q` (clamped into their limits) for `seconds`, then return moving.

        Online trajectory generation, Ruckig's intended use: every call plans a time-optimal
        trajectory from the commanded motion to `q` at rest and follows it for `seconds`, so
        a learned policy sending a new target each control step moves the arm smoothly,
        within its limits, however erratic the targets. The next call (or any other move)
        starts from the motion this one left.
        """
        lower, upper = self.ik.lower, self.ik.upper
        goal = np.clip(q, lower, upper)
        dt = self.clock.physics_dt
        trajectory = plan_travel(
            self.reference, goal, np.zeros_like(goal), self.plan_limits, dt, (lower, upper)
        )
        steps = round(seconds / dt)
        self._trajectory, self._t = trajectory, 0.0
        self.clock.run(steps)
        self._trajectory, self._overrun = None, 0.0
        self.reference = trajectory.at(steps * dt)
        self._send(self.reference)

    def stop(self) -> int:
        """Brake to rest if the arm is still moving from a blended move; returns the steps."""
        if not self.reference.moving:
            return 0
        try:
            trajectory = plan_stop(self.reference, self.plan_limits, self.clock.dt)
        except PlanningFailed:  # cannot happen within the limits; hold where it is
            self.hold()
            return 0
        steps = self._follow(trajectory)
        self.reference = JointState.at_rest(self.reference.q)
        return steps

    def _reference_pose(self) -> Pose:
        position, quat = self.ik.forward(self.reference.q)
        return Pose(*position, yaw_of(quat))

    def _plan_travel(self, goal, arrive, min_duration):
        """A travel within the joint limits, slowed until the tool keeps its Cartesian ones."""
        bounds = (self.ik.lower, self.ik.upper)
        slow_down = 1.0
        for _ in range(4):
            try:
                trajectory = plan_travel(
                    self.reference,
                    goal,
                    arrive / slow_down,
                    self.plan_limits,
                    self.clock.dt,
                    bounds,
                    min_duration,
                    slow_down,
                )
            except PlanningFailed as exc:
                return None, str(exc)
            ratio, sag = cartesian_excess(self.ik, self.limits.cartesian, trajectory)
            near_blocks = self.reference.moving or bool(np.any(arrive))
            if near_blocks and sag > MAX_SAG:
                return None, (
                    f"the travel would sag {sag * 1000:.0f} mm below its lower end (at most "
                    f"{MAX_SAG * 1000:.0f} mm)"
                )
            if ratio <= 1.0:
                return trajectory, None
            slow_down *= ratio * 1.02
        return None, "no travel keeps the tool within its Cartesian limits"

    # -- checks ------------------------------------------------------------------------------

    def reaches(self, target: Pose, margin: float = REACH_MARGIN) -> bool:
        """Whether IK puts the tool at `target` (pointing down) with every joint at least
        `margin` (rad) inside its limits, as a travel there would seed it."""
        quat = down_quaternion(target.yaw)
        seed = self.ik.posture(target.position, target.yaw)
        q, ik_pos, ik_ang = self.ik.solve(target.position, quat, seed)
        q = np.asarray(q)
        inside = np.all(q >= self.ik.lower + margin) and np.all(q <= self.ik.upper - margin)
        return bool(inside) and ik_pos <= POSITION_TOLERANCE and ik_ang <= ANGLE_TOLERANCE

    def within_limits(self, q: np.ndarray) -> tuple[np.ndarray, str | None]:
        """`q` clamped into this arm's joint limits, and why it cannot be (`within_limits`)."""
        return within_limits(self.ik, q)

    def _error(self, position, orientation) -> tuple[float, float]:
        reached, quat = self.tool_pose()
        return float(np.linalg.norm(reached - np.asarray(position))), quaternion_angle(
            quat, orientation
        )

    def stopped(self, goal, quat, label: str, start_steps: int, reason: str) -> ActionResult:
        """A move abandoned before a command it must not send: the arm holds its last one."""
        pos_err, ang_err = self._error(goal, quat)
        steps = self.clock.timesteps - start_steps
        failure = (
            f"{label}: the arm stopped {pos_err * 1000:.1f} mm and {math.degrees(ang_err):.1f} "
            f"deg from its target: {reason}"
        )
        return ActionResult(label, steps, failure, pos_err, ang_err)

    def _passed(self, goal, quat, label: str, start_steps: int) -> ActionResult:
        """A move that blends into the next: it must have passed within tolerance of its end."""
        pos_err, ang_err = self._error(goal, quat)
        failure = None
        if pos_err > PASS_TOLERANCE or ang_err > ANGLE_TOLERANCE:
            failure = (
                f"{label}: the arm passed {pos_err * 1000:.1f} mm and "
                f"{math.degrees(ang_err):.1f} deg from its waypoint"
            )
        return ActionResult(label, self.clock.timesteps - start_steps, failure, pos_err, ang_err)

    def settle(self, goal, quat, label: str, start_steps: int) -> ActionResult:
        """Hold the end of a move until the tool is within tolerance of it (or give up)."""
        q, ik_pos_err, ik_ang_err = self.ik.solve(goal, quat, self.reference.q)
        q, beyond = self.within_limits(q)
        if beyond is not None:
            return self.stopped(goal, quat, label, start_steps, beyond)
        if self.profile == "constant":
            self.hold_at(q)
        pos_err, ang_err = self._error(goal, quat)
        for _ in range(SETTLE_STEPS):
            if pos_err <= POSITION_TOLERANCE and ang_err <= ANGLE_TOLERANCE:
                break
            self.clock.tick()
            pos_err, ang_err = self._error(goal, quat)
        steps = self.clock.timesteps - start_steps
        failure = None
        if pos_err > POSITION_TOLERANCE or ang_err > ANGLE_TOLERANCE:
            failure = (
                f"{label}: the arm stopped {pos_err * 1000:.1f} mm and "
                f"{math.degrees(ang_err):.1f} deg from its target (IK residual "
                f"{ik_pos_err * 1000:.1f} mm, {math.degrees(ik_ang_err):.1f} deg)"
            )
        return ActionResult(label, steps, failure, pos_err, ang_err)


def line_path(ik, start: Pose, end: Pose, seed: np.ndarray) -> tuple[LinePath | None, str | None]:
    """IK samples along the straight line from `start` to `end`, or why there are none."""
    a, b = np.asarray(start.position), np.asarray(end.position)
    turn = wrap_angle(end.yaw - start.yaw)
    length = max(float(np.linalg.norm(b - a)), abs(turn) * TURN_LENGTH)
    previous, worst = np.asarray(seed, dtype=float), 0.0
    problem: list[str] = []

    def solve(f: float) -> np.ndarray:
        nonlocal previous, worst
        if f == 0.0:
            return previous
        q, error, _ = ik.solve(a + f * (b - a), down_quaternion(start.yaw + f * turn), previous)
        q, beyond = within_limits(ik, q)
        if beyond and not problem:
            problem.append(beyond)
        jump = float(np.max(np.abs(q - previous)))
        if jump > MAX_JUMP and not problem:
            problem.append(f"the joint solution jumps {jump:.2f} rad between two IK samples")
        worst, previous = max(worst, error), q
        return q

    path = LinePath.sample(length, solve)
    if problem:
        return None, problem[0]
    if worst > POSITION_TOLERANCE:
        return (
            None,
            f"the straight line leaves the arm's reach (IK residual {worst * 1000:.1f} mm)",
        )
    return path, None


def within_limits(ik, q: np.ndarray) -> tuple[np.ndarray, str | None]:
    """`q` clamped into the joints' position limits, and why it cannot be, or None.

    A joint up to `LIMIT_TOLERANCE` past its limit is clamped; further is a failure.
    """
    lower, upper = ik.lower, ik.upper
    beyond = (q < lower - LIMIT_TOLERANCE) | (q > upper + LIMIT_TOLERANCE)
    if not beyond.any():
        return np.clip(q, lower, upper), None
    j = int(np.argmax(beyond))
    side, limit = ("lower", lower[j]) if q[j] < lower[j] else ("upper", upper[j])
    return q, (
        f"joint {ik.joint_names[j]} would go to {q[j]:.3f} rad, beyond its {side} "
        f"limit of {limit:.3f} rad"
    )


def cartesian_excess(ik, cartesian: tuple[float, float, float], trajectory) -> tuple[float, float]:
    """How far the tool's planned speed, acceleration and jerk (10 ms differences) go past
    the Cartesian limits (a ratio the motion must be slowed by, <= 1 when within), and its
    sag below the lower end (none for a travel that takes no time: the arm is there)."""
    if trajectory.duration <= 0.0:
        return 0.0, 0.0
    n = max(3, math.ceil(trajectory.duration / SAMPLE_SECONDS) + 1)
    ts = np.linspace(0.0, trajectory.duration, n)
    points = np.asarray([ik.forward(trajectory.at(t).q)[0] for t in ts])
    h = ts[1] - ts[0]
    speed = np.linalg.norm(np.diff(points, axis=0), axis=1) / h
    accel = np.linalg.norm(np.diff(points, 2, axis=0), axis=1) / h**2 if n > 3 else [0.0]
    jerk = np.linalg.norm(np.diff(points, 3, axis=0), axis=1) / h**3 if n > 4 else [0.0]
    v_max, a_max, j_max = cartesian
    # slowing a path by k divides speeds by k, accelerations by k², jerks by k³
    ratio = max(
        float(np.max(speed)) / v_max,
        math.sqrt(float(np.max(accel)) / a_max),
        (float(np.max(jerk)) / j_max) ** (1 / 3),
    )
    sag = min(points[0, 2], points[-1, 2]) - float(np.min(points[:, 2]))
    return ratio, sag
