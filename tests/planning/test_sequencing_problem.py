"""SequencingProblem: validation, masks, steps, memoised costs, plan_cost."""

from __future__ import annotations

import copy
import math
import pickle
import re

import numpy as np
import pytest
from planning_cases import (
    TableCost,
    brute_force_optimum,
    hand_problem,
    random_problem,
    reachable_states,
)

from assemblyrl.planning import (
    HOME,
    PlanningError,
    SequencingProblem,
    State,
    optimal_cost,
    plan_cost,
)


@pytest.fixture
def hand() -> SequencingProblem:
    return hand_problem()


def dead_end_problem() -> SequencingProblem:
    """X fits s0 and s1, Y fits only s0: X -> s0 is legal but leaves s1 without a block."""
    return SequencingProblem.build(
        ["s0", "s1"], {}, ["X", "Y"], [("X", "s0"), ("X", "s1"), ("Y", "s0")], TableCost({}, 1.0)
    )


def test_actions_are_every_block_slot_pair_in_index_order(hand):
    actions = hand.actions()
    assert len(actions) == hand.n_actions == 9
    assert actions[:3] == [("A", "s0"), ("A", "s1"), ("A", "s2")]
    for index, pair in enumerate(actions):
        assert hand.action_pair(index) == pair
        assert hand.action_index(*pair) == index


def test_initial_mask_allows_only_supported_slots(hand):
    mask = hand.mask(hand.initial_state())
    allowed = {hand.action_pair(i) for i in np.flatnonzero(mask)}
    assert allowed == {(b, s) for b in "ABC" for s in ("s0", "s1")}


def test_mask_after_steps_excludes_filled_slots_and_used_blocks(hand):
    state, _ = hand.step(hand.initial_state(), hand.action_index("B", "s1"))
    assert state == State(filled=0b010, used=0b010, location=1)
    allowed = {hand.action_pair(i) for i in hand.feasible_actions(state)}
    assert allowed == {("A", "s0"), ("C", "s0")}
    state, _ = hand.step(state, hand.action_index("A", "s0"))
    assert {hand.action_pair(i) for i in hand.feasible_actions(state)} == {("C", "s2")}


def test_mask_excludes_dead_ends_but_step_allows_them():
    problem = dead_end_problem()
    start = problem.initial_state()
    allowed = {problem.action_pair(i) for i in problem.feasible_actions(start)}
    assert allowed == {("X", "s1"), ("Y", "s0")}
    stuck, _ = problem.step(start, problem.action_index("X", "s0"))
    assert not problem.mask(stuck).any()
    assert not problem.is_terminal(stuck)


@pytest.mark.parametrize("seed", range(6))
def test_mask_is_exactly_legal_and_completable(seed):
    problem = random_problem(np.random.default_rng(seed), n_slots=4, n_blocks=5)
    for state in reachable_states(problem):
        mask = problem.mask(state)
        for action in range(problem.n_actions):
            block, slot = divmod(action, len(problem.slots))
            legal = problem.illegal_reason(state, block, slot) is None
            completable = legal and math.isfinite(
                brute_force_optimum(problem, problem.next_state(state, action))
            )
            assert mask[action] == completable, (state, problem.action_pair(action))


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        ([("A", "s2")], "step 1 ('A' -> 's2'): cannot place 'A': slot 's2' is not supported"),
        (
            [("A", "s0"), ("A", "s1")],
            "step 2 ('A' -> 's1'): cannot place 'A': block 'A' is already",
        ),
        (
            [("A", "s0"), ("B", "s0")],
            "step 2 ('B' -> 's0'): cannot place 'B': slot 's0' is already",
        ),
        ([("Z", "s0")], "step 1 ('Z' -> 's0'): unknown block 'Z'"),
        ([("A", "s0"), ("B", "s1")], "plan is incomplete: slots s2 are still empty"),
    ],
)
def test_plan_cost_names_the_bad_step(hand, steps, message):
    with pytest.raises(PlanningError, match=re.escape(message)):
        plan_cost(hand, steps)


def test_plan_cost_rejects_incompatible_block():
    problem = dead_end_problem()
    with pytest.raises(PlanningError, match=r"step 2 .*'Y' does not fit slot 's1'"):
        plan_cost(problem, [("X", "s0"), ("Y", "s1")])


def test_plan_cost_sums_the_step_costs(hand):
    assert plan_cost(hand, [("B", "s1"), ("A", "s0"), ("C", "s2")]) == 6
    assert plan_cost(hand, [("A", "s0"), ("B", "s1"), ("C", "s2")]) == 21


def test_each_cost_triple_is_queried_once(hand):
    for _ in range(2):
        optimal_cost(hand)
    calls = hand.cost.calls
    assert len(calls) == len(set(calls)) == hand.cost_queries
    assert (HOME, "A", "s0") in calls


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"slot_ids": ["s0", "s0"]}, "slot ids must be unique; repeated: s0"),
        ({"block_ids": []}, "at least one block"),
        ({"predecessors": {"s1": ["s9"]}}, "unknown slots: s9"),
        ({"predecessors": {"s0": ["s1"], "s1": ["s0"]}}, "precedence cycle"),
        ({"slot_ids": [HOME, "s1"]}, "reserved for the arm's home"),
        ({"compatible": [("A", "s0")]}, "slot 's1' cannot get a compatible block"),
        ({"compatible": [("Q", "s0")]}, r"pair \('Q', 's0'\) names an unknown"),
        ({"block_ids": ["A"]}, "cannot get a compatible block"),
    ],
)
def test_build_rejects_invalid_problems(kwargs, message):
    args = {
        "slot_ids": ["s0", "s1"],
        "predecessors": {},
        "block_ids": ["A", "B"],
        "compatible": None,
        "cost": TableCost({}, 1.0),
    }
    with pytest.raises(PlanningError, match=message):
        SequencingProblem.build(**{**args, **kwargs})


def test_non_finite_cost_is_an_error():
    problem = SequencingProblem.build(["s0"], {}, ["A"], None, lambda loc, b, s: math.nan)
    with pytest.raises(PlanningError, match=r"cost\('home', 'A', 's0'\) returned nan"):
        problem.step(problem.initial_state(), 0)


def test_step_rejects_out_of_range_action(hand):
    with pytest.raises(PlanningError, match="out of range"):
        hand.step(hand.initial_state(), hand.n_actions)


def test_brute_force_agrees_with_hand_optimum(hand):
    assert brute_force_optimum(hand) == 6


def test_copies_share_the_problem_and_pickles_keep_the_definition(hand):
    assert copy.deepcopy(hand) is hand
    restored = pickle.loads(pickle.dumps(hand))
    assert (restored.blocks, restored.slots) == (hand.blocks, hand.slots)
    assert restored.predecessors == hand.predecessors
    assert restored.cost_queries == 0
    assert optimal_cost(restored) == 6
