"""Tabular Q-learning over the discrete assembly state (the paper's "deterministic" agent).

Reward is minus the step cost in control timesteps. The update is the standard one,

    Q(s, a) <- Q(s, a) + alpha * (r + gamma * max_{a' feasible in s'} Q(s', a') - Q(s, a)),

with no bootstrap from a complete state s'. The behaviour policy is epsilon-greedy over the
feasible actions only; epsilon decays multiplicatively once per episode down to a floor.
Defaults follow the TSP Q-learning the paper cites (epsilon 1.0 -> 0.01, decay 0.999,
gamma 0.95, learning rate 0.8).

With gamma < 1 the learned greedy policy minimises the discounted cost, which weights early
steps more and can differ from the minimum total cost. It does in practice: on 8-block walls
the paper's gamma 0.95 converged to a plan 1-8 timesteps (mean 0.4 %) above the optimum in 117
of 120 seeds, gamma 1 to the optimum in all. gamma = 1 is sound here (every episode has exactly
one step per slot) and is the setting to use when the total time is what matters; 0.95 stays
the default to match the paper. `exact.solve(problem, gamma)` gives the plan a converged
learner with that gamma follows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from assemblyrl.planning.problem import Plan, PlanningError, SequencingProblem
from assemblyrl.planning.qtable import QTable

#: Episodes by default. Measured on 8-block walls (3 courses of 3, 2, 3) with scattered
#: interchangeable blocks and a geometric cost (120 seeds): the greedy plan's cost settles for
#: good by episode 19.9k at the latest (median about 18.5k; gamma 1: on the optimum, gamma 0.95:
#: on the discounted optimum), because the zero-initialised table first explores nearly every
#: reachable state-action pair. 25k leaves a margin. Larger problems need about twice as many
#: episodes as they have state-action pairs: 95k for a 10-block wall, 880k for 11 blocks.
DEFAULT_EPISODES = 25_000
#: Default early stop: unchanged greedy plan for this many episodes at the epsilon floor. Before
#: convergence the greedy plan changed at least every 100 episodes in the same measurements.
DEFAULT_PATIENCE = 500


@dataclass(frozen=True)
class TrainingLog:
    """Per-episode learning curve.

    Attributes:
        episode_cost: total cost of each behaviour (epsilon-greedy) episode.
        greedy_cost: cost of the greedy plan after each episode's updates.
        epsilon: epsilon used in each episode.
        stop_reason: "episodes" (budget spent), "patience" (greedy plan unchanged) or
            "target" (greedy plan reached `stop_at_cost`).
    """

    episode_cost: tuple[float, ...]
    greedy_cost: tuple[float, ...]
    epsilon: tuple[float, ...]
    stop_reason: str

    @property
    def episodes(self) -> int:
        """Number of episodes trained."""
        return len(self.episode_cost)

    def as_dict(self) -> dict[str, object]:
        """A JSON-ready form of the log."""
        return {
            "episode_cost": list(self.episode_cost),
            "greedy_cost": list(self.greedy_cost),
            "epsilon": list(self.epsilon),
            "stop_reason": self.stop_reason,
        }


@dataclass(frozen=True)
class QLearningResult:
    """The greedy plan after training, the learning curve and the learned table."""

    plan: Plan
    log: TrainingLog
    table: QTable


@dataclass(frozen=True)
class QLearningPlanner:
    """The `qlearning` planner.

    Attributes:
        episodes: maximum number of training episodes.
        alpha: learning rate in (0, 1].
        gamma: discount in (0, 1]; see the module docstring.
        epsilon_start: exploration rate of the first episode.
        epsilon_min: floor of the exploration rate.
        epsilon_decay: multiplicative decay per episode.
        patience: stop once the greedy plan has not changed for this many episodes at the
            epsilon floor (None: off).
        stop_at_cost: stop once the greedy plan costs at most this (e.g. the known optimum, to
            measure convergence; None: off).
    """

    episodes: int = DEFAULT_EPISODES
    alpha: float = 0.8
    gamma: float = 0.95
    epsilon_start: float = 1.0
    epsilon_min: float = 0.01
    epsilon_decay: float = 0.999
    patience: int | None = DEFAULT_PATIENCE
    stop_at_cost: float | None = None

    def __post_init__(self) -> None:
        checks = {
            "episodes": self.episodes >= 1,
            "alpha": 0.0 < self.alpha <= 1.0,
            "gamma": 0.0 < self.gamma <= 1.0,
            "epsilon_start": 0.0 <= self.epsilon_start <= 1.0,
            "epsilon_min": 0.0 <= self.epsilon_min <= self.epsilon_start,
            "epsilon_decay": 0.0 < self.epsilon_decay <= 1.0,
            "patience": self.patience is None or self.patience >= 1,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise PlanningError(
                f"invalid Q-learning settings: {', '.join(f'{n}={getattr(self, n)}' for n in bad)}"
                " (episodes, patience >= 1; alpha, gamma in (0, 1]; "
                "0 <= epsilon_min <= epsilon_start <= 1; decay in (0, 1])"
            )

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """Train from scratch and return the greedy plan; see `train`."""
        return self.train(problem, rng).plan

    def train(
        self,
        problem: SequencingProblem,
        rng: np.random.Generator | int = 0,
        table: QTable | None = None,
        on_episode: Callable[[int], None] | None = None,
    ) -> QLearningResult:
        """Run Q-learning episodes and extract the greedy plan.

        Args:
            problem: the sequencing problem.
            rng: a Generator, or a seed; the same seed gives the same result.
            table: a table to continue training (updated in place); None starts from zeros.
            on_episode: called with the episode number after each episode (progress bars).

        Returns:
            The greedy plan, the learning curve and the table.
        """
        gen = np.random.default_rng(rng)
        table = QTable() if table is None else table
        costs: list[float] = []
        greedy: list[float] = []
        epsilons: list[float] = []
        previous, unchanged, reason = None, 0, "episodes"
        for episode in range(self.episodes):
            epsilon = max(self.epsilon_min, self.epsilon_start * self.epsilon_decay**episode)
            costs.append(self._episode(problem, table, epsilon, gen))
            epsilons.append(epsilon)
            plan = table.greedy_plan(problem)
            greedy.append(plan.cost)
            # Count only at the epsilon floor: early on, an untried greedy path can sit
            # unchanged for many random episodes without being any good.
            at_floor = epsilon <= self.epsilon_min
            unchanged = unchanged + 1 if at_floor and plan.steps == previous else 0
            previous = plan.steps
            reason = self._stop_reason(plan, unchanged)
            if on_episode is not None:
                on_episode(episode)
            if reason != "episodes":
                break
        log = TrainingLog(tuple(costs), tuple(greedy), tuple(epsilons), reason)
        return QLearningResult(table.greedy_plan(problem), log, table)

    def _stop_reason(self, plan: Plan, unchanged: int) -> str:
        if self.stop_at_cost is not None and plan.cost <= self.stop_at_cost + 1e-9:
            return "target"
        if self.patience is not None and unchanged >= self.patience:
            return "patience"
        return "episodes"

    def _episode(
        self,
        problem: SequencingProblem,
        table: QTable,
        epsilon: float,
        gen: np.random.Generator,
    ) -> float:
        """One epsilon-greedy episode with updates; returns its total cost."""
        state, total = problem.initial_state(), 0.0
        feasible = problem.feasible_actions(state)
        while feasible:
            row = table.row(state, feasible)
            if gen.random() < epsilon:
                action = feasible[int(gen.integers(len(feasible)))]
            else:
                action = max(row, key=row.__getitem__)
            cost = problem.action_cost(state, action)
            nxt = problem.next_state(state, action)
            feasible = problem.feasible_actions(nxt)
            target = -cost
            if feasible:  # a complete state has no feasible action and no future return
                target += self.gamma * table.best(nxt, feasible)[1]
            row[action] += self.alpha * (target - row[action])
            state, total = nxt, total + cost
        return total
