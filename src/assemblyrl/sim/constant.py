"""The constant-speed profile: straight lines at a fixed Cartesian speed, stopping at each end.

This is how the cell moved before time-optimal trajectories (0.5 m/s in free space, 0.25 m/s
near blocks, every move starting and ending at rest): kept so benchmarks can compare the two
on the same code, and for users who want the paper's style of motion. Targets are sent once
per control step; IK is solved each step, and the step is shortened where a joint would pass
its speed limit.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from assemblyrl.sim.kinematics import down_quaternion
from assemblyrl.types import ActionResult, Pose, wrap_angle

if TYPE_CHECKING:
    from assemblyrl.sim.motion import ArmController

# Shortest step, as a fraction of the path step a move asks for, the speed limiter tries: if a
# step this short still needs a joint faster than its limit, the IK solution jumps (a
# singularity or a branch change) and no shorter step would help.
MIN_STEP_FRACTION = 1e-3
#: stay this far inside the joints' speed limits
JOINT_SPEED_FRACTION = 0.9


def move_constant(arm: ArmController, target: Pose, speed: float, label: str) -> ActionResult:
    """Move the tool point in a straight line to `target` at `speed` (m/s) times the speed
    scale, from rest to rest.

    The line is followed at `speed` or slower where a joint would pass its speed limit; yaw
    turns at a rate proportional to progress. The move fails, without sending the command,
    where no step short enough keeps every joint within its speed limit or where a command
    would pass a joint's position limit.
    """
    clock = arm.clock
    start_steps = clock.timesteps
    start, _ = arm.tool_pose()
    start_yaw = arm.tool_yaw()
    goal = np.asarray(target.position)
    turn = wrap_angle(target.yaw - start_yaw)
    distance = float(np.linalg.norm(goal - start))
    # Turning the wrist also takes time: count 0.3 rad of turn as 1 cm of path.
    length = max(distance, abs(turn) * 0.033, 1e-9)
    max_step = speed * arm.limits.scale * clock.dt / length
    progress = 0.0
    command = arm.reference.q
    while progress < 1.0:
        step = min(max_step, 1.0 - progress)
        q, fraction, failure = _limited_step(
            arm, command, (start, goal, start_yaw, turn), progress, step
        )
        q, beyond = arm.within_limits(q)
        failure = failure or beyond
        if failure is not None:
            return arm.stopped(goal, down_quaternion(target.yaw), label, start_steps, failure)
        progress += step * fraction
        command = q
        arm.hold_at(q)
        clock.tick()
    return arm.settle(goal, down_quaternion(target.yaw), label, start_steps)


def _limited_step(arm: ArmController, command, line, progress, step):
    """IK for the next point on the path, shortened so no joint passes its speed limit.

    Returns:
        (joints, fraction of `step` they advance, None), or a failure naming the joint in the
        last place when even a step of `MIN_STEP_FRACTION` is too fast.
    """
    start, goal, start_yaw, turn = line
    velocity = np.asarray(arm.limits.velocity)  # the speed scale's share of the limits
    allowed = velocity * JOINT_SPEED_FRACTION
    fraction = 1.0
    while True:
        s = progress + step * fraction
        point = start + s * (goal - start)
        q, _, _ = arm.ik.solve(point, down_quaternion(start_yaw + s * turn), command)
        speeds = np.abs(q - command) / arm.clock.dt
        ratio = float(np.max(speeds / allowed))
        if ratio <= 1.0:
            return q, fraction, None
        if fraction <= MIN_STEP_FRACTION or not math.isfinite(ratio):
            j = int(np.argmax(speeds / allowed))
            return (
                q,
                fraction,
                (
                    f"joint {arm.ik.joint_names[j]} would have to turn at {speeds[j]:.2f} rad/s, "
                    f"beyond its limit of {allowed[j]:.3f} rad/s ({JOINT_SPEED_FRACTION:.0%} of "
                    f"{velocity[j]:.3f} rad/s), even on a step cut to {fraction:.1e} of the path "
                    "step"
                ),
            )
        fraction = max(fraction / (ratio * 1.05), MIN_STEP_FRACTION)
