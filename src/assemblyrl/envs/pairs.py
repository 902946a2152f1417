"""A sequencing environment over candidate pairs, for training across structures.

Unlike `SequencingEnv`, whose spaces are those of one structure, this one draws a new problem
(any structure, any size) at every reset and shows it through size-independent features: the
observation is one `pair_features.FEATURES` row per feasible (block, slot) pair, padded with
zero rows to `max_pairs`, and action i picks row i (`action_masks()` allows the real rows).

Reward: for each step, (greedy's mean step cost - the step's cost) / greedy's plan cost, in
percent; an episode's return is how many percent the plan costs less than the greedy plan, so
problems of every size train on one scale. A state with more feasible pairs than `max_pairs`
keeps the cheapest ones.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from assemblyrl.planning.heuristics import GreedyPlanner
from assemblyrl.planning.pair_features import MAX_PAIRS, N_FEATURES, PairFeatures
from assemblyrl.planning.problem import Plan, PlanningError, SequencingProblem

ProblemFactory = Callable[[np.random.Generator], SequencingProblem]


class PairEnv(gym.Env[np.ndarray, np.int64]):
    """Choose the next (block, slot) pair among the feasible ones, on a new problem each reset.

    Args:
        factory: draws a problem from the env's generator.
        max_pairs: rows of the observation (the most candidates a state shows).
    """

    def __init__(self, factory: ProblemFactory, max_pairs: int = MAX_PAIRS) -> None:
        if max_pairs < 1:
            raise PlanningError(f"max_pairs must be at least 1, not {max_pairs}")
        self._factory = factory
        self.max_pairs = int(max_pairs)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self.max_pairs, N_FEATURES), dtype=np.float32
        )
        self.action_space = spaces.Discrete(self.max_pairs)
        self._features: PairFeatures | None = None
        self._actions = np.zeros(0, dtype=np.int64)
        self._rows = np.zeros((0, N_FEATURES), dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a problem and start it."""
        super().reset(seed=seed)
        problem = self._factory(self.np_random)
        self._features = PairFeatures(problem)
        self.problem = problem
        self.greedy_cost = GreedyPlanner().plan(problem).cost
        self._step_share = self.greedy_cost / len(problem.slots)
        self.state = problem.initial_state()
        self._steps: list[tuple[str, str]] = []
        self._cost = 0.0
        return self._observe(), {}

    def step(self, action: int | np.integer) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Take candidate row `action`; a padding row is an error (masks forbid it)."""
        action = int(action)
        if not 0 <= action < len(self._actions):
            raise gym.error.InvalidAction(f"action {action} is not one of the feasible pairs")
        chosen = int(self._actions[action])
        self.state, cost = self.problem.step(self.state, chosen)
        self._steps.append(self.problem.action_pair(chosen))
        self._cost += cost
        reward = 100.0 * (self._step_share - cost) / self.greedy_cost
        done = self.problem.is_terminal(self.state)
        obs = np.zeros(self.observation_space.shape, np.float32) if done else self._observe()
        info = {"greedy_cost": self.greedy_cost, "cost": self._cost} if done else {}
        return obs, float(reward), done, False, info

    def action_masks(self) -> np.ndarray:
        """True on the rows of real candidates (sb3-contrib MaskablePPO's hook)."""
        mask = np.zeros(self.max_pairs, dtype=bool)
        mask[: len(self._actions)] = True
        return mask

    @property
    def plan(self) -> Plan:
        """The steps taken so far and their total cost."""
        return Plan(tuple(self._steps), self._cost)

    def _observe(self) -> np.ndarray:
        self._actions = self._features.candidates(self.state, self.max_pairs)
        self._rows = self._features.features(self.state, self._actions)
        obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        obs[: len(self._rows)] = self._rows
        return obs
