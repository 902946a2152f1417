"""`--policy` and `train --planner policy` on the command line."""

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("torch")


def cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args], capture_output=True, text=True, env=env
    )


def one_line_error(result, message):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("assemblyrl: error:") and message in lines[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "--planner", "greedy", "--policy", "p.pt"], "--policy applies to the policy"),
        (["run", "--planner", "certified", "--policy", "p.pt"], "--policy applies to the policy"),
        (["plan", "--planner", "policy", "--policy", "nosuch.pt"], "policy file nosuch.pt"),
        (["run", "--planner", "policy", "--policy", "nosuch.pt"], "policy file nosuch.pt"),
        (["plan", "--planner", "policy", "--time-limit", "5"], "--time-limit applies"),
        (["train", "--planner", "policy", "--episodes", "5"], "--episodes does not apply"),
        (["train", "--planner", "policy", "--structure", "wall"], "--structure does not apply"),
        (["train", "--timesteps", "5"], "--timesteps does not apply to train --planner qlearning"),
        (["train", "--planner", "greedy"], "choose one of: qlearning, policy"),
        (["train", "--planner", "policy", "--resume"], "--resume needs --out"),
    ],
)
def test_bad_policy_options(args, message):
    one_line_error(cli(*args), message)


def test_damaged_policy_file_is_refused_before_any_work(tmp_path):
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes(b"not a policy")
    result = cli("plan", "--planner", "policy", "--policy", str(damaged))
    one_line_error(result, "cannot be read as a policy")


@pytest.mark.slow
def test_train_writes_checkpoint_curve_report_and_resumes(tmp_path):
    pytest.importorskip("sb3_contrib")
    out = tmp_path / "policy"
    temporary = tmp_path / "tmp"  # the run's temporary directory
    temporary.mkdir()
    env = {**os.environ, "TMPDIR": str(temporary)}
    args = ["--timesteps", "256", "--out", str(out), "--json"]
    first = cli("train", "--planner", "policy", *args, env=env)
    assert first.returncode == 0, first.stderr
    # no empty SB3-<time> folder from SB3's own logger (torch keeps its compile cache there)
    assert not list(temporary.glob("SB3-*"))
    report = json.loads(first.stdout)
    for name in ("checkpoint.zip", "policy.pt", "learning_curve.png", "curve.json"):
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "training.json").read_text()) == report
    assert report["timesteps"] >= 256 and report["episodes"] > 0
    args = ["--timesteps", str(report["timesteps"] + 256), "--out", str(out), "--resume"]
    second = cli("train", "--planner", "policy", *args, "--json")
    assert second.returncode == 0, second.stderr
    resumed = json.loads(second.stdout)
    assert resumed["resumed_from"] == report["timesteps"]
    assert resumed["timesteps"] > report["timesteps"]
    curve = json.loads((out / "curve.json").read_text())["episodes"]
    assert len(curve) == resumed["episodes"] > report["episodes"]
    again = cli("train", "--planner", "policy", "--timesteps", "256", "--out", str(out))
    one_line_error(again, "already holds files")
    from assemblyrl.planning.policy import PolicyPlanner
    from assemblyrl.planning.synthetic import scene_problem

    problem = scene_problem("tower:8", 0)  # 16 blocks: larger than any training structure
    plan = PolicyPlanner(out / "policy.pt", samples=2).plan(problem)
    assert sorted(s for _, s in plan.steps) == sorted(problem.slots)


@pytest.mark.slow
def test_a_resumed_run_goes_on_with_new_layouts_not_the_first_runs_again(tmp_path, monkeypatch):
    pytest.importorskip("sb3_contrib")
    import assemblyrl.experiments.policy as training

    drawn: list = []
    original = training.random_problem

    def recording(rng):
        problem = original(rng)
        # the costs from home of every pair: whole timesteps, so all of them tell layouts apart
        costs = tuple(problem.cost("home", b, s) for b in problem.blocks for s in problem.slots)
        drawn.append((problem.slots, costs))
        return problem

    monkeypatch.setattr(training, "random_problem", recording)
    out = tmp_path / "run"
    done = training.train_policy(
        training.PolicyTrainRequest(timesteps=64, out=out, checkpoint_every=64)
    )
    first = list(drawn)
    drawn.clear()
    more = done["timesteps"] + 64  # a rollout is longer than 64 steps: go on past the first
    training.train_policy(
        training.PolicyTrainRequest(timesteps=more, out=out, resume=True, checkpoint_every=64)
    )
    assert drawn and first
    assert not set(drawn) & set(first)  # not one of the first run's layouts drawn again
