"""The planner interface and the registry of planners by name."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np

from assemblyrl.errors import ConfigError
from assemblyrl.planning.certified import CertifiedPlanner
from assemblyrl.planning.exact import ExactPlanner
from assemblyrl.planning.heuristics import FixedPlanner, GreedyPlanner, RandomPlanner
from assemblyrl.planning.policy import PolicyPlanner, load_policy
from assemblyrl.planning.problem import Plan, PlanningError, SequencingProblem
from assemblyrl.planning.qlearning import QLearningPlanner
from assemblyrl.validation import require_number


class Planner(Protocol):
    """Anything that turns a sequencing problem into a complete plan."""

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """Return a complete plan; the same problem and seed give the same plan."""
        ...


PlannerFactory = Callable[..., Planner]

#: Planner name -> factory taking that planner's settings as keyword arguments.
PLANNERS: dict[str, PlannerFactory] = {
    "optimal": ExactPlanner,
    "certified": CertifiedPlanner,
    "qlearning": QLearningPlanner,
    "policy": PolicyPlanner,
    "greedy": GreedyPlanner,
    "random": RandomPlanner,
    "fixed": FixedPlanner,
}


#: the planners a time limit (`--time-limit`) applies to
TIMED = frozenset({"certified"})
#: the planners a policy file (`--policy`) applies to
WITH_POLICY = frozenset({"policy"})


def planner_settings(
    name: str, time_limit: float | None, policy: Path | None = None
) -> dict[str, object]:
    """The settings the command line gives planner `name`: a time limit and a policy file
    only where they apply. A policy file is loaded here, so a bad one is refused before any
    work.

    Raises:
        ConfigError: a time limit or a policy file for a planner that takes none, or a time
            limit that is not a positive number.
        PlanningError: a policy file that is missing or not a policy.
        MissingDependencyError: the policy planner without torch (the `baselines` extra).
    """
    settings: dict[str, object] = {}
    if policy is not None and name not in WITH_POLICY:
        raise ConfigError(
            f"--policy applies to the {', '.join(sorted(WITH_POLICY))} planner only, not {name!r}"
        )
    if name in WITH_POLICY:
        load_policy(policy)
        if policy is not None:
            settings["policy"] = Path(policy)
    if time_limit is None:
        return settings
    if name not in TIMED:
        raise ConfigError(
            f"--time-limit applies to the {', '.join(sorted(TIMED))} planner only, not {name!r}"
        )
    return {**settings, "time_limit": require_number("--time-limit", time_limit, 0.1, 86_400.0)}


def make_planner(name: str, **settings: object) -> Planner:
    """Build a registered planner.

    Args:
        name: a key of `PLANNERS`.
        **settings: keyword settings of that planner (e.g. episodes=2000 for qlearning).

    Raises:
        PlanningError: unknown name or setting.
    """
    factory = PLANNERS.get(name)
    if factory is None:
        raise PlanningError(f"unknown planner {name!r}; choose one of: {', '.join(PLANNERS)}")
    try:
        return factory(**settings)
    except TypeError as exc:
        raise PlanningError(f"invalid settings for planner {name!r}: {exc}") from None
