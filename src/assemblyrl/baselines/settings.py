"""The baselines' hyperparameters, written once, each with its source (no torch needed).

Every algorithm shares the HER paper's learner (Andrychowicz et al., "Hindsight Experience
Replay", NeurIPS 2017, appendix A): three hidden layers of 64 units, Adam at 1e-3, minibatches
of 128, Polyak averaging 0.95 (tau 0.05), discount 0.98, a 10^6 replay buffer, the `future`
strategy with 4 relabelled goals per transition, and 40 minibatches per 2 episodes of 50
steps: 0.4 updates per transition, which replays each transition as often as the paper's
single worker did. DDPG and TD3 explore with Gaussian action noise of 0.2 (OpenAI Baselines'
HER default, `noise_eps`); SAC and TQC by their entropy bonus, tuned automatically. TQC keeps
the RL Zoo's Panda settings for what is its own (2 critics of 25 quantiles, 2 dropped per
critic; `rl-baselines3-zoo/hyperparams/tqc.yml`, PandaPickAndPlace/PandaStack); the Zoo's
networks (3 x 512) and minibatches (2048) with one update per step run at 2 steps per second
on a 2-core CPU, 14 hours per 100k steps, so it shares the HER paper's sizes here.
"""

from __future__ import annotations

from dataclasses import dataclass

HER_PAPER = "Andrychowicz et al. 2017, Hindsight Experience Replay, appendix A"
ZOO_TQC = "rl-baselines3-zoo hyperparams/tqc.yml (Panda tasks)"
BASELINES_NOISE = "OpenAI Baselines her/experiment/config.py (noise_eps 0.2)"

#: updates per collected transition (40 minibatches per 2 episodes of 50 steps)
UPDATES_PER_STEP = 0.4
#: the policy acts this many steps between updates (then UPDATES_PER_STEP * this updates)
TRAIN_EVERY = 5

#: the learner every algorithm shares (Stable-Baselines3 keyword arguments)
SHARED = {
    "learning_rate": 1e-3,
    "batch_size": 128,
    "tau": 0.05,
    "gamma": 0.98,
    "buffer_size": 1_000_000,
    "net_arch": (64, 64, 64),
    "n_sampled_goal": 4,
    "goal_selection_strategy": "future",
}


@dataclass(frozen=True)
class AlgoSettings:
    """One algorithm: where its class lives and what it adds to `SHARED`.

    Attributes:
        module: the module that holds the class (stable_baselines3 or sb3_contrib).
        cls: the class name there.
        action_noise: standard deviation of Gaussian exploration noise, or None.
        extra: more keyword arguments for the class.
        policy_extra: more keyword arguments for the policy.
        source: where the values come from.
    """

    module: str
    cls: str
    action_noise: float | None = None
    extra: tuple[tuple[str, object], ...] = ()
    policy_extra: tuple[tuple[str, object], ...] = ()
    source: str = HER_PAPER


#: algorithm name (as `assemblyrl baseline --algo` takes it) -> its settings
ALGORITHMS: dict[str, AlgoSettings] = {
    "ddpg": AlgoSettings(
        "stable_baselines3", "DDPG", 0.2, source=f"{HER_PAPER}; noise: {BASELINES_NOISE}"
    ),
    "td3": AlgoSettings(
        "stable_baselines3", "TD3", 0.2, source=f"{HER_PAPER}; noise: {BASELINES_NOISE}"
    ),
    "sac": AlgoSettings("stable_baselines3", "SAC"),
    "tqc": AlgoSettings(
        "sb3_contrib",
        "TQC",
        extra=(("top_quantiles_to_drop_per_net", 2),),
        policy_extra=(("n_critics", 2), ("n_quantiles", 25)),
        source=f"{HER_PAPER}; critics: {ZOO_TQC}",
    ),
}


def describe(name: str) -> dict:
    """An algorithm's hyperparameters and their source, as the run's report records them."""
    settings = ALGORITHMS[name]
    return {
        **SHARED,
        "net_arch": list(SHARED["net_arch"]),
        "updates_per_step": UPDATES_PER_STEP,
        "train_every": TRAIN_EVERY,
        "action_noise": settings.action_noise,
        **dict(settings.extra),
        **dict(settings.policy_extra),
        "source": settings.source,
    }
