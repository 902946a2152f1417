"""The Stable-Baselines3 side of policy training: the actor-critic and the training callback.

Imports torch and SB3 at module level: `experiments/policy.py` imports it once the `baselines`
extra is known to be installed.
"""

from __future__ import annotations

from pathlib import Path

import torch
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.callbacks import BaseCallback
from torch import nn

from assemblyrl.outputs import atomic_write_json
from assemblyrl.planning import policy as policy_io
from assemblyrl.planning.pair_features import N_FEATURES
from assemblyrl.planning.policy_net import NetConfig, PairScorer
from assemblyrl.progress import console as progress_console


class _PairLatent(nn.Module):
    """SB3's "mlp extractor" slot: the pair scorer, whose actor latent is the logits."""

    def __init__(self, max_pairs: int, config: NetConfig) -> None:
        super().__init__()
        self.scorer = PairScorer(config)
        self.max_pairs = max_pairs
        self.latent_dim_pi = max_pairs
        self.latent_dim_vf = 1

    def _tokens(self, features: torch.Tensor) -> torch.Tensor:
        return features.reshape(features.shape[0], self.max_pairs, N_FEATURES)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.scorer(self._tokens(features))

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.scorer(self._tokens(features))[0]

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.scorer(self._tokens(features))[1]


class PairActorCritic(MaskableActorCriticPolicy):
    """MaskablePPO's policy with per-pair logits from the shared scorer (no output layer)."""

    def __init__(self, *args, net: NetConfig | None = None, **kwargs) -> None:
        self.net = net or NetConfig()
        kwargs["ortho_init"] = False
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = _PairLatent(self.action_space.n, self.net)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        # the scorer's logits are the action logits and its value the value: no extra layers
        self.action_net = nn.Identity()
        self.value_net = nn.Identity()
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    @property
    def scorer(self) -> PairScorer:
        """The network the planner runs."""
        return self.mlp_extractor.scorer


class TrainingCallback(BaseCallback):
    """Progress bar, learning curve, and a checkpoint every `every` steps.

    Args:
        out: the run folder.
        curve: (timesteps, percent below greedy) per finished episode; appended to.
        every: steps between checkpoints.
        total: the run's target steps (for the bar).
    """

    def __init__(self, out: Path, curve: list, every: int, total: int) -> None:
        super().__init__()
        self.out, self.curve, self.every, self.total = out, curve, every, total
        self._last_save = 0
        self._bar: Progress | None = None

    def _on_training_start(self) -> None:
        self._last_save = self.num_timesteps
        self._bar = Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=progress_console(),
            transient=True,
        )
        self._bar.start()
        self._task = self._bar.add_task("policy", total=self.total, completed=self.num_timesteps)

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            if "greedy_cost" in info:
                gain = 100 * (info["greedy_cost"] - info["cost"]) / info["greedy_cost"]
                self.curve.append([self.num_timesteps, round(gain, 4)])
        if self._bar is not None:
            recent = [g for _, g in self.curve[-200:]]
            label = f"policy ({sum(recent) / len(recent):+.2f}% vs greedy)" if recent else "policy"
            self._bar.update(self._task, completed=self.num_timesteps, description=label)
        if self.num_timesteps - self._last_save >= self.every:
            self.save(self.model)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def save(self, model) -> None:
        """Checkpoint, policy file, curve JSON and plot, each written atomically."""
        self._last_save = model.num_timesteps
        partial = self.out / "checkpoint.partial.zip"
        model.save(partial)
        partial.replace(self.out / "checkpoint.zip")
        policy_io.save_policy(model.policy.scorer, self.out / "policy.pt")
        atomic_write_json(self.out / "curve.json", {"episodes": self.curve})
        plot_curve(self.curve, self.out / "learning_curve.png")


def plot_curve(curve: list, path: Path, window: int = 200) -> None:
    """Percent below the greedy plan per episode (and its running mean) against steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6, 3.5))
    if curve:
        steps, gains = np.asarray(curve, dtype=float).T
        ax.plot(steps, gains, ".", markersize=1, alpha=0.3, color="tab:gray")
        if len(gains) >= window:
            mean = np.convolve(gains, np.ones(window) / window, mode="valid")
            ax.plot(steps[window - 1 :], mean, color="tab:blue", label=f"mean of {window}")
            ax.legend(fontsize=8)
        low = max(-20, float(np.percentile(gains, 1)))
        high = float(np.percentile(gains, 99.5))
        ax.set_ylim(low, high)
        off = int(np.sum((gains < low) | (gains > high)))
        if off:  # the scale is for the bulk: say what it leaves out
            ax.text(0.01, 0.02, f"{off} of {len(gains)} episodes off the scale", fontsize=7,
                    transform=ax.transAxes)  # fmt: skip
    ax.axhline(0, color="black", linewidth=0.5)
    ax.set(xlabel="training steps", ylabel="% below greedy's cost", title="policy training")
    fig.tight_layout()
    partial = path.with_name(path.stem + ".partial.png")
    fig.savefig(partial, dpi=90)
    plt.close(fig)
    partial.replace(path)
