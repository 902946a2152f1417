"""Goal-conditioned low-level assembly: the agent moves the tool and the fingers itself.

The paper's baselines learn the whole assembly from end-effector motions. These environments
are built as panda-gym builds its tasks, in the cell `assemblyrl run` uses (the same arm,
physics, blocks, friction and random layouts):

Observation, a `Dict`:
    observation: tool position (3) and velocity (3), cos and sin of the tool's yaw (2), finger
        opening (1), then per block its position (3), orientation as Euler angles (3), linear
        velocity (3) and angular velocity (3).
    achieved_goal: per block `tasks.GOAL_FIELDS` values: its centre, its yaw (encoded modulo
        the block's symmetry) and its uprightness.
    desired_goal: the same per slot, for a block standing in it.

Action, in [-1, 1]^5: panda-gym's `ee` control (tool displacement of up to 5 cm per axis and
step, added to the measured tool position), plus a turn of the tool's yaw of up to 0.1 rad a
step (the blocks are not cubes, and the slots turn by 90°), plus the fingers' speed as a
fraction of their fastest. Targets are kept inside the workspace (pick and build areas with a
margin, not below the table), turned into joints by IK and followed by online time-optimal
trajectories within the arm's limits, 25 control steps a second.

Reward: -1 per control step until the structure is complete, 0 on the step it is; the episode
then terminates. Success is `assemblyrl run`'s check (`tasks.goal_success`): every slot holds
the block nearest to it within 10 mm and 10°, standing. `compute_reward` is vectorised for HER.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pybullet as p
from gymnasium import spaces

from assemblyrl.episode import block_ids, layout_blocks
from assemblyrl.errors import ConfigError
from assemblyrl.sim.camera import Intrinsics
from assemblyrl.sim.kinematics import down_quaternion, yaw_of
from assemblyrl.sim.world import Cell, CellLayout, pose_and_tilt
from assemblyrl.structures import Structure, resolve_structure
from assemblyrl.tasks import GOAL_FIELDS, Tolerances, block_goal, goal_success

MAX_STEP = 0.05  # m per axis and control step: panda-gym's ee control
MAX_TURN = 0.1  # rad of tool yaw per control step (about the Panda wrist's top speed)
YAW_RANGE = math.pi / 2  # the tool's yaw stays this close to its home yaw (blocks: pi-symmetric)
WORKSPACE_MARGIN = 0.1  # m around the pick area and the slots
HEADROOM = 0.25  # m above the highest slot
ROBOT_FEATURES = 9
BLOCK_FEATURES = 12
RENDER = Intrinsics(width=480, height=360, fov_y_deg=50.0)


class AssemblyGoalEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """A structure to build from loose blocks by tool displacements (see the module docstring).

    Args:
        robot: an arm in `assemblyrl.sim.robots.ARMS`.
        structure: a built-in structure name, a file, or a `Structure`.
        tolerances: the success tolerances (`assemblyrl run`'s defaults).
        layout: where the pick and build areas are.
        render_mode: None or "rgb_array" (a view of the whole cell).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        robot: str = "panda",
        structure: str | Structure = "tower",
        tolerances: Tolerances | None = None,
        layout: CellLayout | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.structure = resolve_structure(structure)
        self.tolerances = tolerances or Tolerances()
        self.cell = Cell(robot, layout=layout)
        self._blocks = block_ids(self.structure)
        first = layout_blocks(self.structure, self.cell.layout, np.random.default_rng(0))
        for block in first:
            self.cell.add_block(block.id, block.spec, block.pose)
        for slot in self.structure.slots:
            self.cell.add_ghost(slot)
        self._fits = np.array([[s.block == spec for _, spec in self._blocks] for s in self.slots])
        self._symmetry = np.array([s.block.yaw_symmetry for s in self.slots])
        self._desired = np.concatenate(
            [block_goal(self.cell.layout.slot_pose(s), 0.0, s.block) for s in self.slots]
        )
        self._home_yaw = self.cell.controller.tool_yaw()
        self._yaw = self._home_yaw
        self._low, self._high = self._workspace()
        n = len(self._blocks)
        features = ROBOT_FEATURES + BLOCK_FEATURES * n
        goal = spaces.Box(-np.inf, np.inf, (GOAL_FIELDS * n,), np.float64)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, (features,), np.float64),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (5,), np.float32)

    @property
    def slots(self):
        return self.structure.slots

    def _workspace(self) -> tuple[np.ndarray, np.ndarray]:
        """The box tool targets are kept in: pick area and slots, a margin around them."""
        layout = self.cell.layout
        (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
        xs, ys = [cx - sx / 2, cx + sx / 2], [cy - sy / 2, cy + sy / 2]
        for slot in self.slots:
            pose = layout.slot_pose(slot)
            xs.append(pose.x)
            ys.append(pose.y)
        top = max(layout.slot_pose(s).z for s in self.slots) + HEADROOM
        low = np.array([min(xs) - WORKSPACE_MARGIN, min(ys) - WORKSPACE_MARGIN, 0.0])
        high = np.array([max(xs) + WORKSPACE_MARGIN, max(ys) + WORKSPACE_MARGIN, top])
        return low, high

    # -- gymnasium ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cell = self.cell
        cell.controller.reset(np.asarray(cell.arm.model.home))
        cell.gripper.reset(cell.arm.model.max_opening)
        for block in layout_blocks(self.structure, cell.layout, self.np_random):
            cell.remove_block(block.id)
            cell.add_block(block.id, block.spec, block.pose)
        self._bodies = [cell.sim._bodies_idx[f"block:{b}"] for b, _ in self._blocks]
        self._yaw = self._home_yaw
        return self._observe(), {"is_success": False}

    def step(self, action: np.ndarray):
        action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        cell = self.cell
        position, _ = cell.controller.tool_pose()
        target = np.clip(position + action[:3] * MAX_STEP, self._low, self._high)
        self._yaw = float(
            np.clip(
                self._yaw + action[3] * MAX_TURN,
                self._home_yaw - YAW_RANGE,
                self._home_yaw + YAW_RANGE,
            )
        )
        seed = cell.controller.reference.q
        q = cell.controller.ik.track(target, down_quaternion(self._yaw), seed)
        fingers = cell.gripper
        reach = 2 * fingers.finger_speed * cell.clock.dt
        width = np.clip(fingers.width() + action[4] * reach, 0.0, cell.arm.model.max_opening)
        fingers.start(float(width), "fingers")
        cell.controller.servo(q, cell.clock.dt)
        observation = self._observe()
        done = bool(self._success(observation["achieved_goal"], observation["desired_goal"]))
        reward = 0.0 if done else -1.0
        return observation, reward, done, False, {"is_success": done}

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """-1 where the structure is not complete, 0 where it is (vectorised, for HER)."""
        return self._success(achieved_goal, desired_goal).astype(np.float64) - 1.0

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self.cell.snapshot(RENDER)
        return None

    def close(self) -> None:
        self.cell.close()

    # -- state -------------------------------------------------------------------------------

    def _success(self, achieved, desired) -> np.ndarray:
        return goal_success(achieved, desired, self._fits, self._symmetry, self.tolerances)

    def _observe(self) -> dict[str, np.ndarray]:
        cell = self.cell
        client = cell.client
        state = client.getLinkState(
            cell.arm.body, cell.arm.model.ee_link, computeLinkVelocity=1, computeForwardKinematics=1
        )
        yaw = yaw_of(state[5])
        robot = [*state[4], *state[6], math.cos(yaw), math.sin(yaw), cell.gripper.width()]
        blocks, achieved = [], []
        for (_, spec), body in zip(self._blocks, self._bodies, strict=True):
            position, quaternion = client.getBasePositionAndOrientation(body)
            linear, angular = client.getBaseVelocity(body)
            blocks += [*position, *p.getEulerFromQuaternion(quaternion), *linear, *angular]
            achieved.append(block_goal(*pose_and_tilt(position, quaternion), spec))
        return {
            "observation": np.array(robot + blocks),
            "achieved_goal": np.concatenate(achieved),
            "desired_goal": self._desired.copy(),
        }
