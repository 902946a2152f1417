"""Planner speed: exact dynamic programming vs tabular Q-learning on parametric walls.

Walls have courses of C, C - 1, C, ... blocks (`LxC`: L courses, C in the bottom one), slot x
at (i - (n - 1) / 2) * 0.08 within a course of n, and a slot rests on the slots of the course
below whose x differs by less than 0.08. The loose blocks are interchangeable and scattered at
random; the cost is `GeometricCost` (straight-line travel at 0.25 m/s plus 1 s of grasp and
release, in 25 Hz timesteps).

For each wall the exact planner reports its reachable states and seconds (or the state cap it
hit), and Q-learning the episodes and seconds until its greedy plan reaches the optimum
(gamma 1) or its own discounted optimum (gamma 0.95, whose total-cost gap is reported too),
within a time budget. Walls are run from small to large and a method that fails its budget is
skipped on larger walls, so the run stops where each method stops being practical. Such walls
have 2C - 1, 3C - 1, 4C - 2, ... blocks, so 12 and 16 do not occur; the default walls have
8, 10, 11, 13, 14, 15 and 17.

Usage: python benchmarks/planner_speed.py [--json] [--walls 3x3,4x3] [--seeds 1] [--budget-s 30]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from assemblyrl.planning import (
    GreedyPlanner,
    PlanningError,
    QLearningPlanner,
    SequencingProblem,
    solve,
)
from assemblyrl.planning.synthetic import GeometricCost, scatter_blocks

PITCH = 0.08
BLOCK_HEIGHT = 0.015
WALL_ORIGIN = (0.40, 0.15, 0.0)
HOME_POSITION = (0.30, 0.0, 0.30)
DEFAULT_WALLS = "3x3,4x3,3x4,5x3,4x4,6x3,3x6"
GAMMAS = (0.95, 1.0)
#: Unchanged greedy episodes at the epsilon floor that end a Q-learning run.
PATIENCE = 500


def wall_slots(layers: int, bottom: int) -> tuple[dict[str, tuple], dict[str, list[str]]]:
    """Slot positions and predecessors of an `LxC` wall, bottom-up."""
    positions: dict[str, tuple] = {}
    predecessors: dict[str, list[str]] = {}
    below: list[tuple[str, float]] = []
    for course in range(layers):
        n = bottom if course % 2 == 0 else bottom - 1
        current = []
        for i in range(n):
            slot, x = f"C{course + 1}-{i + 1}", (i - (n - 1) / 2) * PITCH
            z = WALL_ORIGIN[2] + BLOCK_HEIGHT * (course + 0.5)
            positions[slot] = (WALL_ORIGIN[0] + x, WALL_ORIGIN[1], z)
            predecessors[slot] = [s for s, bx in below if abs(bx - x) < PITCH - 1e-9]
            current.append((slot, x))
        below = current
    return positions, predecessors


def wall_problem(layers: int, bottom: int, seed: int) -> SequencingProblem:
    """A wall with as many interchangeable blocks as slots, scattered by `seed`."""
    positions, predecessors = wall_slots(layers, bottom)
    blocks = [f"b{i}" for i in range(len(positions))]
    cost = GeometricCost(HOME_POSITION, scatter_blocks(blocks, seed), positions)
    return SequencingProblem.build(list(positions), predecessors, blocks, None, cost)


def bench_exact(problem: SequencingProblem, gamma: float, max_states: int) -> dict:
    """Seconds and states of the exact planner, or the cap it hit."""
    start = time.perf_counter()
    try:
        solution = solve(problem, gamma=gamma, max_states=max_states)
    except PlanningError:
        return {"solved": False, "states": f">{max_states}", "seconds": _since(start)}
    return {
        "solved": True,
        "states": solution.states,
        "seconds": _since(start),
        "cost": solution.plan.cost,
        "cost_queries": problem.cost_queries,
    }


def bench_qlearning(
    problem: SequencingProblem, gamma: float, target: float, budget_s: float, seed: int
) -> dict:
    """When the greedy plan first costs at most `target`, and when it stays there.

    Training stops after `PATIENCE` unchanged episodes at the epsilon floor, or at an episode
    cap that a short probe run sizes to `budget_s`.
    """
    probe_episodes = 300
    start = time.perf_counter()
    QLearningPlanner(episodes=probe_episodes, gamma=gamma).train(problem, seed)
    per_episode = (time.perf_counter() - start) / probe_episodes
    cap = max(probe_episodes, int(budget_s / per_episode))
    planner = QLearningPlanner(episodes=cap, gamma=gamma, patience=PATIENCE)
    start = time.perf_counter()
    result = planner.train(problem, seed)
    seconds = time.perf_counter() - start
    hits = np.asarray(result.log.greedy_cost) <= target + 1e-9
    reached = bool(hits[-1])
    stable_from = int(len(hits) - np.argmin(hits[::-1])) if not hits.all() else 0
    return {
        "reached": reached,
        "stop_reason": result.log.stop_reason,
        "episodes": result.log.episodes,
        "episode_cap": cap,
        "seconds": round(seconds, 3),
        "first_hit_episode": int(np.argmax(hits)) + 1 if hits.any() else None,
        "converged_episode": stable_from + 1 if reached else None,
        "converged_seconds": round(seconds * (stable_from + 1) / len(hits), 3) if reached else None,
        "final_cost": result.plan.cost,
        "table_states": len(result.table),
    }


def bench_wall(layers: int, bottom: int, seed: int, args: argparse.Namespace, skip: set) -> dict:
    """Every measurement on one wall and seed; methods in `skip` are not run."""
    problem = wall_problem(layers, bottom, seed)
    row: dict = {"wall": f"{layers}x{bottom}", "slots": len(problem.slots), "seed": seed}
    row["greedy_cost"] = GreedyPlanner().plan(problem).cost
    optimum = None
    if "exact" not in skip:
        row["exact"] = bench_exact(problem, 1.0, args.max_states)
        optimum = row["exact"].get("cost")
    for gamma in GAMMAS:
        key = f"qlearning_gamma_{gamma:g}"
        if key in skip or optimum is None:
            continue
        target = optimum if gamma == 1.0 else solve(problem, gamma, args.max_states).plan.cost
        run = bench_qlearning(problem, gamma, target, args.budget_s, seed)
        run["target_cost"] = target
        run["target_gap_pct"] = 100 * (target - optimum) / optimum
        run["final_gap_pct"] = 100 * (run["final_cost"] - optimum) / optimum
        row[key] = run
    return row


def failed_methods(row: dict) -> set[str]:
    """Methods that missed their cap or budget on this row."""
    failed = {"exact"} if not row.get("exact", {}).get("solved", True) else set()
    failed |= {k for k, v in row.items() if k.startswith("qlearning") and not v["reached"]}
    return failed


def _since(start: float) -> float:
    return round(time.perf_counter() - start, 3)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--walls", default=DEFAULT_WALLS, help="comma-separated LxC walls")
    parser.add_argument("--seeds", type=int, default=1, help="block scatters per wall")
    parser.add_argument("--budget-s", type=float, default=30.0, help="seconds per Q-learning run")
    parser.add_argument("--max-states", type=int, default=1_000_000, help="exact planner cap")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    walls = [tuple(int(v) for v in w.split("x")) for w in args.walls.split(",")]
    rows, skip, stopped = [], set(), {}
    for layers, bottom in sorted(walls, key=lambda w: len(wall_slots(*w)[0])):
        for seed in range(args.seeds):
            row = bench_wall(layers, bottom, seed, args, skip)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr if args.json else sys.stdout, flush=True)
            for method in failed_methods(row) - skip:
                stopped[method] = row["wall"]
        skip |= set(stopped)
    report = {
        "benchmark": "planner_speed",
        "cost": "GeometricCost: 0.25 m/s straight lines + 1 s overhead, 25 Hz timesteps",
        "budget_s": args.budget_s,
        "max_states": args.max_states,
        "impractical_from": stopped,
        "results": rows,
    }
    print(json.dumps(report) if args.json else json.dumps({"impractical_from": stopped}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
