"""Sequencing on the learned cost model, against execution in full simulation."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import assemblyrl  # noqa: F401  (registers the environments)
from assemblyrl.episode import run_episode
from assemblyrl.experiments.sequencing import CompareRequest, PlanRequest, compare, plan_report
from assemblyrl.pipeline import RunConfig
from assemblyrl.structures import resolve_structure

pytestmark = pytest.mark.sim


@pytest.fixture(autouse=True)
def private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def test_the_model_predicts_full_simulation_and_optimal_is_never_beaten():
    planners = ("optimal", "qlearning", "greedy", "fixed", "random")
    report = compare(CompareRequest(resolve_structure("tower:2"), (3,), planners))
    runs = {r["planner"]: r for r in report["runs"]}
    best = runs["optimal"]["model_timesteps"]
    for planner, run in runs.items():
        assert run["success"], (planner, run["failure"])
        assert run["model_timesteps"] >= best - 1e-9, planner
        # the learned model is within 3% of what the executed plan really took
        assert (
            abs(run["model_timesteps"] - run["executed_timesteps"])
            <= 0.03 * run["executed_timesteps"]
        )
    assert runs["qlearning"]["model_timesteps"] <= 1.01 * best


def test_plan_report_is_deterministic_and_costed_on_the_model():
    a = plan_report(PlanRequest("tower:1", 4, "qlearning"))
    b = plan_report(PlanRequest(resolve_structure("tower:1"), 4, "qlearning"))
    assert a["order"] == b["order"] and a["cost_timesteps"] == b["cost_timesteps"]
    assert a["optimal_cost_timesteps"] <= a["cost_timesteps"]
    fixed = plan_report(PlanRequest("tower:1", 4, "fixed"))
    assert fixed["order"] == [["B1", "L1-a"], ["B2", "L1-b"]]


@pytest.mark.parametrize("source", ["model", "simulation"])
def test_registered_env(source):
    env = gym.make("assemblyrl/Sequencing-v0", structure="tower:2", cost_source=source, seed=2)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    # the upper layer is not supported yet: its actions are masked, penalised, change nothing
    masked = np.flatnonzero(~info["action_mask"])
    assert len(masked) > 0
    obs2, reward, terminated, _, _ = env.step(int(masked[0]))
    assert reward == -env.unwrapped.invalid_penalty and (obs2 == obs).all() and not terminated
    total, done = 0.0, False
    while not done:
        action = int(np.flatnonzero(info["action_mask"])[0])
        obs, reward, terminated, truncated, info = env.step(action)
        assert reward < -30  # a real pick-and-place takes ~45-60 control timesteps
        total += reward
        done = terminated or truncated
    assert terminated and len(env.unwrapped.plan.steps) == 4
    assert total == -env.unwrapped.plan.cost
    env.close()


def test_registered_env_lays_out_the_seed_it_is_reset_with():
    env = gym.make("assemblyrl/Sequencing-v0", structure="tower:1")

    def rewards(seed):
        _, info = env.reset(seed=seed)
        taken, done = [], False
        while not done:
            action = int(np.flatnonzero(info["action_mask"])[0])
            _, reward, terminated, truncated, info = env.step(action)
            taken.append(reward)
            done = terminated or truncated
        return taken

    first = rewards(3)
    assert rewards(3) == first  # the same layout, costed the same in the cost lab
    assert rewards(4) != first
    env.close()


def test_unknown_cost_source():
    from assemblyrl.errors import ConfigError

    with pytest.raises(ConfigError, match="cost source"):
        gym.make("assemblyrl/Sequencing-v0", structure="tower:1", cost_source="oracle")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "assemblyrl.cli", *args],
                          capture_output=True, text=True)  # fmt: skip


def test_plan_and_train_cli(tmp_path):
    plan = cli("plan", "--structure", "tower:1", "--seed", "6", "--planner", "optimal", "--json")
    assert plan.returncode == 0, plan.stderr
    report = json.loads(plan.stdout)
    assert report["cost_timesteps"] == report["optimal_cost_timesteps"]
    assert len(report["order"]) == 2
    out = tmp_path / "train"
    train = cli("train", "--structure", "tower:1", "--seed", "6", "--episodes", "300",
                "--out", str(out), "--json")  # fmt: skip
    assert train.returncode == 0, train.stderr
    trained = json.loads(train.stdout)
    assert trained["cost_timesteps"] == pytest.approx(report["cost_timesteps"])
    for name in ("qtable.npz", "learning_curve.png", "training.json"):
        assert (out / name).stat().st_size > 100
    assert cli("plan", "--planner", "clever").returncode == 2


def test_run_executes_a_learned_plan():
    # the open loop: the cost model predicts pick-and-places, not the looks between them
    tower = resolve_structure("tower:1")
    config = RunConfig(tower, state="truth", planner="qlearning", inspect=False)
    record = run_episode(config, 8)
    assert record.success and record.predicted_timesteps is not None
    assert abs(record.predicted_timesteps - record.timesteps) <= 0.03 * record.timesteps
