"""Tabular Q-learning: convergence, the discount's effect, the log, early stops, the table file."""

from __future__ import annotations

import numpy as np
import pytest
from planning_cases import discount_problem, hand_problem, random_problem

from assemblyrl.planning import (
    PlanningError,
    QLearningPlanner,
    QTable,
    optimal_cost,
    optimal_plan,
    solve,
)


def test_reaches_the_hand_optimum_that_greedy_misses():
    result = QLearningPlanner(episodes=1500).train(hand_problem(), 0)
    assert result.plan == optimal_plan(hand_problem())
    assert result.plan.cost == 6


@pytest.mark.parametrize("seed", range(3))
def test_gamma_one_reaches_the_optimum_of_random_problems(seed):
    problem = random_problem(np.random.default_rng(seed), n_slots=4, n_blocks=4)
    result = QLearningPlanner(episodes=5000, gamma=1.0).train(problem, seed)
    assert result.plan.cost == pytest.approx(optimal_cost(problem))


@pytest.mark.parametrize("gamma", [0.5, 1.0])
def test_converges_to_the_plan_of_its_discount(gamma):
    problem = discount_problem()
    result = QLearningPlanner(episodes=3000, gamma=gamma).train(problem, 0)
    assert result.plan == solve(problem, gamma=gamma).plan


def test_values_match_the_bellman_fixed_point():
    problem = hand_problem()
    result = QLearningPlanner(episodes=3000, gamma=1.0).train(problem, 1)
    start = problem.initial_state()
    best = problem.action_index("B", "s1")
    assert result.table.value(start, best) == pytest.approx(-6, abs=1e-6)
    last = problem.next_state(problem.next_state(start, best), problem.action_index("A", "s0"))
    assert result.table.value(last, problem.action_index("C", "s2")) == pytest.approx(-2)


def test_log_records_every_episode_with_decaying_epsilon():
    planner = QLearningPlanner(episodes=50, epsilon_decay=0.9, epsilon_min=0.05)
    log = planner.train(hand_problem(), 0).log
    assert log.episodes == len(log.greedy_cost) == len(log.epsilon) == 50
    assert log.epsilon[:3] == pytest.approx((1.0, 0.9, 0.81))
    assert log.epsilon[-1] == 0.05
    assert log.stop_reason == "episodes"
    assert all(cost >= 6 for cost in log.episode_cost)
    assert set(log.as_dict()) == {"episode_cost", "greedy_cost", "epsilon", "stop_reason"}


def test_stops_at_a_target_cost():
    log = QLearningPlanner(episodes=5000, stop_at_cost=6).train(hand_problem(), 0).log
    assert log.stop_reason == "target"
    assert log.greedy_cost[-1] == 6
    assert log.episodes < 5000


def test_patience_counts_only_at_the_epsilon_floor():
    planner = QLearningPlanner(episodes=5000, epsilon_decay=0.99, patience=50)
    log = planner.train(hand_problem(), 0).log
    floor = next(i for i, e in enumerate(log.epsilon) if e <= planner.epsilon_min)
    assert log.stop_reason == "patience"
    assert floor + 50 <= log.episodes < 5000


def test_same_seed_same_training():
    problem = random_problem(np.random.default_rng(5))
    first = QLearningPlanner(episodes=200).train(problem, 9)
    again = QLearningPlanner(episodes=200).train(random_problem(np.random.default_rng(5)), 9)
    assert first.plan == again.plan
    assert first.log == again.log


def test_invalid_settings_are_named():
    with pytest.raises(PlanningError, match=r"alpha=1\.5, gamma=0"):
        QLearningPlanner(alpha=1.5, gamma=0)


def test_table_round_trips_through_npz(tmp_path):
    problem = hand_problem()
    result = QLearningPlanner(episodes=300).train(problem, 0)
    path = tmp_path / "sub" / "q.npz"
    result.table.save(path, problem)
    assert [p.name for p in path.parent.iterdir()] == ["q.npz"]
    loaded = QTable.load(path, problem)
    assert len(loaded) == len(result.table)
    assert loaded.greedy_plan(problem) == result.table.greedy_plan(problem)
    start = problem.initial_state()
    for action in problem.feasible_actions(start):
        assert loaded.value(start, action) == result.table.value(start, action)


def test_table_load_refuses_other_problems_and_bad_files(tmp_path):
    problem = hand_problem()
    path = tmp_path / "q.npz"
    QLearningPlanner(episodes=10).train(problem, 0).table.save(path, problem)
    with pytest.raises(PlanningError, match="trained for other blocks or slots"):
        QTable.load(path, random_problem(np.random.default_rng(0)))
    with pytest.raises(PlanningError, match="cannot read Q-table"):
        QTable.load(tmp_path / "missing.npz", problem)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(PlanningError, match="cannot read Q-table"):
        QTable.load(tmp_path / "junk.npz", problem)


def test_training_continues_from_a_table():
    problem = hand_problem()
    table = QLearningPlanner(episodes=1500).train(problem, 0).table
    more = QLearningPlanner(episodes=5, epsilon_start=0.0, epsilon_min=0.0).train(problem, 1, table)
    assert more.table is table
    assert more.plan.cost == 6
