"""The planner interface and the registry of planners by name."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from assemblyrl.planning.exact import ExactPlanner
from assemblyrl.planning.heuristics import FixedPlanner, GreedyPlanner, RandomPlanner
from assemblyrl.planning.problem import Plan, PlanningError, SequencingProblem
from assemblyrl.planning.qlearning import QLearningPlanner


class Planner(Protocol):
    """Anything that turns a sequencing problem into a complete plan."""

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """Return a complete plan; the same problem and seed give the same plan."""
        ...


PlannerFactory = Callable[..., Planner]

#: Planner name -> factory taking that planner's settings as keyword arguments.
PLANNERS: dict[str, PlannerFactory] = {
    "optimal": ExactPlanner,
    "qlearning": QLearningPlanner,
    "greedy": GreedyPlanner,
    "random": RandomPlanner,
    "fixed": FixedPlanner,
}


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
