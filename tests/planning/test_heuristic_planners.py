"""Greedy, random and fixed planners; no planner beats the optimum; determinism."""

from __future__ import annotations

import numpy as np
import pytest
from planning_cases import hand_problem, random_problem

from assemblyrl.planning import (
    PLANNERS,
    FixedPlanner,
    GreedyPlanner,
    PlanningError,
    RandomPlanner,
    make_planner,
    optimal_cost,
    plan_cost,
)

FAST_SETTINGS = {"qlearning": {"episodes": 300}}


def test_greedy_takes_the_cheapest_first_step_and_is_suboptimal():
    plan = GreedyPlanner().plan(hand_problem())
    assert plan.steps == (("A", "s0"), ("B", "s1"), ("C", "s2"))
    assert plan.cost == 21


def test_fixed_fills_slots_in_order_with_blocks_in_order():
    plan = FixedPlanner().plan(hand_problem())
    assert plan.steps == (("A", "s0"), ("B", "s1"), ("C", "s2"))
    plan = FixedPlanner(order=("s1", "s0", "s2")).plan(hand_problem())
    assert plan.steps == (("A", "s1"), ("B", "s0"), ("C", "s2"))


def test_fixed_rejects_an_order_against_precedence():
    with pytest.raises(PlanningError, match="fills slot 's2' before its predecessors"):
        FixedPlanner(order=("s2", "s0", "s1")).plan(hand_problem())
    with pytest.raises(PlanningError, match="must list every slot once"):
        FixedPlanner(order=("s0", "s1")).plan(hand_problem())


def test_random_plans_depend_only_on_the_seed():
    problem = random_problem(np.random.default_rng(7), n_slots=5, n_blocks=6)
    plans = [RandomPlanner().plan(problem, seed).steps for seed in range(10)]
    assert plans == [
        RandomPlanner().plan(problem, np.random.default_rng(s)).steps for s in range(10)
    ]
    assert len(set(plans)) > 1


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_no_planner_beats_the_optimum(name, seed):
    problem = random_problem(np.random.default_rng(seed), n_slots=5, n_blocks=6)
    plan = make_planner(name, **FAST_SETTINGS.get(name, {})).plan(problem, seed)
    assert len(plan.steps) == len(problem.slots)
    assert plan_cost(problem, plan.steps) == pytest.approx(plan.cost)
    assert plan.cost >= optimal_cost(problem) - 1e-9


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planners_are_deterministic_under_a_seed(name):
    settings = FAST_SETTINGS.get(name, {})
    first = make_planner(name, **settings).plan(random_problem(np.random.default_rng(1)), 42)
    again = make_planner(name, **settings).plan(random_problem(np.random.default_rng(1)), 42)
    assert first == again


def test_make_planner_rejects_unknown_names_and_settings():
    with pytest.raises(PlanningError, match="unknown planner 'nope'; choose one of: optimal"):
        make_planner("nope")
    with pytest.raises(PlanningError, match="invalid settings for planner 'greedy'"):
        make_planner("greedy", depth=3)
