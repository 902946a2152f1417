"""`assemblyrl train --planner policy`: the neural sequencing policy, trained across structures.

sb3-contrib's MaskablePPO trains the pair scorer (`planning/policy_net.py`) on `PairEnv`
episodes: every episode a random built-in structure of at most `MAX_TRAIN_BLOCKS` blocks
(`TRAIN_STRUCTURES`) with its blocks scattered anew over the cell's pick area, on the
geometric cost from the Panda's home position. The policy file it exports plans structures of
any size (`--planner policy --policy FILE`).

Writes into --out: `checkpoint.zip` (the SB3 model, what `--resume` goes on from),
`policy.pt` (the scorer alone, what the planner loads), `curve.json` and `learning_curve.png`
(each episode's percent below the greedy plan's cost, against the training steps) and
`training.json` (the report). Needs the `baselines` extra.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from assemblyrl.errors import ConfigError
from assemblyrl.outputs import RunDirectory, atomic_write_json
from assemblyrl.planning import policy as policy_io
from assemblyrl.planning.pair_features import MAX_PAIRS
from assemblyrl.planning.problem import SequencingProblem
from assemblyrl.planning.synthetic import scene_problem
from assemblyrl.validation import require_int, require_seed

#: the largest training structure, in blocks
MAX_TRAIN_BLOCKS = 12
#: the built-ins training draws from: towers, walls and pyramids of 3 to 12 blocks (not
#: wall:1x8 or 1x12, whose many open slots would only widen the observation)
TRAIN_STRUCTURES = (
    *(f"tower:{n}" for n in range(2, 7)),
    *("wall:2x3", "wall:2x4", "wall:2x5", "wall:2x6", "wall:3x3", "wall:3x4", "wall:4x3"),
    "wall:1x5",
    *(f"pyramid:{n}" for n in range(2, 5)),
)
#: files a training run writes (what --overwrite removes, and nothing else)
POLICY_FILES = ("training.json", "checkpoint.zip", "policy.pt", "curve.json", "learning_curve.png")
MAX_TIMESTEPS = 100_000_000
#: PPO settings: short episodes (3-12 steps), gamma 1 as the return is the plan's cost
PPO_SETTINGS = {
    "n_steps": 512,
    "batch_size": 128,
    "n_epochs": 4,
    "learning_rate": 5e-4,
    "gamma": 1.0,
    "gae_lambda": 0.95,
    "ent_coef": 0.01,
    "clip_range": 0.2,
}


def random_problem(rng: np.random.Generator) -> SequencingProblem:
    """A training problem: a random `TRAIN_STRUCTURES` entry and a random layout."""
    name = TRAIN_STRUCTURES[int(rng.integers(len(TRAIN_STRUCTURES)))]
    return scene_problem(name, rng)


@dataclass(frozen=True)
class PolicyTrainRequest:
    """The options of `assemblyrl train --planner policy`, checked when made.

    Attributes:
        timesteps: training steps in all (a resumed run goes on up to this many).
        out: the output folder (None: a new runs/<timestamp>/).
        seed: seed of the learner and the layouts.
        resume: go on from the checkpoint in `out`.
        overwrite: reuse a non-empty `out`.
        checkpoint_every: steps between checkpoints.
    """

    timesteps: int = 300_000
    out: Path | None = None
    seed: int = 0
    resume: bool = False
    overwrite: bool = False
    checkpoint_every: int = 10_000

    def __post_init__(self) -> None:
        require_int("--timesteps", self.timesteps, 1, MAX_TIMESTEPS)
        require_seed("--seed", self.seed)
        require_int("--checkpoint-every", self.checkpoint_every, 1, MAX_TIMESTEPS)
        if self.resume and self.out is None:
            raise ConfigError("--resume needs --out, the folder of the run to go on with")
        if self.resume and self.overwrite:
            raise ConfigError("--resume goes on with the run in --out; --overwrite starts anew")
        if self.resume and not (self.out / "checkpoint.zip").is_file():
            raise ConfigError(f"--out {self.out}: no checkpoint.zip to resume")
        policy_io.require_torch()
        _ = self.folder

    @cached_property
    def folder(self) -> RunDirectory:
        """The output folder, refused now if it cannot be written or holds files."""
        if self.resume:
            return RunDirectory(self.out, (), overwrite=True)
        return RunDirectory(self.out, POLICY_FILES, self.overwrite)


def train_policy(request: PolicyTrainRequest) -> dict:
    """Train (or go on training) the policy; writes checkpoints, curve, policy file, report."""
    import sb3_contrib  # noqa: F401  (without it: refused before anything is written)
    import torch

    torch.set_num_threads(1)  # small batches: more threads only add synchronisation
    folder = request.folder
    out = folder.start()
    try:
        return _train_in(request, out)
    finally:
        folder.release()  # ended, interrupted too: a --resume may have the folder now


def _train_in(request: PolicyTrainRequest, out: Path) -> dict:
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.logger import Logger

    from assemblyrl.envs.pairs import PairEnv
    from assemblyrl.experiments.policy_sb3 import PairActorCritic, TrainingCallback

    env = PairEnv(random_problem, MAX_PAIRS)
    curve: list[list[float]] = []
    if request.resume:
        try:
            model = MaskablePPO.load(out / "checkpoint.zip", env=env, device="cpu")
            curve = json.loads((out / "curve.json").read_text())["episodes"]
        except (OSError, ValueError, KeyError, RuntimeError) as exc:
            raise ConfigError(
                f"--out {request.out}: cannot resume from it ({type(exc).__name__}: {exc})"
            ) from None
        # learn() resets the vector env with the seed it was given: the checkpoint's, which
        # would replay the first run's layouts; go on with a stream of its own
        model.env.seed(request.seed + model.num_timesteps)
    else:
        model = MaskablePPO(
            PairActorCritic, env, seed=request.seed, device="cpu", verbose=0, **PPO_SETTINGS
        )
        env.reset(seed=request.seed)
    # its progress goes to `out` (`TrainingCallback`); SB3's own logger would make an empty
    # folder in the temporary directory for each run
    model.set_logger(Logger(None, []))
    done_before = model.num_timesteps
    callback = TrainingCallback(out, curve, request.checkpoint_every, request.timesteps)
    start = time.perf_counter()
    remaining = max(0, request.timesteps - done_before)
    if remaining:
        model.learn(remaining, callback=callback, reset_num_timesteps=False)
    seconds = time.perf_counter() - start
    callback.save(model)
    recent = [gain for _, gain in curve[-200:]]
    report = {
        "planner": "policy",
        "timesteps": model.num_timesteps,
        "resumed_from": done_before if request.resume else None,
        "seconds": round(seconds, 1),
        "episodes": len(curve),
        "recent_percent_below_greedy": round(float(np.mean(recent)), 4) if recent else None,
        "train_structures": list(TRAIN_STRUCTURES),
        "ppo": PPO_SETTINGS,
        "out": str(out),
        "policy_file": str(out / "policy.pt"),
    }
    atomic_write_json(out / "training.json", report)
    return report
