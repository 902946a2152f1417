"""The low-level goal environments of the HER baselines."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import registry
from gymnasium.utils.env_checker import check_env
from scripted import ScriptedAssembler

import assemblyrl  # noqa: F401  (registers the environments)
from assemblyrl.envs import ROBOT_NAMES, STRUCTURE_NAMES, env_id
from assemblyrl.envs.lowlevel import MAX_STEP
from assemblyrl.episode import layout_blocks
from assemblyrl.sim.scorer import verify
from assemblyrl.tasks import success

pytestmark = pytest.mark.sim

IDS = [env_id(r, s) for r in ROBOT_NAMES for s in STRUCTURE_NAMES]


def test_one_registration_loop_makes_every_robot_and_structure():
    assert sorted(IDS) == sorted(
        [
            "assemblyrl/PandaTower-v0",
            "assemblyrl/PandaWall-v0",
            "assemblyrl/KinovaTower-v0",
            "assemblyrl/KinovaWall-v0",
        ]
    )
    steps = {i: registry[i].max_episode_steps for i in IDS}
    assert steps == {i: 350 if "Tower" in i else 500 for i in IDS}


@pytest.mark.parametrize("name", IDS)
def test_every_goal_env_passes_both_checkers(name):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(name)
    try:
        with warnings.catch_warnings():
            # unbounded Box spaces (positions and velocities) are what they are
            warnings.filterwarnings("ignore", message=".*infinity.*")
            check_env(env.unwrapped)
            sb3_check_env(env.unwrapped, warn=True)
    finally:
        env.close()


@pytest.fixture(scope="module")
def tower():
    env = gym.make("assemblyrl/PandaTower-v0")
    yield env
    env.close()


def test_layouts_are_drawn_as_the_cell_draws_them(tower):
    obs, _ = tower.reset(seed=7)
    u = tower.unwrapped
    expected = layout_blocks(u.structure, u.cell.layout, np.random.default_rng(7))
    got = obs["observation"][9:].reshape(-1, 12)[:, :2]
    assert np.allclose(got, [[b.pose.x, b.pose.y] for b in expected], atol=1e-9)


def test_compute_reward_agrees_with_the_steps_reward_and_is_vectorised(tower):
    obs, _ = tower.reset(seed=1)
    rng = np.random.default_rng(0)
    achieved, desired, rewards = [], [], []
    for _ in range(40):
        obs, reward, terminated, _, info = tower.step(rng.uniform(-1, 1, 5).astype(np.float32))
        assert reward == tower.unwrapped.compute_reward(
            obs["achieved_goal"], obs["desired_goal"], info
        )
        assert info["is_success"] == terminated == (reward == 0.0)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(reward)
    # HER relabels with achieved goals: where every block stands (tilt under 10°, either way
    # up) that is a reached goal; a state with a fallen block reaches no goal at all
    achieved = np.array(achieved)
    standing = np.all(achieved.reshape(40, -1, 6)[:, :, 5] >= math.cos(math.radians(10)), axis=1)
    batch = tower.unwrapped.compute_reward(achieved, achieved, None)
    assert batch.shape == (40,)
    assert np.array_equal(batch, np.where(standing, 0.0, -1.0))
    fallen = achieved.copy()
    fallen[:, 5] = math.cos(math.radians(30))  # block 1 tipped 30°
    assert np.all(tower.unwrapped.compute_reward(fallen, fallen, None) == -1.0)
    assert np.array_equal(
        tower.unwrapped.compute_reward(np.array(achieved), np.array(desired), None), rewards
    )


def test_tool_targets_stay_in_the_workspace(tower):
    tower.reset(seed=2)
    u = tower.unwrapped
    for _ in range(30):
        tower.step(np.array([1.0, 1.0, 1.0, 0.0, 0.0], dtype=np.float32))
    position, _ = u.cell.controller.tool_pose()
    assert np.all(position <= u._high + 0.01)
    assert position[2] > u._high[2] - MAX_STEP  # it did go up to the ceiling


@pytest.mark.parametrize(("name", "seed"), [("assemblyrl/PandaWall-v0", 4)])
def test_success_is_the_scorers_check_on_the_same_state(name, seed):
    """A scripted policy builds the structure through the env's actions: the step that
    completes it is rewarded 0 and ends the episode exactly when the scorer's `verify`
    first passes on the cell."""
    env = gym.make(name, max_episode_steps=1200)
    try:
        obs, _ = env.reset(seed=seed)
        u = env.unwrapped
        policy = ScriptedAssembler(env)
        for step in range(1200):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            checks = verify(u.cell, u.structure, u.cell.layout, u.tolerances)
            scorer = success(checks, len(u.structure.slots))
            assert scorer == terminated == info["is_success"] == (reward == 0.0), step
            assert reward == u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
            if terminated or truncated:
                break
        assert terminated, "the scripted policy should build it"
        assert policy.job >= len(u.structure.slots) - 1
    finally:
        env.close()


def test_a_box_upside_down_stands(tower):
    """A finger landing on a block's edge can flip it: upside down it lies as flat."""
    tower.reset(seed=3)
    cell = tower.unwrapped.cell
    body = cell.sim._bodies_idx["block:B1"]
    position, _ = cell.client.getBasePositionAndOrientation(body)
    flipped = cell.client.getQuaternionFromEuler((math.pi, 0.0, 0.3))
    cell.client.resetBasePositionAndOrientation(body, position, flipped)
    pose, tilt = cell.block_state("B1")
    assert tilt == pytest.approx(0.0, abs=1e-6)
    assert pose.yaw == pytest.approx(0.3, abs=1e-6)
