"""Optimal sequencing by dynamic programming: the reference every learner is measured against.

The cost-to-go of a state, V(s) = min over feasible a of cost(s, a) + gamma * V(next(s, a)),
with V = 0 at complete states, is memoised over the states reachable from the start.

Complexity: time O(|S| * A_s) and memory O(|S|), where |S| is the number of reachable
(filled, used, location) states and A_s <= (open slots) * (unused blocks) the feasible actions
per state. With n slots and n interchangeable blocks whose pick positions differ,
|S| = sum over k of F_k * C(n, k) * L_k, where F_k is the number of precedence-closed sets of k
filled slots and L_k <= k the possible arm locations: exponential in n. Measured on running-bond
walls (benchmarks/planner_speed.py): 1.4e3 states for 8 blocks (0.01 s), 5.7e3 for 10,
3.2e5 for the 14-block 4x4 wall (about 5 s) and 1.0e6 for the 14-block 3x5 wall; each state
costs about 20 microseconds and 260 bytes. `max_states` caps the search with a clear error
instead of a hang. The cost is queried once per distinct (location, block, slot) triple met, at
most (n + 1) * n * n times (1596 for the 4x4 wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assemblyrl.planning.problem import (
    Plan,
    PlanningError,
    SequencingProblem,
    State,
    plan_from_actions,
)

#: Default cap on memoised states: about 0.5 GB of memory and under a minute in CPython
#: (measured about 260 bytes and 20 microseconds per state).
DEFAULT_MAX_STATES = 2_000_000


@dataclass(frozen=True)
class ExactSolution:
    """The optimal plan and how much of the state space was searched.

    Attributes:
        plan: a minimum-cost plan (undiscounted cost in `plan.cost`).
        value: the optimal (discounted, if gamma < 1) cost-to-go of the initial state.
        states: number of reachable states evaluated.
    """

    plan: Plan
    value: float
    states: int


def solve(
    problem: SequencingProblem, gamma: float = 1.0, max_states: int = DEFAULT_MAX_STATES
) -> ExactSolution:
    """Find a plan minimising the (discounted) sum of step costs.

    Ties are broken towards the lowest action index, so the result is deterministic.

    Args:
        problem: the sequencing problem.
        gamma: discount in (0, 1]; 1 gives the true minimum total cost. A gamma below 1 gives
            the plan that a converged Q-learner with that discount follows.
        max_states: raise instead of evaluating more states than this.

    Returns:
        The plan, its optimal value and the number of states evaluated.

    Raises:
        PlanningError: when more than `max_states` states are reachable, or gamma is invalid.
    """
    if not 0.0 < gamma <= 1.0:
        raise PlanningError(f"gamma must be in (0, 1], got {gamma}")
    best: dict[State, tuple[float, int]] = {}
    value = _search(problem, problem.initial_state(), gamma, max_states, best)
    actions, state = [], problem.initial_state()
    while not problem.is_terminal(state):
        action = best[state][1]
        actions.append(action)
        state = problem.next_state(state, action)
    return ExactSolution(plan_from_actions(problem, actions), value, len(best))


def _search(
    problem: SequencingProblem,
    state: State,
    gamma: float,
    max_states: int,
    best: dict[State, tuple[float, int]],
) -> float:
    hit = best.get(state)
    if hit is not None:
        return hit[0]
    if problem.is_terminal(state):
        best[state] = (0.0, -1)
        return 0.0
    value, choice = math.inf, -1
    for action in problem.feasible_actions(state):
        nxt = problem.next_state(state, action)
        total = problem.action_cost(state, action) + gamma * _search(
            problem, nxt, gamma, max_states, best
        )
        if total < value:
            value, choice = total, action
    best[state] = (value, choice)
    if len(best) > max_states:
        raise PlanningError(
            f"the exact planner reached more than {max_states} states on a problem with "
            f"{len(problem.slots)} slots and {len(problem.blocks)} blocks; use the 'qlearning' "
            "or 'greedy' planner, or raise max_states"
        )
    return value


def optimal_plan(problem: SequencingProblem, max_states: int = DEFAULT_MAX_STATES) -> Plan:
    """A minimum-total-cost plan; see `solve`."""
    return solve(problem, max_states=max_states).plan


def optimal_cost(problem: SequencingProblem, max_states: int = DEFAULT_MAX_STATES) -> float:
    """The minimum total cost of a complete plan, in control timesteps; see `solve`."""
    return solve(problem, max_states=max_states).value


@dataclass(frozen=True)
class ExactPlanner:
    """The `optimal` planner: exact dynamic programming over the reachable states.

    Attributes:
        max_states: cap on evaluated states (PlanningError past it).
    """

    max_states: int = DEFAULT_MAX_STATES

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """The minimum-cost plan; `rng` is unused (the result is deterministic)."""
        return optimal_plan(problem, self.max_states)
