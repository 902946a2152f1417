"""The discrete high-level sequencing environment: action = next (block, slot) pair.

Observation (`MultiBinary(2 * n_slots + n_blocks + 1)`, int8 0/1, convenient for MLP policies):

    [ filled slots (n_slots) | used blocks (n_blocks) | arm location one-hot (home, slot 0..) ]

Action: `Discrete(n_blocks * n_slots)`, action i = (blocks[i // n_slots], slots[i % n_slots]),
as `SequencingProblem.actions()`. `action_masks()` (what sb3-contrib's MaskablePPO calls) and
`info["action_mask"]` give the feasible actions.

Reward: minus the action's cost in control timesteps. An action the mask forbids leaves the state
unchanged and earns `-invalid_penalty`. With `invalid_penalty` at least the largest action cost
and `max_steps >= 2 * n_slots - 1`, a truncated episode never returns more than a complete one
(it has at least n_slots wasted steps). The episode terminates when every slot is filled and is
truncated after `max_steps` steps.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from assemblyrl.planning.problem import HOME_INDEX, Plan, PlanningError, SequencingProblem

#: Default penalty for a masked action, in timesteps: the paper gives each movement 100
#: timesteps, more than one simulated pick-and-place takes.
DEFAULT_INVALID_PENALTY = 100.0

ProblemFactory = Callable[[np.random.Generator], SequencingProblem]


class SequencingEnv(gym.Env[np.ndarray, np.int64]):
    """Choose the next (block, slot) pair until the structure is complete.

    Args:
        problem: a fixed problem, or a factory called with the env's generator at every reset
            (e.g. to scatter the blocks anew); every problem it returns must have the same slot
            and block ids as the first.
        max_steps: truncation limit in steps; None gives 4 * n_slots.
        invalid_penalty: timesteps charged for a masked action (see the module docstring).
        render_mode: None or "ansi" (the plan so far as text).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 1}

    def __init__(
        self,
        problem: SequencingProblem | ProblemFactory,
        max_steps: int | None = None,
        invalid_penalty: float = DEFAULT_INVALID_PENALTY,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise PlanningError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self._factory = None if isinstance(problem, SequencingProblem) else problem
        self.problem = (
            problem if isinstance(problem, SequencingProblem) else problem(self.np_random)
        )
        n_slots, n_blocks = len(self.problem.slots), len(self.problem.blocks)
        self.max_steps = 4 * n_slots if max_steps is None else int(max_steps)
        if self.max_steps < n_slots:
            raise PlanningError(f"max_steps must be at least the {n_slots} slots")
        self.invalid_penalty = float(invalid_penalty)
        self.render_mode = render_mode
        self.observation_space = spaces.MultiBinary(2 * n_slots + n_blocks + 1)
        self.action_space = spaces.Discrete(self.problem.n_actions)
        self.state = self.problem.initial_state()
        self._steps: list[tuple[str, str]] = []
        self._cost = 0.0
        self._elapsed = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new assembly (drawing a new problem if built from a factory)."""
        super().reset(seed=seed)
        if self._factory is not None:
            self._set_problem(self._factory(self.np_random))
        self.state = self.problem.initial_state()
        self._steps, self._cost, self._elapsed = [], 0.0, 0
        return self._observation(), self._info(0.0, invalid=False)

    def step(self, action: int | np.integer) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Place a block; a masked action is penalised and changes nothing."""
        action = int(action)
        if not self.action_space.contains(action):
            raise gym.error.InvalidAction(f"action {action} is outside {self.action_space}")
        invalid = not self.action_masks()[action]
        if invalid:
            cost, reward = 0.0, -self.invalid_penalty
        else:
            self.state, cost = self.problem.step(self.state, action)
            self._steps.append(self.problem.action_pair(action))
            self._cost += cost
            reward = -cost
        self._elapsed += 1
        terminated = self.problem.is_terminal(self.state)
        truncated = not terminated and self._elapsed >= self.max_steps
        return self._observation(), reward, terminated, truncated, self._info(cost, invalid)

    def action_masks(self) -> np.ndarray:
        """Boolean mask over actions of the feasible ones (sb3-contrib MaskablePPO's hook)."""
        return self.problem.mask(self.state)

    @property
    def plan(self) -> Plan:
        """The steps taken so far and their total cost."""
        return Plan(tuple(self._steps), self._cost)

    def render(self) -> str | None:
        """The plan so far as text (render_mode "ansi")."""
        if self.render_mode != "ansi":
            return None
        lines = [f"{block} -> {slot}" for block, slot in self._steps]
        return "\n".join([*lines, f"cost: {self._cost:g} timesteps"])

    def _set_problem(self, problem: SequencingProblem) -> None:
        if problem.slots != self.problem.slots or problem.blocks != self.problem.blocks:
            raise PlanningError(
                "the problem factory returned other slot or block ids than at construction; "
                "the observation and action spaces cannot change"
            )
        self.problem = problem

    def _observation(self) -> np.ndarray:
        n_slots, n_blocks = len(self.problem.slots), len(self.problem.blocks)
        obs = np.zeros(self.observation_space.shape, dtype=np.int8)
        obs[:n_slots] = [self.state.filled >> i & 1 for i in range(n_slots)]
        obs[n_slots : n_slots + n_blocks] = [self.state.used >> b & 1 for b in range(n_blocks)]
        location = 0 if self.state.location == HOME_INDEX else 1 + self.state.location
        obs[n_slots + n_blocks + location] = 1
        return obs

    def _info(self, cost: float, invalid: bool) -> dict[str, Any]:
        return {"action_mask": self.action_masks(), "cost": cost, "invalid": invalid}
