"""SequencingEnv: check_env, encoding, masks, invalid actions, termination, MaskablePPO."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env

from assemblyrl.envs.sequencing import SequencingEnv
from assemblyrl.planning import HOME, PlanningError, SequencingProblem, optimal_plan, plan_cost
from assemblyrl.planning.costs import GeometricCost
from assemblyrl.planning.synthetic import scatter_blocks

SLOTS = {"s0": (0.40, 0.15, 0.0075), "s1": (0.48, 0.15, 0.0075), "s2": (0.44, 0.15, 0.0225)}
PREDECESSORS = {"s2": ["s0", "s1"]}
BLOCKS = ["A", "B", "C"]


def make_problem(rng: np.random.Generator | int = 0) -> SequencingProblem:
    """Two slots on the table and one on top; blocks scattered by `rng`."""
    cost = GeometricCost((0.3, 0.0, 0.3), scatter_blocks(BLOCKS, rng), SLOTS)
    return SequencingProblem.build(list(SLOTS), PREDECESSORS, BLOCKS, None, cost)


def action(env: SequencingEnv, block: str, slot: str) -> int:
    return env.problem.action_index(block, slot)


@pytest.mark.filterwarnings("ignore:.*not having a spec")
def test_passes_the_gymnasium_env_checker():
    check_env(SequencingEnv(make_problem()), skip_render_check=True)
    check_env(SequencingEnv(make_problem, render_mode="ansi"))


def test_made_through_gymnasium_the_masks_reach_through_the_wrappers():
    spec = EnvSpec("SequencingTest-v0", entry_point="assemblyrl.envs.sequencing:SequencingEnv")
    env = gym.make(spec, problem=make_problem(), render_mode="ansi")
    check_env(env.unwrapped)
    env.reset(seed=0)
    np.testing.assert_array_equal(
        env.get_wrapper_attr("action_masks")(), env.unwrapped.action_masks()
    )


def test_observation_encodes_filled_used_and_location():
    env = SequencingEnv(make_problem())
    obs, info = env.reset(seed=0)
    assert env.observation_space.n == 3 + 3 + 4
    np.testing.assert_array_equal(obs, [0, 0, 0, 0, 0, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(info["action_mask"], env.action_masks())
    obs, *_ = env.step(action(env, "C", "s1"))
    np.testing.assert_array_equal(obs, [0, 1, 0, 0, 0, 1, 0, 0, 1, 0])


def test_masks_follow_the_problem():
    env = SequencingEnv(make_problem())
    env.reset(seed=0)
    allowed = {env.problem.action_pair(i) for i in np.flatnonzero(env.action_masks())}
    assert allowed == {(b, s) for b in BLOCKS for s in ("s0", "s1")}
    assert env.action_masks().dtype == bool


def test_invalid_action_is_penalised_without_changing_the_state():
    env = SequencingEnv(make_problem(), invalid_penalty=77.0)
    before, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(action(env, "A", "s2"))
    np.testing.assert_array_equal(obs, before)
    assert reward == -77.0
    assert info["invalid"] and info["cost"] == 0.0
    assert not terminated and not truncated
    assert env.plan.steps == ()


def test_rewards_are_minus_costs_and_the_episode_terminates_when_complete():
    problem = make_problem()
    env = SequencingEnv(problem)
    env.reset(seed=0)
    best = optimal_plan(problem)
    rewards, terminated = [], False
    for block, slot in best.steps:
        _, reward, terminated, truncated, _ = env.step(action(env, block, slot))
        rewards.append(reward)
    assert terminated and not truncated
    assert -sum(rewards) == pytest.approx(best.cost)
    assert env.plan == best
    assert env.render() is None


def test_truncates_after_max_steps():
    env = SequencingEnv(make_problem(), max_steps=4)
    env.reset(seed=0)
    flags = [env.step(action(env, "A", "s2"))[2:4] for _ in range(4)]
    assert flags == [(False, False)] * 3 + [(False, True)]


def test_factory_problems_depend_on_the_reset_seed():
    env = SequencingEnv(make_problem)
    env.reset(seed=3)
    first = env.problem.cost(HOME, "A", "s0")
    env.reset(seed=4)
    assert env.problem.cost(HOME, "A", "s0") != first
    env.reset(seed=3)
    assert env.problem.cost(HOME, "A", "s0") == first


def test_factory_must_keep_the_ids():
    calls = iter([make_problem(0), SequencingProblem.build(["x"], {}, ["A"], None, len)])
    env = SequencingEnv(lambda rng: next(calls))
    with pytest.raises(PlanningError, match="other slot or block ids"):
        env.reset(seed=0)


def test_out_of_space_action_raises():
    env = SequencingEnv(make_problem())
    env.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction):
        env.step(env.action_space.n)


@pytest.mark.slow
def test_maskable_ppo_learns_briefly_and_completes_a_valid_plan():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    env = SequencingEnv(make_problem())
    model = sb3_contrib.MaskablePPO(
        "MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu"
    )
    model.learn(total_timesteps=256)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        chosen, _ = model.predict(obs, action_masks=env.action_masks(), deterministic=True)
        obs, _, terminated, truncated, info = env.step(chosen)
        assert not info["invalid"]
        done = terminated or truncated
    assert terminated
    assert plan_cost(env.problem, env.plan.steps) == pytest.approx(env.plan.cost)
