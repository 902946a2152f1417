"""Planner speed: exact dynamic programming vs tabular Q-learning on the project's walls.

The walls are the built-in `wall:LxC` structures (`get_builtin`: L courses of C, C - 1, C, ...
blocks, C in the bottom one), and the problem is built from them as the pipeline builds it
(`build_problem`: slots in bottom-up order, predecessors from the structure, one block B1..Bn
per slot, a block fitting the slots of its own BlockSpec). The cost is the synthetic
`GeometricCost` (straight-line travel at 0.25 m/s plus 1 s of grasp and release, in 25 Hz
timesteps) from the Panda's home tool position, over the slots' world positions (structure
slot + the default `CellLayout` build origin), with the loose blocks scattered uniformly over
the layout's pick area by `scatter_blocks`.

For each wall the exact planner reports its reachable states and seconds (or the state cap it
hit), and Q-learning the episodes and seconds until its greedy plan reaches the optimum
(gamma 1) or its own discounted optimum (gamma 0.95, whose total-cost gap is reported too),
within a time budget. Walls are run from small to large and a method that fails its budget is
skipped on larger walls, so the run stops where each method stops being practical. These walls
have 2C - 1, 3C - 1, 4C - 2, 5C - 2, ... blocks, so 12 and 16 blocks occur only as single-course
walls (1x12, 1x16) with no precedence at all; the default walls have 8, 10, 11, 13, 14 (two
shapes), 15 and 17.

Usage: python benchmarks/planner_speed.py [--json] [--walls 3x3,4x3] [--seeds 1] [--budget-s 30]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from assemblyrl.episode import block_ids
from assemblyrl.pipeline import build_problem
from assemblyrl.planning import (
    GreedyPlanner,
    PlanningError,
    QLearningPlanner,
    SequencingProblem,
    solve,
)
from assemblyrl.planning.costs import GeometricCost
from assemblyrl.planning.synthetic import scatter_blocks
from assemblyrl.sim.world import CellLayout
from assemblyrl.structures import get_builtin
from assemblyrl.types import BlockPose, Pose

#: The Panda's tool position at its home joint angles in the default cell (what the pipeline
#: reads from `cell.controller.tool_pose()` before planning), metres.
HOME_POSITION = (0.0384, 0.0, 0.1974)
DEFAULT_WALLS = "3x3,4x3,3x4,5x3,4x4,3x5,6x3,3x6"
GAMMAS = (0.95, 1.0)
#: Unchanged greedy episodes at the epsilon floor that end a Q-learning run.
PATIENCE = 500
NOTES = [
    "walls are get_builtin('wall:LxC'): L courses of C, C-1, C, ... blocks",
    "wall:LxC has ceil(L/2)*C + floor(L/2)*(C-1) blocks (2C-1, 3C-1, 4C-2, 5C-2, 6C-3, ...): "
    "12 and 16 blocks occur only as single-course walls (wall:1x12, wall:1x16), which have no "
    "precedence constraints, so the defaults bracket 12-16 with 11, 13, 14 (4x4 and 3x5), "
    "15 and 17",
    "problem as assemblyrl.pipeline.build_problem makes it; GeometricCost from the Panda home "
    "tool position to CellLayout().slot_pose(slot) positions, blocks scattered uniformly in "
    "CellLayout's pick area (pick_center +- pick_size/2)",
    "a method that misses its state cap or time budget on a wall is not run on larger ones",
]


def wall_size(layers: int, bottom: int) -> int:
    """Number of blocks of the built-in `wall:LxC`."""
    return len(get_builtin(f"wall:{layers}x{bottom}").slots)


def wall_problem(layers: int, bottom: int, seed: int) -> SequencingProblem:
    """The built-in `wall:LxC` as the pipeline poses it, blocks scattered by `seed`."""
    structure = get_builtin(f"wall:{layers}x{bottom}")
    layout = CellLayout()
    places = {s.id: layout.slot_pose(s).position for s in structure.slots}
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    specs = block_ids(structure)
    picks = scatter_blocks(
        [b for b, _ in specs],
        seed,
        low=(cx - sx / 2, cy - sy / 2),
        high=(cx + sx / 2, cy + sy / 2),
        z=structure.slots[0].block.size[2] / 2,
    )
    blocks = [BlockPose(b, Pose(*picks[b], 0.0), spec) for b, spec in specs]
    return build_problem(structure, blocks, GeometricCost(HOME_POSITION, picks, places))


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
    for layers, bottom in sorted(walls, key=lambda w: wall_size(*w)):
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
        "notes": NOTES,
        "results": rows,
    }
    print(json.dumps(report) if args.json else json.dumps({"impractical_from": stopped}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
