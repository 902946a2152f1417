"""Certified sequencing at scale: a plan and a proven lower bound on the optimal cost.

Two halves meet in `certify`:

- **Upper bound (anytime heuristic).** Once the order of the slots is fixed, the best choice
  of blocks is a linear assignment problem: step k costs cost(slot k-1, block, slot k), which
  depends on the block alone, so SciPy's `linear_sum_assignment` gives the best blocks for
  that order exactly. A local search moves one slot to another place in the order (within
  its precedence) while that lowers the assigned cost, starting from the greedy plan.
- **Lower bound (HiGHS, through SciPy).** An integer programme over x[l, b, s] = "after slot
  l (or home) block b goes into slot s": every slot is entered once and left at most once,
  home is left once, each block is used at most once, one slot ends the sequence. It drops
  only the two constraints that make it hard, that the steps form one sequence from home
  (no cycles among slots) and that precedence holds along it beyond the arcs it allows, so
  its optimum bounds the true one from below. Its LP's reduced costs fix to zero every
  variable that cannot appear in a plan cheaper than the best one known; the integer
  programme on the rest is solved, and where its solution is not a valid plan, the cycles
  and the out-of-order start it contains are cut off and it is solved again. A solution that
  is a valid plan is optimal; otherwise the bound rises with every round.

The gap (best plan - bound) / best plan is reported with every plan; a plan is proven optimal
when the gap closes. Complexity: the model has a variable per allowed (slot, block, slot)
triple, (n + 1) n^2 at most, so the cost is asked of every such triple once (memoised in the
problem, as the exact planner does).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import LinearConstraint, linear_sum_assignment, linprog, milp
from scipy.sparse import coo_matrix, csr_matrix, vstack

from assemblyrl.planning.heuristics import GreedyPlanner
from assemblyrl.planning.problem import (
    HOME_INDEX,
    Plan,
    PlanningError,
    SequencingProblem,
    State,
    plan_cost,
)

#: the default wall-clock budget of one plan (s)
DEFAULT_TIME_LIMIT = 60.0
#: costs on no grid: a plan within this many timesteps of the bound is proven optimal
OPTIMALITY_TOLERANCE = 1e-6
#: the grids costs may lie on (whole timesteps; thousandths, as the cost lab measures)
GRIDS = (1.0, 1e-3)
#: a bound this close below a grid value (in grid units) is rounded up to it: more than the
#: solvers' tolerances add up to, far less than a step of the grid
ROUNDING_SLACK = 0.01
#: the share of the budget the first local search may take before the bound is worked on
HEURISTIC_SHARE = 0.2
#: stand-in cost of a block that does not fit a slot, in the assignment
_NO_FIT = 1e12


@dataclass(frozen=True)
class Certificate:
    """A plan with a proven lower bound on the optimal cost.

    Attributes:
        plan: the best plan found (its cost in `plan.cost`).
        lower_bound: no plan costs less (control timesteps).
        proven_optimal: the plan's cost meets the bound (then the bound is reported as the
            plan's cost).
        rounds: integer programmes solved.
        seconds: wall time taken.
    """

    plan: Plan
    lower_bound: float
    proven_optimal: bool
    rounds: int
    seconds: float

    @property
    def gap(self) -> float:
        """(plan cost - lower bound) / plan cost: 0 for a proven optimum."""
        return self.plan.gap


@dataclass(frozen=True)
class CertifiedPlanner:
    """The `certified` planner: the best plan found within `time_limit`, with its bound.

    Attributes:
        time_limit: wall-clock seconds for one plan (the bound stops rising then).
    """

    time_limit: float = DEFAULT_TIME_LIMIT

    def __post_init__(self) -> None:
        number = isinstance(self.time_limit, int | float) and not isinstance(self.time_limit, bool)
        if not (number and 0 < self.time_limit < math.inf):
            raise PlanningError(
                f"time_limit must be a positive number of seconds, got {self.time_limit!r}"
            )

    def plan(self, problem: SequencingProblem, rng: np.random.Generator | int = 0) -> Plan:
        """The certified plan, its bound in `Plan.lower_bound`; see `certify`."""
        return self.certify(problem, rng).plan

    def certify(
        self, problem: SequencingProblem, rng: np.random.Generator | int = 0
    ) -> Certificate:
        """The best plan found and a proven lower bound (see the module docstring)."""
        return certify(problem, self.time_limit, rng)


def certify(
    problem: SequencingProblem, time_limit: float = DEFAULT_TIME_LIMIT, rng=0
) -> Certificate:
    """A plan and a lower bound on the optimal cost, within `time_limit` seconds.

    Args:
        problem: the sequencing problem.
        time_limit: wall-clock budget for the search, once every step's cost is known (asking
            a simulated cost model for them comes first and is not counted); the plan and
            bound found by then are returned.
        rng: a Generator or seed for the local search's move order.
    """
    instance = _Instance(problem)
    start = time.perf_counter()
    deadline = start + time_limit
    gen = np.random.default_rng(rng)
    greedy = GreedyPlanner().plan(problem)
    order = [problem.slots.index(s) for _, s in greedy.steps]
    best = instance.improve(order, start + HEURISTIC_SHARE * time_limit, gen)
    bound = _Bound(instance)
    lower, rounds = instance.rounded_up(instance.entry_bound()), 0
    while best.cost - lower > instance.tolerance and time.perf_counter() < deadline:
        found = bound.round(best.cost, deadline)
        rounds += 1
        lower = max(lower, instance.rounded_up(found.lower))
        if found.order is not None:
            candidate = instance.improve(found.order, min(deadline, time.perf_counter() + 1.0), gen)
            if candidate.cost < best.cost:
                best = candidate
        if found.exhausted or (found.order is None and found.lower == -math.inf):
            break  # proven, or the relaxation gave nothing (out of time)
    plan = instance.plan(best)
    proven = plan.cost - lower <= instance.tolerance
    lower = plan.cost if proven else min(lower, plan.cost)
    plan = replace(plan, lower_bound=lower)
    return Certificate(plan, lower, proven, rounds, time.perf_counter() - start)


@dataclass(frozen=True)
class _Assigned:
    """A slot order with its best blocks (indices) and their cost."""

    order: tuple[int, ...]
    blocks: tuple[int, ...]
    cost: float


@dataclass(frozen=True)
class _Round:
    """What one integer programme gave: a bound, an order to try, whether the space is done."""

    lower: float
    order: list[int] | None
    exhausted: bool


class _Instance:
    """The problem as arrays: every allowed step's cost, and the slots' precedence."""

    def __init__(self, problem: SequencingProblem) -> None:
        self.problem = problem
        n, m = len(problem.slots), len(problem.blocks)
        self.n, self.m = n, m
        index = {s: i for i, s in enumerate(problem.slots)}
        before = np.zeros((n, n), dtype=bool)  # before[s, q]: q must be filled before s
        for s, slot in enumerate(problem.slots):
            before[s, [index[q] for q in problem.predecessors[slot]]] = True
        for k in range(n):  # Warshall: what k waits for, whatever waits for k waits for too
            before |= before[:, [k]] & before[k]
        self.before = before
        fits = np.array(
            [[(b, s) in problem.compatible for s in problem.slots] for b in problem.blocks]
        )
        # cost[l + 1, b, s]: block b into slot s right after slot l (l = -1: from home)
        cost = np.full((n + 1, m, n), np.inf)
        for loc in range(-1, n):
            state = State(0, 0, loc)
            for s in range(n):
                if not self.arc_allowed(loc, s):
                    continue
                for b in np.flatnonzero(fits[:, s]):
                    cost[loc + 1, b, s] = problem.action_cost(state, int(b) * n + s)
        self.cost = cost
        finite = cost[np.isfinite(cost)]
        # costs on a grid (whole timesteps, or thousandths as measured) give bounds on it too
        self.grid = next(
            (g for g in GRIDS if np.allclose(finite / g, np.round(finite / g), 1e-12, 1e-9)), 0.0
        )
        #: plans this close to the bound are optimal: within half a step of the grid
        self.tolerance = self.grid / 2 if self.grid else OPTIMALITY_TOLERANCE

    def entry_bound(self) -> float:
        """Every slot is entered once: the cheapest ways in, added up."""
        return float(self.cost.min(axis=(0, 1)).sum())

    def rounded_up(self, bound: float) -> float:
        """A lower bound raised to the next value a plan's cost can take."""
        if self.grid == 0.0 or not math.isfinite(bound):
            return bound
        return math.ceil(bound / self.grid - ROUNDING_SLACK) * self.grid

    def arc_allowed(self, loc: int, s: int) -> bool:
        """Whether slot `s` can be filled right after `loc` (a slot, or home as -1)."""
        if loc == HOME_INDEX:
            return not self.before[s].any()
        # every slot `s` waits for comes before `loc` or is `loc`: none may wait for `loc`
        return (
            loc != s
            and not self.before[loc, s]
            and not (self.before[s] & self.before[:, loc]).any()
        )

    # -- the heuristic ----------------------------------------------------------------------

    def assign(self, order: list[int] | tuple[int, ...]) -> _Assigned:
        """The best blocks for a slot order, by linear assignment."""
        locs = np.array([HOME_INDEX, *order[:-1]]) + 1
        matrix = self.cost[locs, :, np.asarray(order)]  # (steps, blocks)
        matrix = np.where(np.isfinite(matrix), matrix, _NO_FIT)
        rows, cols = linear_sum_assignment(matrix)
        blocks = [0] * len(order)
        for r, c in zip(rows, cols, strict=True):
            blocks[r] = int(c)
        return _Assigned(tuple(order), tuple(blocks), float(matrix[rows, cols].sum()))

    def improve(self, order: list[int], deadline: float, gen: np.random.Generator) -> _Assigned:
        """Local search from `order`: move one slot elsewhere within its precedence while
        that lowers the assigned cost, until no move does or `deadline`."""
        best = self.assign(order)
        improved = True
        while improved and time.perf_counter() < deadline:
            improved = False
            for i in gen.permutation(self.n):
                for j in self._places(list(best.order), int(i)):
                    moved = list(best.order)
                    moved.insert(j, moved.pop(int(i)))
                    candidate = self.assign(moved)
                    if candidate.cost < best.cost - 1e-9:
                        best, improved = candidate, True
                        break
                if time.perf_counter() >= deadline:
                    break
        return best

    def _places(self, order: list[int], i: int) -> range:
        """Where the slot at position `i` may go: after its last predecessor in the order,
        before its first successor."""
        s = order[i]
        rest = order[:i] + order[i + 1 :]
        low = max((k + 1 for k, q in enumerate(rest) if self.before[s, q]), default=0)
        high = min((k for k, q in enumerate(rest) if self.before[q, s]), default=len(rest))
        return range(low, high + 1)

    def plan(self, assigned: _Assigned) -> Plan:
        """The problem's plan of an assigned order (costed by the problem itself)."""
        p = self.problem
        steps = tuple(
            (p.blocks[b], p.slots[s]) for s, b in zip(assigned.order, assigned.blocks, strict=True)
        )
        return Plan(steps, plan_cost(p, steps))


