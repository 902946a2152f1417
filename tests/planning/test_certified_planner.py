"""The certified planner against the exact DP: same optimum, a bound that never lies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planning_cases import TableCost, hand_problem, random_problem

from assemblyrl.errors import ConfigError
from assemblyrl.planning import (
    HOME,
    CertifiedPlanner,
    PlanningError,
    SequencingProblem,
    certify,
    make_planner,
    plan_cost,
    solve,
)
from assemblyrl.planning.registry import planner_settings
from assemblyrl.planning.synthetic import scene_problem


def check(problem: SequencingProblem, certificate, optimum: float | None = None) -> None:
    """The plan is complete and legal, costed as the problem costs it, above its bound."""
    plan = certificate.plan
    assert plan.cost == pytest.approx(plan_cost(problem, plan.steps))
    assert plan.lower_bound == certificate.lower_bound <= plan.cost + 1e-9
    assert 0.0 <= certificate.gap <= 1.0
    if optimum is not None:
        assert certificate.lower_bound <= optimum + 1e-6  # a bound above the optimum would lie
        if certificate.proven_optimal:
            assert plan.cost == pytest.approx(optimum)


def test_the_hand_problem_is_proven_optimal():
    problem = hand_problem()
    certificate = certify(problem, time_limit=10)
    check(problem, certificate, 6.0)
    assert certificate.proven_optimal and certificate.plan.cost == 6.0
    assert certificate.plan.steps == (("B", "s1"), ("A", "s0"), ("C", "s2"))


@pytest.mark.parametrize("seed", range(40))
def test_random_problems_match_the_exact_planner(seed):
    rng = np.random.default_rng(seed)
    problem = random_problem(rng, n_slots=int(rng.integers(2, 7)), n_blocks=int(rng.integers(6, 8)))
    optimum = solve(problem).plan.cost
    certificate = certify(problem, time_limit=20, rng=seed)
    check(problem, certificate, optimum)
    assert certificate.proven_optimal, (certificate.plan.cost, certificate.lower_bound, optimum)


def test_costs_off_the_grid_are_proven_too():
    """Costs measured to a thousandth of a timestep (no whole-step rounding of the bound)."""
    rng = np.random.default_rng(3)
    base = random_problem(rng, 6, 6)
    table = {key: value + float(rng.uniform(0, 1)) for key, value in base.cost.table.items()}
    problem = SequencingProblem.build(
        base.slots, base.predecessors, base.blocks, base.compatible, TableCost(table, 0.0)
    )
    certificate = certify(problem, time_limit=20)
    check(problem, certificate, solve(problem).plan.cost)
    assert certificate.proven_optimal


@pytest.mark.parametrize("name", ["tower", "wall", "wall:4x3", "tower:5"])
def test_builtin_structures_match_the_exact_planner(name):
    problem = scene_problem(name, 1)
    certificate = certify(problem, time_limit=30)
    check(problem, certificate, solve(problem).plan.cost)
    assert certificate.proven_optimal


def test_a_wall_the_exact_planner_cannot_solve_is_proven_optimal():
    """wall:3x5 (14 blocks) passes the exact planner's state cap; the proof takes seconds."""
    problem = scene_problem("wall:3x5", 0)
    with pytest.raises(PlanningError, match="more than 100000 states"):
        solve(problem, max_states=100_000)
    certificate = certify(problem, time_limit=60)
    check(problem, certificate)
    assert certificate.proven_optimal


def test_out_of_time_it_returns_its_best_plan_and_a_true_bound():
    problem = scene_problem("wall:4x6", 0)  # 22 blocks: not proven in a second
    certificate = certify(problem, time_limit=1.0)
    check(problem, certificate)
    assert not certificate.proven_optimal and certificate.gap < 0.01
    assert certificate.seconds < 10  # the budget is kept to within one solver call


def test_every_block_of_a_structure_with_spare_blocks_is_a_choice():
    """More blocks than slots: the assignment leaves the costly ones out."""
    table = {(loc, "far", s): 50.0 for loc in (HOME, "s0", "s1") for s in ("s0", "s1")}
    problem = SequencingProblem.build(
        ["s0", "s1"], {"s1": ["s0"]}, ["near", "far", "mid"], None, TableCost(table, 5.0)
    )
    certificate = certify(problem, time_limit=10)
    check(problem, certificate, solve(problem).plan.cost)
    assert {b for b, _ in certificate.plan.steps} == {"near", "mid"}
    assert certificate.plan.cost == 10.0 and certificate.proven_optimal


def test_the_planner_is_registered_with_its_time_limit():
    planner = make_planner("certified", time_limit=5)
    assert isinstance(planner, CertifiedPlanner) and planner.time_limit == 5
    plan = planner.plan(hand_problem())
    assert plan.cost == 6.0 and plan.lower_bound == 6.0
    assert make_planner("optimal").plan(hand_problem()).lower_bound is None


def test_a_plan_one_grid_step_above_the_optimum_is_not_called_optimal():
    """Greedy's plan costs 3.001 and no single move improves it; the optimum is 3.0 (a review
    found this proven optimal when the tolerance was a whole step of the 0.001 grid)."""
    table = {(HOME, "s0"): 1.0, (HOME, "s2"): 1.0, ("s0", "s1"): 1.0, ("s1", "s2"): 1.001}
    table |= {("s2", "s1"): 1.0, ("s1", "s0"): 1.0}
    problem = SequencingProblem.build(
        ["s0", "s1", "s2"], {}, ["b0", "b1", "b2"], None, lambda at, b, s: table.get((at, s), 10.0)
    )
    certificate = certify(problem, time_limit=10)
    check(problem, certificate, solve(problem).plan.cost)
    assert certificate.proven_optimal and certificate.plan.cost == 3.0


@pytest.mark.parametrize("limit", [0, -1, math.inf, math.nan, True])
def test_a_bad_time_limit_is_refused(limit):
    with pytest.raises(PlanningError, match="time_limit"):
        CertifiedPlanner(time_limit=limit)


def test_a_time_limit_for_another_planner_is_refused():
    assert planner_settings("certified", 3.0) == {"time_limit": 3.0}
    assert planner_settings("greedy", None) == {}
    with pytest.raises(ConfigError, match="--time-limit applies to the certified planner only"):
        planner_settings("greedy", 3.0)
    with pytest.raises(ConfigError, match=r"--time-limit must be at least 0\.1"):
        planner_settings("certified", 0.01)
