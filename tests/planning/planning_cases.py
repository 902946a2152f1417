"""Small sequencing problems and brute-force references shared by the planning tests."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from assemblyrl.planning import HOME, PlanningError, SequencingProblem, State


@dataclass
class TableCost:
    """A cost from a table with a default, recording every query."""

    table: dict[tuple[str, str, str], float]
    default: float
    calls: list[tuple[str, str, str]] = field(default_factory=list)

    def __call__(self, location: str, block: str, slot: str) -> float:
        self.calls.append((location, block, slot))
        return self.table.get((location, block, slot), self.default)


def hand_problem() -> SequencingProblem:
    """Slots s0, s1 on the table and s2 on both; blocks A, B, C fit every slot.

    All costs are 10 except (home, A, s0) = 1, (home, B, s1) = 2, (s1, A, s0) = 2 and
    (s0, C, s2) = 2. Greedy takes the 1 and then pays 10 + 10 = 21. A plan that avoids the 1
    costs at least 2 + 2 + 2, reached only by B -> s1, A -> s0, C -> s2: the optimum is 6.
    """
    cost = TableCost(
        {(HOME, "A", "s0"): 1, (HOME, "B", "s1"): 2, ("s1", "A", "s0"): 2, ("s0", "C", "s2"): 2},
        default=10,
    )
    return SequencingProblem.build(
        ["s0", "s1", "s2"], {"s2": ["s0", "s1"]}, ["A", "B", "C"], None, cost
    )


def discount_problem() -> SequencingProblem:
    """Cheap-first plan A -> s0, B -> s1 costs 1 + 10 = 11; B -> s1, A -> s0 costs 5.4 + 5.4.

    The total optimum is 10.8, but with gamma 0.5 the cheap-first plan's 1 + 5 beats 5.4 + 2.7.
    """
    cost = TableCost(
        {
            (HOME, "A", "s0"): 1,
            ("s0", "B", "s1"): 10,
            (HOME, "B", "s1"): 5.4,
            ("s1", "A", "s0"): 5.4,
        },
        default=20,
    )
    return SequencingProblem.build(["s0", "s1"], {}, ["A", "B"], None, cost)


def random_problem(rng: np.random.Generator, n_slots: int = 5, n_blocks: int = 5):
    """A random precedence DAG, random compatibility with a perfect matching, random costs."""
    slots = [f"s{i}" for i in range(n_slots)]
    blocks = [f"b{i}" for i in range(n_blocks)]
    preds = {s: [p for p in slots[:i] if rng.random() < 0.35] for i, s in enumerate(slots)}
    table = {
        (loc, b, s): float(rng.integers(1, 30))
        for loc in [HOME, *slots]
        for b in blocks
        for s in slots
    }
    while True:
        pairs = [(b, s) for b in blocks for s in slots if rng.random() < 0.6]
        try:
            return SequencingProblem.build(slots, preds, blocks, pairs, TableCost(table, 0.0))
        except PlanningError:
            continue


def brute_force_optimum(problem: SequencingProblem, state: State | None = None) -> float:
    """Minimum cost to complete from `state` over every sequence of legal steps (no masks,
    no memo); inf from a dead end."""
    state = problem.initial_state() if state is None else state
    if problem.is_terminal(state):
        return 0.0
    out = float("inf")
    for action in range(problem.n_actions):
        block, slot = divmod(action, len(problem.slots))
        if problem.illegal_reason(state, block, slot) is None:
            nxt, cost = problem.step(state, action)
            out = min(out, cost + brute_force_optimum(problem, nxt))
    return out


def reachable_states(problem: SequencingProblem) -> Iterator[State]:
    """Every state reachable by legal steps, dead ends included."""
    seen, stack = set(), [problem.initial_state()]
    while stack:
        state = stack.pop()
        if state in seen:
            continue
        seen.add(state)
        yield state
        for action in range(problem.n_actions):
            block, slot = divmod(action, len(problem.slots))
            if problem.illegal_reason(state, block, slot) is None:
                stack.append(problem.next_state(state, action))