class _Bound:
    """The relaxation (see the module docstring), with the cuts found so far."""

    def __init__(self, instance: _Instance) -> None:
        self.instance = instance
        n = instance.n
        loc, block, slot = np.nonzero(np.isfinite(instance.cost))
        self.loc, self.block, self.slot = loc - 1, block, slot
        self.costs = instance.cost[loc, block, slot]
        # a sequence can end only at a slot nothing waits for
        self.ends = np.flatnonzero(~instance.before.any(axis=0))
        k, e = len(self.costs), len(self.ends)
        self.size = k + e
        rows, cols, lows, highs = [], [], [], []

        def row(columns, low, high) -> None:
            rows.append(np.full(len(columns), len(lows)))
            cols.append(np.asarray(columns))
            lows.append(low)
            highs.append(high)

        end_of = {s: k + j for j, s in enumerate(self.ends)}
        for s in range(n):
            row(np.flatnonzero(self.slot == s), 1, 1)  # entered once
            leave = np.flatnonzero(self.loc == s)
            row(np.append(leave, end_of[s]) if s in end_of else leave, 1, 1)  # left once, or last
        row(np.flatnonzero(self.loc == HOME_INDEX), 1, 1)
        row(np.arange(k, k + e), 1, 1)
        for b in range(instance.m):
            row(np.flatnonzero(self.block == b), 0, 1)
        rows_, cols_ = np.concatenate(rows), np.concatenate(cols)
        self.matrix = csr_matrix(
            coo_matrix((np.ones(len(rows_)), (rows_, cols_)), shape=(len(lows), self.size))
        )
        self.lows, self.highs = np.array(lows, float), np.array(highs, float)
        self.objective = np.concatenate([self.costs, np.zeros(e)])

    def _lp(self, deadline: float) -> tuple[float, np.ndarray] | None:
        """The LP relaxation's value and reduced costs (None if `deadline` came first)."""
        equal = self.lows == self.highs
        with _quiet():
            result = linprog(
                self.objective,
                A_ub=self.matrix[~equal],
                b_ub=self.highs[~equal],
                A_eq=self.matrix[equal],
                b_eq=self.highs[equal],
                bounds=(0, 1),
                method="highs",
                options={"time_limit": max(deadline - time.perf_counter(), 0.01)},
            )
        if result.status != 0:  # out of time (or numerical trouble): no bound from it
            return None
        return float(result.fun), np.asarray(result.lower.marginals)

    def cut(self, sources: set[int], targets: set[int], high: int) -> None:
        """At most `high` steps go from a location in `sources` to a slot in `targets`."""
        inside = np.isin(self.loc, list(sources)) & np.isin(self.slot, list(targets))
        row = csr_matrix(np.append(inside, np.zeros(len(self.ends), bool)).astype(float))
        self.matrix = vstack([self.matrix, row], format="csr")
        self.lows = np.append(self.lows, -np.inf)
        self.highs = np.append(self.highs, high)

    def round(self, upper: float, deadline: float) -> _Round:
        """One integer programme on the variables that may appear in a plan under `upper`;
        its cycles and out-of-order start are cut for the next round."""
        solved = self._lp(deadline)
        if solved is None:
            return _Round(-math.inf, None, False)
        relaxed, reduced = solved
        slack = upper - relaxed + self.instance.tolerance
        keep = np.flatnonzero(reduced <= slack)
        keep = np.union1d(keep, np.arange(len(self.costs), self.size))
        left = max(deadline - time.perf_counter(), 0.1)
        with _quiet():
            result = milp(
                self.objective[keep],
                constraints=LinearConstraint(self.matrix[:, keep], self.lows, self.highs),
                integrality=np.ones(len(keep)),
                bounds=(0, 1),
                options={"time_limit": left, "mip_rel_gap": 0.0},
            )
        if result.status not in (0, 1) or result.x is None:
            # no plan under `upper` is left among the kept variables: `upper` is optimal
            bound = getattr(result, "mip_dual_bound", None)
            exhausted = result.status == 2
            lower = upper if exhausted else max(relaxed, bound if bound is not None else relaxed)
            return _Round(min(lower, upper), None, exhausted)
        bound = getattr(result, "mip_dual_bound", None)  # the bound, not the solution's cost
        if bound is None or not math.isfinite(bound):
            bound = relaxed
        chosen = keep[result.x[: len(keep)] > 0.5]
        order = self._cut_and_order(chosen)
        return _Round(min(max(relaxed, bound), upper), order, False)

    def _cut_and_order(self, chosen: np.ndarray) -> list[int] | None:
        """Cut off the solution's cycles and out-of-order starts; return the order it
        suggests, made to respect precedence (the solution's own order where it is a plan:
        then its assignment costs the bound, and the caller stops)."""
        instance, k = self.instance, len(self.costs)
        steps = chosen[chosen < k]
        after = {int(self.loc[i]): int(self.slot[i]) for i in steps}
        path, here, seen = [], HOME_INDEX, set()
        while here in after and after[here] not in seen:
            here = after[here]
            path.append(here)
            seen.add(here)
        # every start of the path that is not closed under precedence (some slot in it waits
        # for one outside it) cannot be how a plan starts
        filled = np.zeros(instance.n, dtype=bool)
        for k_, s in enumerate(path):
            filled[s] = True
            if (instance.before[filled] & ~filled).any():
                prefix = set(path[: k_ + 1])
                self.cut(prefix | {HOME_INDEX}, prefix, len(prefix) - 1)
        rest = [s for s in range(instance.n) if s not in seen]
        cycles_seen: set[int] = set()
        for s in rest:
            if s in cycles_seen:
                continue
            cycle, here = [], s
            while here not in cycles_seen:
                cycles_seen.add(here)
                cycle.append(here)
                here = after[here]
            self.cut(set(cycle), set(cycle), len(cycle) - 1)
            path += cycle
        return _respecting(path, instance.before)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Keep the solver's own prints (HiGHS writes some to the C-level stdout whatever its
    options) off standard output, where `--json` prints its object."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _respecting(order: list[int], before: np.ndarray) -> list[int]:
    """`order` made to respect precedence: each step the first slot in it whose
    predecessors are all filled."""
    done: list[int] = []
    left = list(order)
    filled = np.zeros(len(before), dtype=bool)
    while left:
        pick = next(s for s in left if not (before[s] & ~filled).any())
        left.remove(pick)
        filled[pick] = True
        done.append(pick)
    return done
