"""`assemblyrl baseline`: train a low-level HER agent, checkpointed, then evaluate it.

The run folder holds `config.json` (written first), `curve.csv` (one row per training episode,
appended as each ends), `curve.png` and a checkpoint (redrawn at every checkpoint),
`tensorboard/`, and at the end `model.zip`, `evaluation.gif` (the first held-out layout) and
`report.json`. `--resume` goes on from the last checkpoint: an interrupted run loses at most
one checkpoint interval.
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path

from assemblyrl.baselines.settings import ALGORITHMS, describe
from assemblyrl.envs import ROBOT_NAMES, STRUCTURE_NAMES
from assemblyrl.errors import ConfigError, Interrupted
from assemblyrl.outputs import RunDirectory
from assemblyrl.validation import require_choice, require_int, require_seed

BASELINE_FILES = (
    "config.json",
    "curve.csv",
    "curve.png",
    "checkpoint.json",
    "checkpoints",
    "tensorboard",
    "model.zip",
    "evaluation.gif",
    "report.json",
)
CURVE_FIELDS = ("timesteps", "episode_reward", "episode_length", "success", "wall_s")
MAX_TIMESTEPS = 10**8
MAX_ENVS = 64
#: what must match for a run to resume another one's checkpoint
RESUME_KEYS = ("algo", "structure", "robot", "seed", "n_envs")


@dataclass(frozen=True)
class BaselineRequest:
    """The options of `assemblyrl baseline`, checked when made (outputs included)."""

    algo: str
    structure: str = "tower"
    robot: str = "panda"
    timesteps: int = 100_000
    n_envs: int = 1
    seed: int = 0
    eval_episodes: int = 50
    out: Path | None = None
    resume: bool = False
    checkpoint_every: int = 10_000
    overwrite: bool = False

    def __post_init__(self) -> None:
        from assemblyrl.baselines.sb3 import EVAL_SEED, require_extra

        require_choice("algorithm", self.algo, ALGORITHMS)
        if self.structure not in STRUCTURE_NAMES:
            raise ConfigError(
                f"--structure {self.structure!r}: the low-level baselines have environments "
                f"for {', '.join(STRUCTURE_NAMES)}"
            )
        require_choice("robot", self.robot, ROBOT_NAMES)
        require_int("--timesteps", self.timesteps, 1, MAX_TIMESTEPS)
        require_int("--n-envs", self.n_envs, 1, MAX_ENVS)
        require_int("--eval-episodes", self.eval_episodes, 1)
        require_int("--checkpoint-every", self.checkpoint_every, 1)
        require_seed("--seed", self.seed, self.n_envs)
        # a resumed run seeds its envs from seed + steps done: all below the evaluation's
        highest = EVAL_SEED - self.timesteps - self.n_envs
        if self.seed > highest:
            raise ConfigError(
                f"--seed must be at most {highest}: training seeds run up to seed + "
                f"--timesteps, and the evaluation layouts' seeds start at {EVAL_SEED}"
            )
        if self.resume and self.out is None:
            raise ConfigError("--resume needs --out, the folder of the run to go on with")
        if self.resume and self.overwrite:
            raise ConfigError("--resume goes on with the run in --out; --overwrite starts anew")
        require_extra()
        _ = self.folder  # refused now, before any work, if it cannot be used
        if self.resume:
            self._check_resumable()

    @cached_property
    def folder(self) -> RunDirectory:
        if self.resume:  # the run's own folder, written on in: nothing to refuse or remove
            return RunDirectory(self.out, (), overwrite=True)
        return RunDirectory(self.out, BASELINE_FILES, self.overwrite)

    def config(self) -> dict:
        return {
            "algo": self.algo,
            "structure": self.structure,
            "robot": self.robot,
            "seed": self.seed,
            "n_envs": self.n_envs,
            "checkpoint_every": self.checkpoint_every,
            "hyperparameters": describe(self.algo),
        }

    def checkpoint(self):
        """The checkpoint in force in the output folder (a `CheckpointState`), or None."""
        from assemblyrl.baselines.sb3 import Checkpoints

        return Checkpoints(self.folder.path).latest()

    def _check_resumable(self) -> None:
        state = self.checkpoint()
        if state is None:
            raise ConfigError(
                f"--out {self.out}: no checkpoint to resume (checkpoint.json is missing or "
                "damaged); start anew with --overwrite"
            )
        mine = self.config()
        for key in RESUME_KEYS:
            if state.config.get(key) != mine[key]:
                raise ConfigError(
                    f"--resume: the checkpoint in {self.out} was made with {key} "
                    f"{state.config.get(key)!r}, not {mine[key]!r}"
                )
        if state.timesteps > self.timesteps:
            raise ConfigError(
                f"--timesteps {self.timesteps}: the checkpoint in {self.out} is at step "
                f"{state.timesteps} already; give at least that"
            )


@dataclass(frozen=True)
class BaselineReport:
    """What a baseline run measured."""

    algo: str
    structure: str
    robot: str
    timesteps: int
    success_rate: float
    mean_reward: float
    eval_episodes: int
    eval_successes: int
    mean_episode_length: float
    mean_blocks_placed: float
    mean_blocks_moved: float
    train_steps_per_s: float
    train_seconds: float
    projected_hours_50m: float
    training_episodes: int
    training_successes: int
    n_envs: int
    seed: int
    resumed_from: int | None
    hyperparameters: dict = field(default_factory=dict)
    out: str = ""

    def to_json(self) -> dict:
        return asdict(self)

    def text(self) -> str:
        return (
            f"{self.algo} on the {self.structure} ({self.robot}): {self.timesteps} steps at "
            f"{self.train_steps_per_s:.0f} steps/s ({self.training_successes} of "
            f"{self.training_episodes} training episodes built it); held-out layouts: "
            f"{self.eval_successes}/{self.eval_episodes} built, mean reward "
            f"{self.mean_reward:.1f}, {self.mean_blocks_placed:.1f} blocks in their slots and "
            f"{self.mean_blocks_moved:.1f} moved at the end; the paper's 50M steps would take "
            f"{self.projected_hours_50m:.0f} h here; report, curve and model in {self.out}"
        )


class _Curve:
    """The learning curve's CSV, one row per training episode, appended as each ends."""

    def __init__(self, path: Path, keep_until: int | None) -> None:
        self.path = path
        rows = self.rows()
        if keep_until is not None:  # episodes after the checkpoint are trained again
            rows = [r for r in rows if int(r["timesteps"]) <= keep_until]
        with open(path, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, CURVE_FIELDS)
            writer.writeheader()
            writer.writerows(rows)

    def rows(self) -> list[dict]:
        if not self.path.is_file():
            return []
        with open(self.path, newline="", encoding="utf-8") as handle:
            return list(csv.DictReader(handle))

    def append(self, episode, wall_offset: float) -> None:
        with open(self.path, "a", newline="", encoding="utf-8") as handle:
            csv.writer(handle).writerow(
                (
                    episode.timesteps,
                    round(float(episode.reward), 3),
                    int(episode.length),
                    int(episode.success),
                    round(wall_offset + episode.wall_s, 2),
                )
            )


