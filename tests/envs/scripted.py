"""A scripted policy for the low-level goal envs (tests only): it reads the simulator's truth
and commands the env's own actions, block by block, to show the task can be done through that
action interface and to reach states where the structure is complete."""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.envs.lowlevel import MAX_STEP, MAX_TURN
from assemblyrl.skills import grip_yaw
from assemblyrl.types import wrap_angle

HOVER = 0.05  # m above the block or slot centre while travelling
GRASP = 0.004  # m: the tool point this far above the block centre grips it
PASS = 0.015  # m: a waypoint in the air counts as passed this close
NEAR = 0.002  # m: a waypoint at a block or slot counts as reached this close
TURNED = math.radians(2.0)
MARGIN = 0.012  # m of opening beyond the block's width, before a grasp and at a release


class ScriptedAssembler:
    """Carries block i of the env to slot i, slots in the structure's bottom-up order."""

    def __init__(self, env) -> None:
        self.env = env.unwrapped
        structure = self.env.structure
        ids = [slot.id for slot in structure.slots]
        self.jobs = [
            (f"B{ids.index(s) + 1}", structure.slot(s)) for s in structure.bottom_up_order()
        ]
        self.job, self.phase, self._plan, self._width = 0, 0, None, None

    def _waypoints(self):
        """(tool target, yaw, finger opening or "close", how close counts) for the job."""
        cell = self.env.cell
        block_id, slot = self.jobs[self.job]
        block, _ = cell.block_state(block_id)
        goal = cell.layout.slot_pose(slot)
        symmetry, home = slot.block.yaw_symmetry, self.env._home_yaw
        pick, place = grip_yaw(block.yaw, symmetry, home), grip_yaw(goal.yaw, symmetry, home)
        open_width = slot.block.size[1] + MARGIN
        at_block = (block.x, block.y, block.z + GRASP)
        at_slot = (goal.x, goal.y, goal.z + GRASP + 0.002)
        return [
            ((block.x, block.y, block.z + HOVER), pick, open_width, PASS),
            (at_block, pick, open_width, NEAR),
            (at_block, pick, "close", None),
            ((block.x, block.y, block.z + HOVER), pick, "close", PASS),
            ((goal.x, goal.y, goal.z + HOVER), place, "close", PASS),
            (at_slot, place, "close", NEAR),
            (at_slot, place, open_width, None),
            ((goal.x, goal.y, goal.z + HOVER), place, open_width, PASS),
        ]

    def __call__(self, observation) -> np.ndarray:
        if self.job >= len(self.jobs):
            return np.zeros(5, dtype=np.float32)
        if self._plan is None:
            self._plan = self._waypoints()
        cell = self.env.cell
        target, yaw, fingers, near = self._plan[self.phase]
        position, _ = cell.controller.tool_pose()
        gap, turn = np.asarray(target) - position, wrap_angle(yaw - self.env._yaw)
        width, before = cell.gripper.width(), self._width
        self._width = width
        if near is not None:  # turned to the grasp before going down, or fingers hit it
            reached = np.linalg.norm(gap) < near and abs(turn) < TURNED
        elif fingers == "close":  # closed on the block: the fingers stopped
            reached = before is not None and abs(width - before) < 2e-4
        else:
            reached = width >= fingers - 1e-3
        if reached:
            self.phase, self._width = self.phase + 1, None
            if self.phase == len(self._plan):
                self.job, self.phase, self._plan = self.job + 1, 0, None
            return self(observation)
        reach = 2 * cell.gripper.finger_speed * cell.clock.dt
        grip = -1.0 if fingers == "close" else np.clip((fingers - width) / reach, -1, 1)
        move = np.clip(gap / MAX_STEP, -1, 1)
        return np.array([*move, np.clip(turn / MAX_TURN, -1, 1), grip], dtype=np.float32)
