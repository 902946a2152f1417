"""The assembly sequencing decision problem, independent of any simulator.

A structure has slots with precedence (a slot can be filled only after its predecessor slots)
and there are loose blocks, each compatible with some slots. A state records which slots are
filled, which blocks are used and where the arm is (home, or the last slot filled). An action
is the next (block, slot) pair; its cost is the duration in control timesteps of that
pick-and-place starting from the arm's location, given by a `CostFn`. A plan's cost is the sum.

Sets of slots and blocks are int bitmasks over the index order of `SequencingProblem.slots` and
`SequencingProblem.blocks`. Action `i` is the pair `(blocks[i // n_slots], slots[i % n_slots])`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple, Protocol

import numpy as np

from assemblyrl.errors import PlanningError
from assemblyrl.planning import _checks

#: The arm's location before its first pick-and-place.
HOME = "home"
#: `State.location` value for `HOME`.
HOME_INDEX = -1


class CostFn(Protocol):
    """Duration in control timesteps of picking `block` and placing it in `slot`, with the arm
    starting at `location` (`HOME` or a slot id)."""

    def __call__(self, location: str, block: str, slot: str) -> float: ...


class State(NamedTuple):
    """A sequencing state.

    Attributes:
        filled: bitmask over slot indices of the filled slots.
        used: bitmask over block indices of the placed blocks.
        location: index of the slot the arm is at, or `HOME_INDEX`.
    """

    filled: int
    used: int
    location: int = HOME_INDEX


@dataclass(frozen=True)
class Plan:
    """An assembly sequence and its total cost in control timesteps.

    Attributes:
        steps: (block id, slot id) pairs in execution order.
        cost: sum of the step costs.
        lower_bound: a proven lower bound on the optimal cost, from planners that prove one
            (`certified`); None from the others.
    """

    steps: tuple[tuple[str, str], ...]
    cost: float
    lower_bound: float | None = None

    @property
    def proven_optimal(self) -> bool | None:
        """Whether the bound proves the plan optimal (a proof reports the bound as the cost);
        None from planners that prove nothing."""
        return None if self.lower_bound is None else self.lower_bound >= self.cost

    @property
    def gap(self) -> float | None:
        """(cost - lower bound) / cost; None from planners that prove nothing."""
        if self.lower_bound is None:
            return None
        return max(0.0, self.cost - self.lower_bound) / max(abs(self.cost), 1e-12)


@dataclass(frozen=True, eq=False)
class SequencingProblem:
    """Slots with precedence, blocks with slot compatibility, and a pick-and-place cost.

    Cost queries are memoised inside the problem, so each (location, block, slot) triple is
    asked of `cost` at most once: a query may be a whole simulated pick-and-place. Problems
    compare by identity because they hold that cache and an arbitrary callable.

    Attributes:
        blocks: loose block ids.
        slots: slot ids; this order is the `fixed` planner's order.
        predecessors: slot id -> slot ids that must be filled first (missing slot: none).
        compatible: allowed (block id, slot id) pairs.
        cost: the pick-and-place cost; finite, in control timesteps.

    Raises:
        PlanningError: on duplicate or unknown ids, a precedence cycle, or when no assignment
            gives every slot its own compatible block.
    """

    blocks: tuple[str, ...]
    slots: tuple[str, ...]
    predecessors: Mapping[str, frozenset[str]]
    compatible: frozenset[tuple[str, str]]
    cost: CostFn
    _pred_masks: tuple[int, ...] = field(init=False, repr=False)
    _fits: tuple[tuple[bool, ...], ...] = field(init=False, repr=False)
    _needs_matching: bool = field(init=False, repr=False)
    _cost_cache: dict[tuple[int, int, int], float] = field(
        init=False, repr=False, default_factory=dict
    )
    _completable_cache: dict[tuple[int, int], bool] = field(
        init=False, repr=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "blocks", tuple(self.blocks))
        set_(self, "slots", tuple(self.slots))
        set_(self, "compatible", frozenset(self.compatible))
        preds, message = _checks.normalise_predecessors(self.slots, self.predecessors)
        message = _checks.ids_message(self.blocks, self.slots, self.compatible, HOME) or message
        if message:
            raise PlanningError(message)
        set_(self, "predecessors", MappingProxyType(preds))
        slot_index = {s: i for i, s in enumerate(self.slots)}
        masks = tuple(sum(1 << slot_index[p] for p in preds[s]) for s in self.slots)
        set_(self, "_pred_masks", masks)
        fits = tuple(tuple((b, s) in self.compatible for s in self.slots) for b in self.blocks)
        set_(self, "_fits", fits)
        unmatched = _checks.unmatched_slot(fits, range(len(self.slots)), range(len(self.blocks)))
        if unmatched is not None:
            raise PlanningError(
                f"slot {self.slots[unmatched]!r} cannot get a compatible block of its own: "
                "add blocks or compatible (block, slot) pairs"
            )
        set_(self, "_needs_matching", not _checks.is_class_complete(fits))

    def __deepcopy__(self, memo: dict) -> SequencingProblem:
        # Immutable apart from the cost caches, which copies should share (gym.make and
        # check_env deep-copy env kwargs; a copy must not re-run simulated cost queries).
        return self

    def __reduce__(self) -> tuple:
        # Pickle the definition only (subprocess vector envs); the caches start empty there.
        args = (self.blocks, self.slots, dict(self.predecessors), self.compatible, self.cost)
        return (type(self), args)

    @classmethod
    def build(
        cls,
        slot_ids: Sequence[str],
        predecessors: Mapping[str, Iterable[str]],
        block_ids: Sequence[str],
        compatible: Iterable[tuple[str, str]] | None,
        cost: CostFn,
    ) -> SequencingProblem:
        """Build a problem from plain collections.

        Args:
            slot_ids: slot ids, e.g. a structure's bottom-up order.
            predecessors: slot id -> slots that must be filled first; missing slots have none.
            block_ids: loose block ids.
            compatible: allowed (block, slot) pairs; None allows every pair.
            cost: the pick-and-place cost.

        Returns:
            The validated problem.
        """
        pairs = (
            frozenset((b, s) for b in block_ids for s in slot_ids)
            if compatible is None
            else frozenset(compatible)
        )
        preds = {s: frozenset(p) for s, p in predecessors.items()}
        return cls(tuple(block_ids), tuple(slot_ids), preds, pairs, cost)

    # -- indexing ---------------------------------------------------------------------------

    @property
    def n_actions(self) -> int:
        """Size of the discrete action space: every (block, slot) pair."""
        return len(self.blocks) * len(self.slots)

    def actions(self) -> list[tuple[str, str]]:
        """Every (block id, slot id) pair, in action-index order."""
        return [(b, s) for b in self.blocks for s in self.slots]

    def action_index(self, block: str, slot: str) -> int:
        """The action index of a (block id, slot id) pair; PlanningError for unknown ids."""
        try:
            return self.blocks.index(block) * len(self.slots) + self.slots.index(slot)
        except ValueError:
            raise PlanningError(
                f"unknown block {block!r} or slot {slot!r}; blocks: {', '.join(self.blocks)}; "
                f"slots: {', '.join(self.slots)}"
            ) from None

    def action_pair(self, action: int) -> tuple[str, str]:
        """The (block id, slot id) pair of an action index."""
        block, slot = divmod(action, len(self.slots))
        return self.blocks[block], self.slots[slot]

    def location_id(self, state: State) -> str:
        """`HOME` or the id of the slot the arm is at."""
        return HOME if state.location == HOME_INDEX else self.slots[state.location]

    # -- dynamics ---------------------------------------------------------------------------

    def initial_state(self) -> State:
        """Nothing filled, nothing used, arm at home."""
        return State(0, 0, HOME_INDEX)

    def is_terminal(self, state: State) -> bool:
        """Whether every slot is filled."""
        return state.filled == (1 << len(self.slots)) - 1

    def feasible_actions(self, state: State) -> list[int]:
        """Indices of the actions `mask` allows, ascending.

        An action is feasible when the slot is empty with all its predecessors filled, the
        block is unused and fits the slot, and afterwards the remaining slots can still each
        get a compatible unused block (so no feasible path ends in a dead end).
        """
        filled, used, n_slots = state.filled, state.used, len(self.slots)
        open_slots = [
            i
            for i, need in enumerate(self._pred_masks)
            if filled & need == need and not filled >> i & 1
        ]
        out = [
            b * n_slots + s
            for b, fits in enumerate(self._fits)
            if not used >> b & 1
            for s in open_slots
            if fits[s]
        ]
        if self._needs_matching:
            out = [
                a
                for a in out
                if self._completable(filled | 1 << a % n_slots, used | 1 << a // n_slots)
            ]
        return out

    def mask(self, state: State) -> np.ndarray:
        """Boolean array over action indices: True where the action is feasible."""
        mask = np.zeros(self.n_actions, dtype=bool)
        mask[self.feasible_actions(state)] = True
        return mask

    def step(self, state: State, action: int) -> tuple[State, float]:
        """Apply a legal action.

        Legal is weaker than feasible: a legal action may leave slots that no unused block
        fits (a dead end, never offered by `mask`).

        Returns:
            The next state and the action's cost.

        Raises:
            PlanningError: the action index is out of range or the action is illegal here.
        """
        if not 0 <= action < self.n_actions:
            raise PlanningError(f"action {action} is out of range 0..{self.n_actions - 1}")
        block, slot = divmod(action, len(self.slots))
        reason = self.illegal_reason(state, block, slot)
        if reason is not None:
            raise PlanningError(f"cannot place {self.blocks[block]!r}: {reason}")
        return self.next_state(state, action), self.action_cost(state, action)

    def next_state(self, state: State, action: int) -> State:
        """The state after `action`, without checking it (planners pass feasible actions)."""
        block, slot = divmod(action, len(self.slots))
        return State(state.filled | 1 << slot, state.used | 1 << block, slot)

    def action_cost(self, state: State, action: int) -> float:
        """The memoised cost of `action` from the arm's location in `state`."""
        block, slot = divmod(action, len(self.slots))
        key = (state.location, block, slot)
        cached = self._cost_cache.get(key)
        if cached is not None:
            return cached
        location, block_id, slot_id = self.location_id(state), self.blocks[block], self.slots[slot]
        value = float(self.cost(location, block_id, slot_id))
        if not math.isfinite(value):
            raise PlanningError(
                f"cost({location!r}, {block_id!r}, {slot_id!r}) returned {value}; "
                "costs must be finite timesteps"
            )
        self._cost_cache[key] = value
        return value

    @property
    def cost_queries(self) -> int:
        """How many distinct (location, block, slot) triples have been asked of `cost`."""
        return len(self._cost_cache)

    def illegal_reason(self, state: State, block: int, slot: int) -> str | None:
        """Why placing block index `block` in slot index `slot` is illegal, or None if legal."""
        slot_id = self.slots[slot]
        if state.filled >> slot & 1:
            return f"slot {slot_id!r} is already filled"
        if state.used >> block & 1:
            return f"block {self.blocks[block]!r} is already used"
        if not self._fits[block][slot]:
            return f"block {self.blocks[block]!r} does not fit slot {slot_id!r}"
        missing = self._pred_masks[slot] & ~state.filled
        if missing:
            names = ", ".join(s for i, s in enumerate(self.slots) if missing >> i & 1)
            return f"slot {slot_id!r} is not supported yet: fill {names} first"
        return None

    def _completable(self, filled: int, used: int) -> bool:
        if not self._needs_matching:
            return True
        key = (filled, used)
        hit = self._completable_cache.get(key)
        if hit is None:
            slots = [i for i in range(len(self.slots)) if not filled >> i & 1]
            blocks = [b for b in range(len(self.blocks)) if not used >> b & 1]
            hit = _checks.unmatched_slot(self._fits, slots, blocks) is None
            self._completable_cache[key] = hit
        return hit