def run_baseline(request: BaselineRequest) -> BaselineReport:
    """Train (or go on training) and evaluate one algorithm on one structure."""
    from assemblyrl.baselines import sb3  # noqa: F401  (without torch: refused before any write)

    folder = request.folder
    folder.start()
    try:
        return _run_in(request, folder)
    finally:
        folder.release()  # ended, interrupted too: a --resume may have the folder now


def _run_in(request: BaselineRequest, folder) -> BaselineReport:
    from assemblyrl.baselines import sb3

    checkpoints = sb3.Checkpoints(folder.path)
    state = checkpoints.latest() if request.resume else None
    if state is None:
        folder.write_json("config.json", request.config())
    done = 0 if state is None else state.timesteps
    curve = _Curve(folder.path / "curve.csv", None if state is None else done)
    env = sb3.make_env(request.robot, request.structure, request.n_envs, request.seed + done)
    try:
        if state is None:
            episode_steps = STRUCTURE_NAMES[request.structure][1]
            tensorboard = folder.path / "tensorboard"
            model = sb3.new_model(
                request.algo, env, request.seed, request.timesteps, episode_steps, tensorboard
            )
        else:
            seed = request.seed + done
            model = checkpoints.load(request.algo, env, state, seed, request.timesteps)
        train_seconds = _train(request, model, checkpoints, curve, state)
    finally:
        sb3.close_env(env)
    model.save(folder.path / "model.zip")
    label = f"evaluating {request.algo} {request.structure}"
    evaluation = sb3.evaluate(model, request.robot, request.structure, request.eval_episodes, label)
    report = _report(request, model, evaluation, curve.rows(), train_seconds, state)
    folder.write_bytes("evaluation.gif", evaluation.video)
    folder.write_json("report.json", report.to_json())
    return report


