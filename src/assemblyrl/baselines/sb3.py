"""DDPG, TD3, SAC and TQC with hindsight experience replay, on the low-level goal envs.

Needs the `baselines` extra (Stable-Baselines3, sb3-contrib, torch, TensorBoard), imported
here and nowhere else in the package, lazily, so the rest runs without it.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import json
import math
import shutil
import time
import warnings
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from assemblyrl.baselines.settings import (
    ALGORITHMS,
    SHARED,
    TRAIN_EVERY,
    UPDATES_PER_STEP,
)
from assemblyrl.envs import env_id
from assemblyrl.errors import MissingDependencyError, warn
from assemblyrl.outputs import atomic_write_json
from assemblyrl.tasks import GOAL_FIELDS

#: the modules the extra provides, and the package that provides each
_EXTRA = {
    "torch": "torch",
    "stable_baselines3": "stable-baselines3",
    "sb3_contrib": "sb3-contrib",
    "tensorboard": "tensorboard",
}
#: evaluation layouts come from seeds from here on, which training never uses
EVAL_SEED = 1_000_000_000
#: the success rate shown while training is over this many last episodes
RECENT = 100


def require_extra() -> None:
    """Refuse at once, naming the extra, if any library the baselines need is missing."""
    for module, package in _EXTRA.items():
        try:
            importlib.import_module(module)
        except ImportError:
            raise MissingDependencyError(package, "baselines") from None


def algorithm_class(name: str):
    """The Stable-Baselines3 (or sb3-contrib) class of an algorithm in `ALGORITHMS`."""
    require_extra()
    import torch

    # 64-unit layers: more threads only add synchronisation (measured: one is fastest), and
    # runs side by side would fight over the cores
    torch.set_num_threads(1)
    settings = ALGORITHMS[name]
    return getattr(importlib.import_module(settings.module), settings.cls)


@dataclass(frozen=True)
class Episode:
    """One finished training episode, as the learning curve records it."""

    timesteps: int
    reward: float
    length: int
    success: bool
    wall_s: float


def _make(name: str) -> gym.Env:
    # module-level, so subprocess workers unpickle it by reference: importing this module
    # imports `assemblyrl`, which registers the environments there too
    return gym.make(name)


def make_env(robot: str, structure: str, n_envs: int, seed: int):
    """The training envs: `SubprocVecEnv` when `n_envs` > 1, each seeded `seed + rank`."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    return make_vec_env(
        functools.partial(_make, env_id(robot, structure)),
        n_envs=n_envs,
        seed=seed,
        vec_env_cls=SubprocVecEnv if n_envs > 1 else DummyVecEnv,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )


def close_env(env) -> None:
    """Close the training envs; workers already stopped by Ctrl-C are not an error."""
    with contextlib.suppress(EOFError, BrokenPipeError, ConnectionError):
        env.close()


def new_model(name: str, env, seed: int, timesteps: int, episode_steps: int, tensorboard: Path):
    """A fresh learner with `ALGORITHMS[name]`'s settings on `env`.

    The replay buffer holds the source's 10^6 transitions, or the whole run if that is
    shorter (a buffer that never fills behaves the same). Learning starts once every env has
    finished one episode: hindsight replay samples from finished episodes only.
    """
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise

    settings = ALGORITHMS[name]
    n_actions = env.action_space.shape[0]
    noise = None
    if settings.action_noise is not None:
        sigma = settings.action_noise * np.ones(n_actions)
        noise = NormalActionNoise(np.zeros(n_actions), sigma)
    # `learn` may overshoot by one rollout of every env
    whole_run = timesteps + TRAIN_EVERY * env.num_envs
    return algorithm_class(name)(
        "MultiInputPolicy",
        env,
        learning_rate=SHARED["learning_rate"],
        batch_size=SHARED["batch_size"],
        tau=SHARED["tau"],
        gamma=SHARED["gamma"],
        buffer_size=min(SHARED["buffer_size"], whole_run),
        learning_starts=episode_steps * env.num_envs,
        train_freq=(TRAIN_EVERY, "step"),
        gradient_steps=round(UPDATES_PER_STEP * TRAIN_EVERY * env.num_envs),
        action_noise=noise,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={
            "n_sampled_goal": SHARED["n_sampled_goal"],
            "goal_selection_strategy": SHARED["goal_selection_strategy"],
        },
        policy_kwargs={"net_arch": list(SHARED["net_arch"]), **dict(settings.policy_extra)},
        tensorboard_log=str(tensorboard),
        seed=seed,
        device="cpu",
        verbose=0,
        **dict(settings.extra),
    )


