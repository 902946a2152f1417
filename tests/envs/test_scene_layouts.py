"""`assemblyrl/Sequencing-v0` honours `reset(seed=...)` for the layout of the loose blocks.

The cost lab is replaced by straight-line costs from the blocks' poses (the layout is what is
tested; `tests/sim/test_sequencing_in_cell.py` runs the real lab), so these take milliseconds.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import assemblyrl.envs.scene as scene
from assemblyrl.errors import ConfigError
from assemblyrl.experiments.sequencing import scene as run_scene
from assemblyrl.structures import resolve_structure

STRUCTURE = "tower:2"


class StraightLineCost:
    """A cost from the blocks' poses, counting how many scenes were costed."""

    made = 0

    def __init__(self, config, blocks, start=None) -> None:
        StraightLineCost.made += 1
        self.picks = {b.id: b.pose.position for b in blocks}
        self.failures = ()
        self.closed = False

    def __call__(self, location, block, slot) -> float:
        return float(round(1000 * math.dist((0.3, 0.0, 0.3), self.picks[block])))

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def make(monkeypatch):
    monkeypatch.setattr(scene, "scene_costs", StraightLineCost)
    StraightLineCost.made = 0
    envs = []

    def made(**kwargs):
        env = gym.make("assemblyrl/Sequencing-v0", structure=STRUCTURE, **kwargs)
        envs.append(env)
        return env

    yield made
    for env in envs:
        env.close()


def episode(env, seed=None):
    """Layout and rewards of the first feasible action at every step."""
    obs, info = env.reset(seed=seed)
    layout, rewards, done = info["layout"], [], False
    while not done:
        action = int(np.flatnonzero(info["action_mask"])[0])
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        done = terminated or truncated
    return obs, layout, rewards


def test_the_same_seed_gives_the_same_layout_and_episode(make):
    env = make(seed=0)
    obs, layout, rewards = episode(env, seed=3)
    again = episode(env, seed=3)
    assert (again[0] == obs).all() and again[1] == layout and again[2] == rewards
    other = make(seed=9)  # another environment, another constructor seed
    assert episode(other, seed=3)[1:] == (layout, rewards)


def test_different_seeds_give_different_layouts(make):
    env = make()
    layouts = [episode(env, seed=s)[1] for s in range(4)]
    assert all(layouts[i] != layouts[j] for i in range(4) for j in range(i))
    assert episode(env, seed=0)[2] != episode(env, seed=1)[2]


def test_a_reset_without_a_seed_continues_the_generator(make):
    env = make()
    first = episode(env, seed=5)[1]
    following = [episode(env)[1] for _ in range(3)]
    assert first not in following and len({str(layout) for layout in following}) == 3
    assert episode(env, seed=5)[1] == first
    assert [episode(env)[1] for _ in range(3)] == following  # reproducible from the seed


def test_the_layout_is_the_runs_of_that_seed(make):
    env = make(seed=4)
    _, info = env.reset()  # the constructor's seed until a reset is given one
    blocks, _ = run_scene(resolve_structure(STRUCTURE), 4, env.unwrapped.scenes.config.layout)
    assert info["layout"] == {b.id: (b.pose.x, b.pose.y, b.pose.yaw) for b in blocks}
    assert env.unwrapped.blocks == tuple(blocks)
    _, info = env.reset(seed=8)
    blocks, _ = run_scene(resolve_structure(STRUCTURE), 8, env.unwrapped.scenes.config.layout)
    assert info["layout"] == {b.id: (b.pose.x, b.pose.y, b.pose.yaw) for b in blocks}


def test_a_layout_is_costed_once_while_it_repeats(make):
    env = make(seed=2)
    env.reset()
    env.reset(seed=2)
    assert StraightLineCost.made == 1  # the constructor's layout, kept
    costs = env.unwrapped.scenes._cost
    env.reset(seed=3)
    assert StraightLineCost.made == 2 and costs.closed  # the previous lab let go


def test_a_bad_seed_is_refused():
    with pytest.raises(ConfigError, match="seed must be at least 0"):
        gym.make("assemblyrl/Sequencing-v0", structure=STRUCTURE, seed=-1)