def _train(request: BaselineRequest, model, checkpoints, curve: _Curve, state) -> float:
    """Learn up to `request.timesteps`, checkpointing; returns the training seconds in all."""
    from assemblyrl.baselines import sb3

    before = 0.0 if state is None else state.train_seconds
    started = time.perf_counter()
    label = f"{request.algo} {request.structure}"

    def seconds() -> float:
        return before + time.perf_counter() - started

    def save(model) -> None:
        checkpoints.save(model, request.config(), seconds())
        request.folder.write_bytes("curve.png", _curve_png(curve.rows(), label))

    callback = sb3.progress_callback(
        request.timesteps,
        request.checkpoint_every,
        lambda episode: curve.append(episode, before),
        save,
        f"training {label}",
    )
    remaining = request.timesteps - model.num_timesteps
    if remaining <= 0:
        return before
    try:
        model.learn(
            remaining, callback=callback, reset_num_timesteps=False, tb_log_name=request.algo
        )
    except KeyboardInterrupt:
        callback.stop()
        kept = checkpoints.latest()
        at = "no checkpoint yet" if kept is None else f"the checkpoint at step {kept.timesteps}"
        raise Interrupted(
            f"interrupted at step {model.num_timesteps}; {at} is kept in "
            f"{request.folder.path} (go on with --resume)"
        ) from None
    save(model)
    return seconds()


def _report(request, model, evaluation, rows, train_seconds: float, state) -> BaselineReport:
    from assemblyrl.baselines import sb3

    rate = model.num_timesteps / train_seconds if train_seconds > 0 else 0.0
    return BaselineReport(
        algo=request.algo,
        structure=request.structure,
        robot=request.robot,
        timesteps=int(model.num_timesteps),
        success_rate=evaluation.success_rate,
        mean_reward=evaluation.mean_reward,
        eval_episodes=evaluation.episodes,
        eval_successes=evaluation.successes,
        mean_episode_length=evaluation.mean_length,
        mean_blocks_placed=evaluation.mean_blocks_placed,
        mean_blocks_moved=evaluation.mean_blocks_moved,
        train_steps_per_s=round(rate, 1),
        train_seconds=round(train_seconds, 1),
        projected_hours_50m=round(sb3.projected_hours(rate), 1),
        training_episodes=len(rows),
        training_successes=sum(int(r["success"]) for r in rows),
        n_envs=request.n_envs,
        seed=request.seed,
        resumed_from=None if state is None else state.timesteps,
        hyperparameters={**describe(request.algo), **sb3.effective_settings(model)},
        out=str(request.folder.path),
    )


def _curve_png(rows: list[dict], label: str, window: int = 20) -> bytes:
    """Episode reward and success rate (moving means over `window` episodes) vs. timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    if rows:
        steps = np.array([int(r["timesteps"]) for r in rows])
        reward = np.array([float(r["episode_reward"]) for r in rows])
        success = np.array([float(r["success"]) for r in rows])
        k = min(window, len(rows))
        kernel = np.ones(k) / k
        top.plot(steps, reward, ".", alpha=0.3, label="episode")
        top.plot(steps[k - 1 :], np.convolve(reward, kernel, "valid"), label=f"mean of {k}")
        bottom.plot(steps[k - 1 :], np.convolve(success, kernel, "valid"))
        top.legend(loc="lower right")
    top.set_ylabel("episode reward")
    bottom.set_ylabel(f"success rate ({window} episodes)")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel("training timesteps")
    top.set_title(f"{label}: training episodes")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()
