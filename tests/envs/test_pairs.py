"""The candidate-pair environment that trains the policy across structures."""

import numpy as np
import pytest

from assemblyrl.envs.pairs import PairEnv
from assemblyrl.experiments.policy import MAX_PAIRS, random_problem
from assemblyrl.planning import GreedyPlanner, plan_cost
from assemblyrl.planning.synthetic import scene_problem


def test_following_greedy_returns_zero_and_rows_match_the_mask():
    env = PairEnv(lambda rng: scene_problem("pyramid:3", 4), MAX_PAIRS)
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        mask = env.action_masks()
        assert (obs[:, -1] == mask).all()  # the valid column marks the real rows
        # the cheapest candidate is greedy's step (cost_above_min == 0, first on ties)
        action = int(np.flatnonzero(obs[: mask.sum(), 1] == 0)[0])
        obs, reward, done, truncated, info = env.step(action)
        total += reward
        assert not truncated
    assert info["cost"] == GreedyPlanner().plan(env.problem).cost
    assert total == pytest.approx(0.0, abs=1e-9)
    assert plan_cost(env.problem, env.plan.steps) == env.plan.cost


def test_every_training_problem_fits_the_observation():
    rng = np.random.default_rng(0)
    env = PairEnv(random_problem, MAX_PAIRS)
    env.reset(seed=1)
    for _ in range(30):
        problem = random_problem(rng)
        start = problem.initial_state()
        assert len(problem.feasible_actions(start)) <= MAX_PAIRS


def test_a_padding_row_is_refused():
    import gymnasium as gym

    env = PairEnv(lambda rng: scene_problem("tower:2", 0), MAX_PAIRS)
    env.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction):
        env.step(MAX_PAIRS - 1)
