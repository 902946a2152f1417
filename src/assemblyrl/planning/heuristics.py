"""Baseline planners: greedy nearest, random feasible, fixed bottom-up.

Each follows only feasible actions (`SequencingProblem.feasible_actions`), so each returns a
complete plan. Ties are broken towards the lowest action index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assemblyrl.planning.problem import Plan, PlanningError, SequencingProblem, plan_from_actions


@dataclass(frozen=True)
class GreedyPlanner:
    """The `greedy` planner: always the cheapest feasible next action.

    It queries the cost of every feasible action from each state it visits.
    """

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """The greedy plan; `rng` is unused (the result is deterministic)."""
        state, actions = problem.initial_state(), []
        while not problem.is_terminal(state):
            action = min(
                problem.feasible_actions(state), key=lambda a: problem.action_cost(state, a)
            )
            actions.append(action)
            state = problem.next_state(state, action)
        return plan_from_actions(problem, actions)


@dataclass(frozen=True)
class RandomPlanner:
    """The `random` planner: at each step a uniformly random feasible action."""

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """A random complete plan.

        Args:
            problem: the sequencing problem.
            rng: a Generator, or a seed; the same seed gives the same plan.

        Returns:
            The plan.
        """
        gen = np.random.default_rng(rng)
        state, actions = problem.initial_state(), []
        while not problem.is_terminal(state):
            feasible = problem.feasible_actions(state)
            action = feasible[int(gen.integers(len(feasible)))]
            actions.append(action)
            state = problem.next_state(state, action)
        return plan_from_actions(problem, actions)


@dataclass(frozen=True)
class FixedPlanner:
    """The `fixed` planner: slots in a fixed order, each given the first fitting unused block.

    Attributes:
        order: slot ids in fill order; None uses the problem's slot order (pass a structure's
            bottom-up order there).
    """

    order: tuple[str, ...] | None = None

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """The fixed-order plan; `rng` is unused.

        Raises:
            PlanningError: the order misses or repeats a slot, or fills a slot before one of
                its predecessors.
        """
        order = problem.slots if self.order is None else tuple(self.order)
        if sorted(order) != sorted(problem.slots):
            raise PlanningError(
                f"fixed order {', '.join(order)} must list every slot once: "
                f"{', '.join(problem.slots)}"
            )
        n_slots, state, actions = len(problem.slots), problem.initial_state(), []
        for slot_id in order:
            slot = problem.slots.index(slot_id)
            choices = [a for a in problem.feasible_actions(state) if a % n_slots == slot]
            if not choices:
                before = ", ".join(sorted(problem.predecessors[slot_id]))
                raise PlanningError(
                    f"fixed order fills slot {slot_id!r} before its predecessors ({before})"
                )
            actions.append(choices[0])
            state = problem.next_state(state, choices[0])
        return plan_from_actions(problem, actions)
