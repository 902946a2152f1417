"""Size-independent features of the candidate (block, slot) pairs of a sequencing state.

What the neural sequencing policy (`planning/policy.py`) sees. The problem gives no geometry,
only a black-box cost, so every feature comes from costs and precedence, and every cost is
divided by the mean cost of the state's candidates: the same features describe a 6-block tower
and a 30-block wall, which is what lets a policy trained on small structures plan larger ones.

Per candidate pair (b, s), from the arm's location l, with c = cost(l, b, s):

- c, c minus the cheapest candidate, its rank, and c against the cheapest pair with the same
  slot and with the same block;
- a one-step look-ahead: the cheapest next step after (b, s) (from s, without b, with the
  slots that filling s opens), and c plus it against the candidates' best such sum;
- the block's opportunity cost: its mean cost over the slots still empty (from them), and c
  against it;
- precedence: the slots filling s opens, and the empty slots that depend on s;
- the state: the share of slots still empty, how many candidates there are, arm at home.

The cost is asked of every (location, block, slot) triple once, through the problem's cache
(as the certified planner asks it), which is cheap for the geometric and learned models.
"""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.planning.problem import HOME_INDEX, SequencingProblem, State

#: feature columns, in order (the last is 1 on a real candidate, 0 on padding)
FEATURES = (
    "cost",
    "cost_above_min",
    "cost_rank",
    "cost_above_slot_min",
    "cost_above_block_min",
    "lookahead",
    "two_step_above_min",
    "block_mean_later",
    "cost_above_block_later",
    "opens",
    "dependants",
    "empty_share",
    "log_candidates",
    "at_home",
    "valid",
)
N_FEATURES = len(FEATURES)
VALID = FEATURES.index("valid")
#: the most candidates a state shows the policy, the cheapest ones (training states have at
#: most 66: wall:2x6's first step)
MAX_PAIRS = 72


class PairFeatures:
    """The cost table and precedence of one problem, and the features of its states.

    Args:
        problem: the sequencing problem; its cost is asked of every triple here.
    """

    def __init__(self, problem: SequencingProblem) -> None:
        self.problem = problem
        n_slots, n_blocks = len(problem.slots), len(problem.blocks)
        self.n_slots, self.n_blocks = n_slots, n_blocks
        fits = np.array(
            [[(b, s) in problem.compatible for s in problem.slots] for b in problem.blocks],
            dtype=bool,
        ).reshape(n_blocks, n_slots)
        # table[1 + l, b, s]: cost from slot l (row 0: home); inf where b does not fit s
        table = np.full((n_slots + 1, n_blocks, n_slots), np.inf)
        for loc in range(-1, n_slots):
            state = State(0, 0, loc)
            for b, s in zip(*np.nonzero(fits), strict=True):
                table[1 + loc, b, s] = problem.action_cost(state, int(b) * n_slots + int(s))
        self.table = table
        # for the blocks' mean later cost: the table with 0 and a count where no pair fits
        self._finite = np.where(np.isfinite(table[1:]), table[1:], 0.0)
        self._fits = fits.astype(float)
        # pred[s, p]: slot p must be filled before slot s
        self.pred = np.array(
            [[p in problem.predecessors[s] for p in problem.slots] for s in problem.slots],
            dtype=bool,
        ).reshape(n_slots, n_slots)
        # transitive dependants: closure of "p is a predecessor of s"
        reach = self.pred.T.copy()
        for k in range(n_slots):
            reach |= reach[:, [k]] & reach[[k], :]
        self.dependants = reach  # reach[p, s]: s needs p (directly or not)

    def candidates(self, state: State, limit: int | None = MAX_PAIRS) -> np.ndarray:
        """The feasible action indices of `state`, ascending; at most `limit` (None: all),
        the cheapest from the arm's location (ties: lowest index)."""
        actions = np.asarray(self.problem.feasible_actions(state), dtype=np.int64)
        if limit is not None and len(actions) > limit:
            cost = self.table[1 + state.location][np.divmod(actions, self.n_slots)]
            actions = np.sort(actions[np.argsort(cost, kind="stable")[:limit]])
        return actions

    def features(self, state: State, actions: np.ndarray) -> np.ndarray:
        """The feature matrix, one row per action of `actions` (feasible ones), `FEATURES`."""
        n_slots = self.n_slots
        blocks, slots = np.divmod(actions, n_slots)
        filled = np.array([state.filled >> i & 1 for i in range(n_slots)], dtype=bool)
        used = np.array([state.used >> b & 1 for b in range(self.n_blocks)], dtype=bool)
        here = self.table[1 + state.location]
        cost = here[blocks, slots]
        mean = max(float(cost.mean()), 1e-9)
        out = np.zeros((len(actions), N_FEATURES), dtype=np.float32)
        out[:, 0] = cost / mean
        out[:, 1] = (cost - cost.min()) / mean
        out[:, 2] = np.argsort(np.argsort(cost, kind="stable"), kind="stable") / max(
            len(actions) - 1, 1
        )
        out[:, 3] = (cost - _group_min(slots, cost)) / mean
        out[:, 4] = (cost - _group_min(blocks, cost)) / mean
        ahead, opens = self._lookahead(filled, used, blocks, slots)
        out[:, 5] = ahead / mean
        two = cost + ahead
        out[:, 6] = (two - two.min()) / mean
        empty = ~filled
        # per block, the mean cost from an empty slot into a fitting empty slot
        e = empty.astype(float)
        total = np.einsum("l,lbs,s->b", e, self._finite, e)
        count = e.sum() * (self._fits @ e)
        block_later = np.where(count > 0, total / np.maximum(count, 1.0), mean)[blocks]
        out[:, 7] = block_later / mean
        out[:, 8] = (cost - block_later) / mean
        n_empty = int(empty.sum())
        out[:, 9] = opens / n_empty
        out[:, 10] = (self.dependants[slots] & empty).sum(axis=1) / n_empty
        out[:, 11] = n_empty / n_slots
        out[:, 12] = math.log(len(actions)) / 5.0
        out[:, 13] = float(state.location == HOME_INDEX)
        out[:, VALID] = 1.0
        return out

    def _lookahead(
        self, filled: np.ndarray, used: np.ndarray, blocks: np.ndarray, slots: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per candidate: the cheapest next step after it (0 at the end), and the slots it
        opens."""
        ahead = np.zeros(len(blocks))
        opens = np.zeros(len(blocks))
        free = np.flatnonzero(~used)
        for s in np.unique(slots):
            after = filled.copy()
            after[s] = True
            ready = ~after & ~(self.pred & ~after[None, :]).any(axis=1)
            was_ready = ~filled & ~(self.pred & ~filled[None, :]).any(axis=1)
            rows = slots == s
            opens[rows] = int((ready & ~was_ready).sum())
            if not ready.any():
                continue
            # per free block, its cheapest step into a ready slot from s
            best = self.table[1 + s][free][:, ready].min(axis=1)
            order = np.argsort(best, kind="stable")
            first, second = best[order[0]], best[order[1]] if len(order) > 1 else np.inf
            value = np.where(blocks[rows] == free[order[0]], second, first)
            ahead[rows] = np.where(np.isfinite(value), value, 0.0)
        return ahead, opens


def _group_min(keys: np.ndarray, values: np.ndarray) -> np.ndarray:
    """For each entry, the minimum of `values` over the entries with the same key."""
    lowest = np.full(int(keys.max()) + 1, np.inf)
    np.minimum.at(lowest, keys, values)
    return lowest[keys]