def plan_from_actions(problem: SequencingProblem, actions: Iterable[int]) -> Plan:
    """The plan made of action indices, with its cost; PlanningError on an illegal action."""
    state, total, steps = problem.initial_state(), 0.0, []
    for action in actions:
        state, cost = problem.step(state, action)
        total += cost
        steps.append(problem.action_pair(action))
    return Plan(tuple(steps), total)


def plan_cost(problem: SequencingProblem, steps: Iterable[tuple[str, str]]) -> float:
    """The total cost of a complete plan, checking every step.

    Args:
        problem: the sequencing problem.
        steps: (block id, slot id) pairs in execution order.

    Returns:
        The sum of the step costs in control timesteps.

    Raises:
        PlanningError: naming the first unknown or illegal step, or the slots a plan that
            ends early leaves empty.
    """
    state, total = problem.initial_state(), 0.0
    for number, (block, slot) in enumerate(steps, start=1):
        try:
            state, cost = problem.step(state, problem.action_index(block, slot))
        except PlanningError as exc:
            raise PlanningError(f"plan step {number} ({block!r} -> {slot!r}): {exc}") from None
        total += cost
    if not problem.is_terminal(state):
        empty = [s for i, s in enumerate(problem.slots) if not state.filled >> i & 1]
        raise PlanningError(f"plan is incomplete: slots {', '.join(empty)} are still empty")
    return total
