"""`assemblyrl baseline`: tiny-budget training and evaluation of each algorithm, resume,
and the errors that come before any work."""

import csv
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from assemblyrl.baselines.settings import ALGORITHMS
from assemblyrl.cli import main
from assemblyrl.errors import ConfigError, Interrupted


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args], capture_output=True, text=True
    )


def baseline(tmp_path, *args):
    result = cli("baseline", *args, "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def curve(folder):
    with open(folder / "curve.csv") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
# every algorithm on the tower; the wall (the same env code, another structure and budget) once,
# to keep the suite's time down
@pytest.mark.parametrize(
    ("algo", "structure", "steps"),
    [(algo, "tower", 350) for algo in sorted(ALGORITHMS)] + [("sac", "wall", 500)],
)
def test_each_algorithm_trains_and_evaluates(tmp_path, algo, structure, steps):
    out = tmp_path / "run"
    report = baseline(
        tmp_path, "--algo", algo, "--structure", structure, "--timesteps", str(steps + 150),
        "--eval-episodes", "2", "--checkpoint-every", "250", "--out", str(out),
    )  # fmt: skip
    for key in ("algo", "structure", "robot", "timesteps", "success_rate", "mean_reward",
                "eval_episodes", "train_steps_per_s"):  # fmt: skip
        assert key in report
    assert (report["algo"], report["structure"], report["robot"]) == (algo, structure, "panda")
    assert report["timesteps"] == steps + 150
    assert -steps <= report["mean_reward"] <= 0
    assert report["eval_episodes"] == 2
    assert 0.0 <= report["success_rate"] <= 1.0
    assert report["train_steps_per_s"] > 0
    rows = curve(out)
    assert len(rows) == report["training_episodes"] >= 1
    assert all(-steps <= float(r["episode_reward"]) <= 0 for r in rows)
    for name in ("config.json", "report.json", "model.zip", "curve.png", "checkpoint.json"):
        assert (out / name).is_file(), name
    assert list((out / "tensorboard").rglob("events.out.tfevents.*"))
    state = json.loads((out / "checkpoint.json").read_text())
    assert state["timesteps"] == steps + 150
    assert (out / state["path"] / "replay_buffer.pkl").is_file()


@pytest.mark.slow
def test_resume_continues_the_step_count(tmp_path):
    out = tmp_path / "run"
    common = ("--algo", "sac", "--eval-episodes", "1", "--checkpoint-every", "200")
    first = baseline(tmp_path, *common, "--timesteps", "400", "--out", str(out))
    assert first["timesteps"] == 400 and first["resumed_from"] is None
    before = curve(out)
    assert [int(r["timesteps"]) for r in before] == [350]
    second = baseline(tmp_path, *common, "--timesteps", "800", "--out", str(out), "--resume")
    assert second["timesteps"] == 800
    assert second["resumed_from"] == 400
    rows = curve(out)
    # the first run's rows kept as they were, then the resumed run's: its first episode
    # starts at the checkpoint (the one running there was cut) and ends 350 steps later
    assert rows[:1] == before
    assert [int(r["timesteps"]) for r in rows] == [350, 750]
    assert second["training_episodes"] == 2
    # one TensorBoard run, continued
    assert len(list((out / "tensorboard").iterdir())) == 1


@pytest.mark.slow
def test_an_interrupted_run_loses_at_most_one_interval(tmp_path, monkeypatch):
    from assemblyrl.envs.lowlevel import AssemblyGoalEnv
    from assemblyrl.experiments.baseline import BaselineRequest, run_baseline

    calls = {"n": 0, "at": None}
    step = AssemblyGoalEnv.step

    def interrupted_step(self, action):
        calls["n"] += 1
        if calls["n"] == calls["at"]:
            raise KeyboardInterrupt
        return step(self, action)

    monkeypatch.setattr(AssemblyGoalEnv, "step", interrupted_step)
    out = tmp_path / "run"
    request = dict(algo="td3", timesteps=800, eval_episodes=1, checkpoint_every=400, out=out)
    # the interruption comes at step 760: after the checkpoint at 400 and an episode that
    # ended at 700, whose row must go (it is trained again)
    calls["at"] = 760
    with pytest.raises(Interrupted, match="checkpoint at step 400"):
        run_baseline(BaselineRequest(**request))
    assert json.loads((out / "checkpoint.json").read_text())["timesteps"] == 400
    assert [int(r["timesteps"]) for r in curve(out)] == [350, 700]
    assert not (out / "report.json").exists()
    monkeypatch.setattr(AssemblyGoalEnv, "step", step)
    report = run_baseline(BaselineRequest(**request, resume=True))
    assert report.timesteps == 800 and report.resumed_from == 400
    assert [int(r["timesteps"]) for r in curve(out)] == [350, 750]


@pytest.mark.slow
def test_parallel_envs_run_in_subprocesses(tmp_path):
    from assemblyrl.baselines.sb3 import close_env, make_env

    env = make_env("panda", "tower", 2, seed=5)
    try:
        assert type(env).__name__ == "SubprocVecEnv"
        first = env.reset()["observation"]
        assert not np.allclose(first[0], first[1])  # seeds 5 and 6: two layouts
    finally:
        close_env(env)
    report = baseline(
        tmp_path, "--algo", "sac", "--timesteps", "800", "--n-envs", "2", "--eval-episodes", "1",
        "--out", str(tmp_path / "run"),
    )  # fmt: skip
    assert report["n_envs"] == 2 and report["timesteps"] == 800
    assert report["hyperparameters"]["gradient_steps"] == 4  # 0.4 per transition, 2 envs
    assert report["hyperparameters"]["learning_starts"] == 700


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algo", "ppo"], "unknown algorithm"),
        (["--algo", "sac", "--structure", "pyramid"], "environments for tower, wall"),
        (["--algo", "sac", "--robot", "ur5"], "unknown robot"),
        (["--algo", "sac", "--timesteps", "0"], "--timesteps"),
        (["--algo", "sac", "--n-envs", "0"], "--n-envs"),
        (["--algo", "sac", "--eval-episodes", "0"], "--eval-episodes"),
        (["--algo", "sac", "--seed", "-1"], "--seed"),
        (["--algo", "sac", "--resume"], "--resume needs --out"),
        (["--algo", "sac", "--checkpoint-every", "0"], "--checkpoint-every"),
        (["--algo", "sac", "--seed", "999999990"], "evaluation layouts' seeds start at"),
        (["--algo", "sac", "--timesteps", "1000000000"], "--timesteps"),
        (["--algo", "sac", "--out", "x", "--resume", "--overwrite"], "starts anew"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(args, message, capsys):
    assert main(["baseline", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_resume_needs_a_matching_checkpoint(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["baseline", "--algo", "sac", "--out", str(empty), "--resume"]) == 2
    assert "no checkpoint to resume" in capsys.readouterr().err
    other = tmp_path / "other"
    other.mkdir()
    config = {"algo": "td3", "structure": "tower", "robot": "panda", "seed": 0, "n_envs": 1}
    state = {"config": config, "timesteps": 10, "train_seconds": 1.0, "path": "x"}
    (other / "checkpoint.json").write_text(json.dumps(state))
    from assemblyrl.experiments.baseline import BaselineRequest

    with pytest.raises(ConfigError, match="made with algo 'td3', not 'sac'"):
        BaselineRequest("sac", out=other, resume=True)


def test_a_used_folder_is_refused_before_training(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["baseline", "--algo", "sac", "--out", str(tmp_path)]) == 2
    assert "already holds files" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_resume_refuses_fewer_steps_than_the_checkpoint_has(tmp_path):
    from assemblyrl.experiments.baseline import BaselineRequest

    config = {"algo": "sac", "structure": "tower", "robot": "panda", "seed": 0, "n_envs": 1}
    state = {"config": config, "timesteps": 5000, "train_seconds": 1.0, "path": "x"}
    (tmp_path / "checkpoint.json").write_text(json.dumps(state))
    with pytest.raises(ConfigError, match="at step 5000 already"):
        BaselineRequest("sac", timesteps=4000, out=tmp_path, resume=True)


BLOCKER = textwrap.dedent(
    """
    import importlib.abc, sys
    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {"torch", "stable_baselines3", "sb3_contrib"}:
                raise ImportError(f"No module named {name!r} (blocked)")
    sys.meta_path.insert(0, Block())
    """
)


def test_the_core_and_cli_import_without_torch():
    code = BLOCKER + textwrap.dedent(
        """
        import gymnasium as gym
        import assemblyrl, assemblyrl.cli, assemblyrl.pipeline, assemblyrl.experiments.baseline
        assemblyrl.cli.build_parser()
        gym.make("assemblyrl/PandaTower-v0").close()
        assert not any(m.split(".")[0] in {"torch", "stable_baselines3"} for m in sys.modules)
        sys.exit(assemblyrl.cli.main(["baseline", "--algo", "sac", "--timesteps", "10"]))
        """
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0] == (
        "assemblyrl: error: torch is not installed; install it with: pip install torch "
        "--index-url https://download.pytorch.org/whl/cpu, then pip install -e '.[baselines]' "
        "in the assemblyrl clone"
    )