def effective_settings(model) -> dict:
    """What the learner really runs with, beyond `settings.describe`: the buffer's size (all
    envs together), when learning starts, and the update schedule."""
    return {
        "buffer_size": int(model.replay_buffer.buffer_size * model.n_envs),
        "learning_starts": int(model.learning_starts),
        "train_freq_steps": int(model.train_freq.frequency),
        "gradient_steps": int(model.gradient_steps),
    }


@dataclass(frozen=True)
class CheckpointState:
    """What `checkpoint.json` says: the run's config, its steps and time, the folder."""

    config: dict
    timesteps: int
    train_seconds: float
    path: str


class Checkpoints:
    """Model and replay buffer saved into a folder of their own per checkpoint.

    A checkpoint is written under a temporary name and renamed once complete; then
    `checkpoint.json` is pointed at it (atomically) and older ones are removed. An
    interrupted save leaves the previous checkpoint in force.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.index = folder / "checkpoint.json"

    def save(self, model, config: dict, train_seconds: float) -> None:
        latest = self.latest()
        if latest is not None and latest.timesteps == model.num_timesteps:
            return  # already saved at this step
        root = self.folder / "checkpoints"
        name = f"{model.num_timesteps:012d}"
        partial = root / f".{name}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        model.save(partial / "model.zip")
        model.save_replay_buffer(partial / "replay_buffer.pkl")
        shutil.rmtree(root / name, ignore_errors=True)
        partial.rename(root / name)
        steps, seconds = int(model.num_timesteps), round(train_seconds, 2)
        state = CheckpointState(config, steps, seconds, f"checkpoints/{name}")
        atomic_write_json(self.index, asdict(state))
        for old in root.iterdir():
            if old.name != name:
                shutil.rmtree(old, ignore_errors=True)

    def latest(self) -> CheckpointState | None:
        """The checkpoint in force, or None (also for an index that is not one)."""
        try:
            return CheckpointState(**json.loads(self.index.read_text()))
        except (OSError, ValueError, TypeError):
            return None

    def load(self, name: str, env, state: CheckpointState, seed: int, total: int):
        """The learner and its replay buffer as `state` left them, reseeded with `seed`.

        Loading reseeds everything with the first run's seed; a resumed run takes its own
        so it does not replay the first one's layouts and noise.
        """
        path = self.folder / state.path
        model = algorithm_class(name).load(path / "model.zip", env=env, device="cpu")
        # the episode running at the checkpoint is cut there (its envs start a new one),
        # which SB3 warns about as if it might be unintended
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="The last trajectory")
            model.load_replay_buffer(path / "replay_buffer.pkl", truncate_last_traj=True)
        model.set_random_seed(seed)
        held = model.replay_buffer.buffer_size * model.n_envs
        if held < min(total, SHARED["buffer_size"]):
            warn(
                f"the replay buffer holds {held} transitions (sized for the first run's "
                "--timesteps); past that the oldest are replaced"
            )
        return model


def progress_callback(
    total: int,
    every: int,
    on_episode: Callable[[Episode], None],
    on_checkpoint: Callable[[object], None],
    label: str,
):
    """An SB3 callback: a progress bar with steps/s and recent success, each episode reported
    as it ends, and `on_checkpoint(model)` once `every` more steps are stored.

    SB3 stores a step's transition after calling the callback on it, so checkpoints are
    taken at the end of a rollout, when every step counted so far is in the buffer.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class _Callback(BaseCallback):
        def _on_training_start(self) -> None:
            self.recent: deque[bool] = deque(maxlen=RECENT)
            self.started, self.first = time.perf_counter(), self.num_timesteps
            self.next_save = (self.num_timesteps // every + 1) * every
            self.bar = _bar(label, total, self.num_timesteps)

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    success = bool(info.get("is_success", False))
                    self.recent.append(success)
                    r, n = info["episode"]["r"], info["episode"]["l"]
                    wall = time.perf_counter() - self.started
                    on_episode(Episode(self.num_timesteps, r, n, success, wall))
            if self.n_calls % 50 == 0:
                rate = (self.num_timesteps - self.first) / (time.perf_counter() - self.started)
                shown = f"{np.mean(self.recent):.0%}" if self.recent else "-"
                self.bar.update(0, completed=self.num_timesteps, rate=rate, success=shown)
            return True

        def _on_rollout_end(self) -> None:
            if self.num_timesteps >= self.next_save:
                on_checkpoint(self.model)
                self.next_save = (self.num_timesteps // every + 1) * every

        def _on_training_end(self) -> None:
            self.stop()

        def stop(self) -> None:
            """Take the bar down (also when training was interrupted)."""
            if hasattr(self, "bar"):
                self.bar.stop()

    return _Callback()


def _bar(label: str, total: int, done: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from assemblyrl.progress import console as progress_console

    bar = Progress(
        "{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        "{task.fields[rate]:.0f} steps/s",
        "success {task.fields[success]}",
        TimeRemainingColumn(),
        console=progress_console(),
        transient=True,
    )
    bar.start()
    bar.add_task(label, total=total, completed=done, rate=0.0, success="-")
    return bar


@dataclass(frozen=True)
class Evaluation:
    """The policy on held-out layouts, deterministic actions.

    Attributes:
        episodes: layouts evaluated.
        successes: episodes that ended with the structure complete.
        mean_reward: mean episode return.
        mean_length: mean episode length (steps).
        mean_blocks_placed: slots holding a block that passes the check at the episode's end.
        mean_blocks_moved: blocks that ended over 1 cm from where they started.
        video: the first episode as a GIF.
    """

    episodes: int
    successes: int
    mean_reward: float
    mean_length: float
    mean_blocks_placed: float
    mean_blocks_moved: float
    video: bytes

    @property
    def success_rate(self) -> float:
        return self.successes / self.episodes


#: a block that ends farther than this from where it started was moved (m)
MOVED = 0.01


def evaluate(model, robot: str, structure: str, episodes: int, label: str) -> Evaluation:
    """Run `episodes` episodes on the layouts of seeds `EVAL_SEED`, `EVAL_SEED + 1`, ..."""
    from rich.progress import Progress

    from assemblyrl.progress import console as progress_console
    from assemblyrl.sim.video import VideoRecorder

    env = gym.make(env_id(robot, structure))
    recorder, results = VideoRecorder(), []
    try:
        with Progress(console=progress_console(), transient=True) as bar:
            task = bar.add_task(label, total=episodes)
            for i in range(episodes):
                results.append(_episode(env, model, EVAL_SEED + i, recorder if i == 0 else None))
                bar.advance(task)
    finally:
        env.close()
    rewards, lengths, placed, moved, successes = zip(*results, strict=True)
    return Evaluation(
        episodes,
        sum(successes),
        float(np.mean(rewards)),
        float(np.mean(lengths)),
        float(np.mean(placed)),
        float(np.mean(moved)),
        recorder.gif(),
    )


def _episode(env, model, seed: int, recorder) -> tuple[float, int, int, int, bool]:
    """One deterministic episode: (return, length, blocks placed, blocks moved, success)."""
    from assemblyrl.sim.scorer import verify

    obs, info = env.reset(seed=seed)
    start = obs["achieved_goal"].reshape(-1, GOAL_FIELDS)[:, :3]
    if recorder is not None:
        recorder.attach(env.unwrapped.cell)
    total, steps, done = 0.0, 0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    if recorder is not None:
        recorder.detach()
    end = obs["achieved_goal"].reshape(-1, GOAL_FIELDS)[:, :3]
    moved = int(np.sum(np.linalg.norm(end - start, axis=1) > MOVED))
    u = env.unwrapped  # judged as the env rewards: its structure, layout and tolerances
    checks = verify(u.cell, u.structure, u.cell.layout, u.tolerances)
    return total, steps, sum(c.ok for c in checks), moved, bool(info["is_success"])


def projected_hours(steps_per_s: float, steps: float = 50e6) -> float:
    """Hours `steps` training steps take at `steps_per_s` (the paper trained 50M)."""
    return steps / steps_per_s / 3600 if steps_per_s > 0 else math.inf
