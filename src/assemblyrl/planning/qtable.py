"""A tabular action-value function over sequencing states, with atomic npz save and load.

Values are returns, i.e. minus discounted costs in control timesteps; a row holds only the
feasible actions of its state. Unvisited entries start at 0, which is optimistic for negative
rewards and so drives every greedy choice towards untried actions.
"""

from __future__ import annotations

import io
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from assemblyrl.inputs import quote, read_input_file, show_path
from assemblyrl.planning.problem import (
    Plan,
    PlanningError,
    SequencingProblem,
    State,
    plan_from_actions,
)

_FORMAT = "assemblyrl.qtable/1"
_ARRAYS = ("format", "blocks", "slots", "states", "offsets", "actions", "values")
#: A table over 20 slots is tens of megabytes; anything this large is not one.
MAX_QTABLE_BYTES = 1 << 30


class QTable:
    """Q(state, action) as a dict of rows keyed by `State`."""

    def __init__(self, rows: dict[State, dict[int, float]] | None = None) -> None:
        self._rows: dict[State, dict[int, float]] = {} if rows is None else rows

    def __len__(self) -> int:
        return len(self._rows)

    def row(self, state: State, feasible: list[int]) -> dict[int, float]:
        """The (mutable) row of `state`, created with zeros over `feasible` if unseen."""
        row = self._rows.get(state)
        if row is None:
            row = dict.fromkeys(feasible, 0.0)
            self._rows[state] = row
        return row

    def value(self, state: State, action: int) -> float:
        """Q(state, action); 0 where unvisited."""
        return self._rows.get(state, {}).get(action, 0.0)

    def best(self, state: State, feasible: list[int]) -> tuple[int, float]:
        """The greedy action over `feasible` (lowest index on ties) and its value."""
        row = self._rows.get(state, {})
        action = max(feasible, key=lambda a: row.get(a, 0.0))
        return action, row.get(action, 0.0)

    def greedy_actions(self, problem: SequencingProblem) -> list[int]:
        """The action indices of the greedy plan from the initial state."""
        state, actions = problem.initial_state(), []
        while not problem.is_terminal(state):
            action, _ = self.best(state, problem.feasible_actions(state))
            actions.append(action)
            state = problem.next_state(state, action)
        return actions

    def greedy_plan(self, problem: SequencingProblem) -> Plan:
        """The greedy plan from the initial state, with its (undiscounted) cost."""
        return plan_from_actions(problem, self.greedy_actions(problem))

    def save(self, path: str | Path, problem: SequencingProblem) -> None:
        """Write the table to an .npz file atomically (temporary file, then rename).

        The problem's block and slot ids are stored so `load` can refuse a different problem.
        """
        path = Path(path)
        states = list(self._rows)
        if any(s.filled >= 1 << 63 or s.used >= 1 << 63 for s in states):
            raise PlanningError("a Q-table over more than 63 slots or blocks cannot be saved")
        sizes = [len(self._rows[s]) for s in states]
        arrays = {
            "format": np.array(_FORMAT),
            "blocks": np.array(problem.blocks, dtype=str),
            "slots": np.array(problem.slots, dtype=str),
            "states": np.array(states, dtype=np.int64).reshape(-1, 3),
            "offsets": np.cumsum([0, *sizes], dtype=np.int64),
            "actions": np.array([a for s in states for a in self._rows[s]], dtype=np.int64),
            "values": np.array([v for s in states for v in self._rows[s].values()], dtype=float),
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez_compressed(handle, **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def load(cls, path: str | Path, problem: SequencingProblem) -> QTable:
        """Read a table written by `save` for a problem with the same block and slot ids.

        Raises:
            PlanningError: one line naming the file: it is missing, a folder or a pipe, not
                a Q-table, damaged, or for other ids.
        """
        name = show_path(path)
        arrays = _read_npz(path, name)
        if tuple(arrays["blocks"]) != problem.blocks or tuple(arrays["slots"]) != problem.slots:
            raise PlanningError(
                f"Q-table {name} was trained for other blocks or slots; retrain it for this problem"
            )
        rows: dict[State, dict[int, float]] = {}
        offsets, actions, values = arrays["offsets"], arrays["actions"], arrays["values"]
        for i, (filled, used, location) in enumerate(arrays["states"].tolist()):
            lo, hi = offsets[i], offsets[i + 1]
            rows[State(filled, used, location)] = dict(
                zip(actions[lo:hi].tolist(), values[lo:hi].tolist(), strict=True)
            )
        return cls(rows)


def _read_npz(path: str | Path, name: str) -> dict[str, np.ndarray]:
    """The arrays of a Q-table file, checked for the layout `QTable.save` writes."""
    try:
        data = read_input_file(path, "Q-table", PlanningError, MAX_QTABLE_BYTES)
    except PlanningError as exc:
        raise PlanningError(f"cannot read Q-table {exc}") from None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, AttributeError, zipfile.BadZipFile) as exc:
        # AttributeError: a plain .npy holds one array, not an archive
        raise PlanningError(f"cannot read Q-table {name}: {quote(str(exc))}") from None
    problem = _layout_problem(arrays)
    if problem is not None:
        raise PlanningError(f"{name} is not an assemblyrl Q-table ({problem})")
    return arrays


def _layout_problem(arrays: dict[str, np.ndarray]) -> str | None:
    """What keeps `arrays` from being a table `QTable.save` wrote (None if nothing)."""
    missing = [k for k in _ARRAYS if k not in arrays]
    if missing:
        return f"no {', '.join(missing)} array"
    if str(arrays["format"]) != _FORMAT:
        return f"format {quote(str(arrays['format']))}, expected {_FORMAT}"
    if any(arrays[k].ndim != 1 or arrays[k].dtype.kind != "U" for k in ("blocks", "slots")):
        return "block or slot ids that are not lists of names"
    states, offsets = arrays["states"], arrays["offsets"]
    actions, values = arrays["actions"], arrays["values"]
    integral = all(np.issubdtype(a.dtype, np.integer) for a in (states, offsets, actions))
    if not integral or not np.issubdtype(values.dtype, np.floating):
        return "arrays of the wrong type"
    if states.ndim != 2 or states.shape[1] != 3 or offsets.shape != (len(states) + 1,):
        return "arrays of the wrong shape"
    if actions.shape != values.shape or actions.ndim != 1 or (actions < 0).any():
        return "arrays of the wrong shape"
    if offsets[0] != 0 or offsets[-1] != len(actions) or (np.diff(offsets) < 0).any():
        return "row offsets out of order"
    return None
