"""The exact planner: hand-known optimum, brute force agreement, discounting, the state cap."""

from __future__ import annotations

import numpy as np
import pytest
from planning_cases import brute_force_optimum, discount_problem, hand_problem, random_problem

from assemblyrl.planning import (
    ExactPlanner,
    PlanningError,
    optimal_cost,
    optimal_plan,
    plan_cost,
    solve,
)


def test_hand_problem_optimum_is_known():
    plan = optimal_plan(hand_problem())
    assert plan.steps == (("B", "s1"), ("A", "s0"), ("C", "s2"))
    assert plan.cost == 6
    assert optimal_cost(hand_problem()) == 6


@pytest.mark.parametrize("seed", range(8))
def test_exact_matches_brute_force(seed):
    problem = random_problem(np.random.default_rng(100 + seed), n_slots=4, n_blocks=5)
    solution = solve(problem)
    assert solution.value == pytest.approx(brute_force_optimum(problem))
    assert plan_cost(problem, solution.plan.steps) == pytest.approx(solution.plan.cost)
    assert solution.plan.cost == pytest.approx(solution.value)


def test_discount_changes_the_plan():
    problem = discount_problem()
    assert solve(problem).plan.steps == (("B", "s1"), ("A", "s0"))
    assert solve(problem).plan.cost == pytest.approx(10.8)
    discounted = solve(problem, gamma=0.5)
    assert discounted.plan.steps == (("A", "s0"), ("B", "s1"))
    assert discounted.plan.cost == pytest.approx(11)
    assert discounted.value == pytest.approx(1 + 0.5 * 10)


def test_state_cap_raises_a_clear_error():
    problem = random_problem(np.random.default_rng(3), n_slots=5, n_blocks=5)
    states = solve(problem).states
    with pytest.raises(PlanningError, match=f"more than {states - 1} states.*raise max_states"):
        ExactPlanner(max_states=states - 1).plan(problem)
    assert ExactPlanner(max_states=states).plan(problem).cost == optimal_cost(problem)


def test_invalid_gamma_is_rejected():
    with pytest.raises(PlanningError, match="gamma"):
        solve(hand_problem(), gamma=0.0)
