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

With `--scale`, it measures instead how planning scales to 50 blocks: towers, offset walls and
pyramids of 6 to 50 blocks, each planner's seconds and cost (greedy, fixed, the exact DP while
it stays under its state cap, and `certified` with 60 s up to 20 blocks and 120 s above), each
cost's gap to the best proven lower bound, and a plot of both against the block count.

Usage: python benchmarks/planner_speed.py [--json] [--walls 3x3,4x3] [--seeds 1] [--budget-s 30]
       python benchmarks/planner_speed.py --scale [--out F.json] [--plot F.png] [--seeds 1]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from assemblyrl.planning import (
    FixedPlanner,
    GreedyPlanner,
    PlanningError,
    QLearningPlanner,
    SequencingProblem,
    certify,
    solve,
)
from assemblyrl.planning.synthetic import scene_problem
from assemblyrl.structures import get_builtin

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
    return scene_problem(f"wall:{layers}x{bottom}", seed)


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
    parser.add_argument("--scale", action="store_true", help="planners from 6 to 50 blocks")
    parser.add_argument("--out", help="--scale: write the JSON report here too")
    parser.add_argument("--plot", help="--scale: write the plot here (PNG)")
    return parser.parse_args(argv)


#: --scale: (family, built-in) from 6 to 50 blocks
SCALE_STRUCTURES = [
    ("tower", "tower:3"),
    ("tower", "tower:5"),
    ("tower", "tower:7"),
    ("tower", "tower:10"),
    ("tower", "tower:15"),
    ("tower", "tower:25"),
    ("wall", "wall:3x3"),
    ("wall", "wall:3x5"),
    ("wall", "wall:5x4"),
    ("wall", "wall:3x7"),
    ("wall", "wall:4x8"),
    ("wall", "wall:4x13"),
    ("pyramid", "pyramid:3"),
    ("pyramid", "pyramid:4"),
    ("pyramid", "pyramid:5"),
    ("pyramid", "pyramid:6"),
    ("pyramid", "pyramid:9"),
]
#: the exact DP is tried up to this many blocks (it passes its cap soon after)
EXACT_UP_TO = 14


def _timed(planner, problem: SequencingProblem) -> tuple[object, float]:
    start = time.perf_counter()
    return planner.plan(problem), _since(start)


def bench_scale(name: str, family: str, seed: int, max_states: int) -> dict:
    """Every planner on one structure: seconds, cost, and gap to the best lower bound."""
    problem = scene_problem(name, seed)
    n = len(problem.slots)
    row: dict = {"structure": name, "family": family, "blocks": n, "seed": seed}
    limit = 60.0 if n <= 20 else 120.0
    start = time.perf_counter()
    certificate = certify(problem, time_limit=limit)
    row["certified"] = {
        "seconds": _since(start),
        "time_limit_s": limit,
        "cost": certificate.plan.cost,
        "lower_bound": certificate.lower_bound,
        "proven_optimal": certificate.proven_optimal,
        "rounds": certificate.rounds,
    }
    bound = certificate.lower_bound
    for label, planner in (("greedy", GreedyPlanner()), ("fixed", FixedPlanner())):
        plan, seconds = _timed(planner, problem)
        row[label] = {"seconds": seconds, "cost": plan.cost}
    if n <= EXACT_UP_TO:
        row["exact"] = bench_exact(problem, 1.0, max_states)
        if row["exact"]["solved"]:
            bound = max(bound, row["exact"]["cost"])
    row["best_lower_bound"] = bound
    for label in ("certified", "greedy", "fixed", "exact"):
        if "cost" in row.get(label, {}):
            row[label]["gap_pct"] = round(100 * (row[label]["cost"] - bound) / bound, 4)
    return row


def plot_scale(rows: list[dict], path: str) -> None:
    """Planner seconds and gap to the best bound against the block count, per family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_time, ax_gap) = plt.subplots(1, 2, figsize=(10, 4))
    markers = {"tower": "o", "wall": "s", "pyramid": "^"}
    colours = {"certified": "tab:blue", "greedy": "tab:orange", "fixed": "tab:gray"}
    for planner, colour in colours.items():
        for family, marker in markers.items():
            points = sorted((r["blocks"], r[planner]) for r in rows if r["family"] == family)
            if not points:
                continue
            x = [b for b, _ in points]
            style = {"marker": marker, "color": colour, "linewidth": 1}
            gaps = [p["gap_pct"] for _, p in points]
            ax_gap.plot(x, gaps, label=f"{planner} ({family})", **style)
            if planner == "certified":
                ax_time.plot(x, [p["seconds"] for _, p in points], label=family, **style)
    ax_time.set(
        xlabel="blocks",
        ylabel="certified planner seconds",
        yscale="log",
        title="time to proof (or to the time limit)",
    )
    ax_gap.set(
        xlabel="blocks",
        ylabel="% above the best proven lower bound",
        title="cost gap to the lower bound",
    )
    ax_time.legend(fontsize=7)
    ax_gap.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main_scale(args: argparse.Namespace) -> int:
    rows = []
    for family, name in SCALE_STRUCTURES:
        for seed in range(args.seeds):
            row = bench_scale(name, family, seed, args.max_states)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    report = {
        "benchmark": "planner_speed --scale",
        "cost": "GeometricCost: 0.25 m/s straight lines + 1 s overhead, 25 Hz timesteps",
        "machine": f"{os.cpu_count()} cores",
        "results": rows,
    }
    text = json.dumps(report, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.plot:
        plot_scale(rows, args.plot)
    print(text if args.json else json.dumps({"structures": len(rows)}))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.scale:
        return main_scale(args)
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
