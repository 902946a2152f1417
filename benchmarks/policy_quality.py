"""Policy quality: the neural sequencing policy zero-shot on structures larger than any it saw.

The policy (`--policy FILE`, default: the one shipped with assemblyrl) was trained on built-in
towers, walls and pyramids of at most 12 blocks (`experiments/policy.py: TRAIN_STRUCTURES`).
Here it plans built-ins of 20 to 30 blocks, several random layouts each, posed as the pipeline
poses them (`build_problem`, one block per slot scattered over the default cell's pick area,
`GeometricCost` from the Panda's home position, as `planner_speed.py --scale`). Each problem
gets the certified planner (`CertifiedPlanner(time_limit=60)`: its plan, and its proven lower
bound), the greedy planner and the policy planner (its default decoding, the argmax rollout plus
sampled ones, and the argmax rollout alone); every cost's gap is given to the certified plan's
cost, with the policy's planning seconds (the cost table included, the policy file loaded
before timing).

Usage: python benchmarks/policy_quality.py [--out docs/planning/policy.json] [--seeds 3]
       [--policy FILE] [--structures wall:4x6,tower:12]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

from assemblyrl.experiments.policy import MAX_TRAIN_BLOCKS
from assemblyrl.planning import CertifiedPlanner, GreedyPlanner
from assemblyrl.planning.policy import DEFAULT_SAMPLES, PolicyPlanner, load_policy
from assemblyrl.planning.synthetic import scene_problem

#: built-ins of 20-30 blocks: tower:N has 2N, wall:LxC ceil(L/2)C + floor(L/2)(C-1), pyramid:N
#: N(N+1)/2
STRUCTURES = (
    "tower:10",
    "tower:12",
    "tower:15",
    "wall:4x6",
    "wall:3x8",
    "wall:5x5",
    "wall:3x9",
    "pyramid:6",
    "pyramid:7",
)
#: layouts are seeds from here on (training draws its own from the learner's generator)
FIRST_SEED = 200


def gap(cost: float, reference: float) -> float:
    """Percent above the reference cost."""
    return round(100 * (cost - reference) / reference, 4)


def bench(name: str, seed: int, policy: Path | None) -> dict:
    """Certified, greedy and policy plans of one structure and layout."""
    problem = scene_problem(name, seed)
    n = len(problem.slots)
    if n <= MAX_TRAIN_BLOCKS:
        raise SystemExit(f"{name} has {n} blocks: no larger than the training structures")
    start = time.perf_counter()
    certified = CertifiedPlanner(time_limit=60.0).plan(problem)
    row = {"structure": name, "blocks": n, "seed": seed}
    row["certified"] = {
        "cost": certified.cost,
        "lower_bound": certified.lower_bound,
        "proven_optimal": certified.proven_optimal,
        "seconds": round(time.perf_counter() - start, 3),
    }
    reference = certified.cost
    greedy = GreedyPlanner().plan(problem)
    row["greedy"] = {"cost": greedy.cost, "gap_pct": gap(greedy.cost, reference)}
    for label, samples in (("policy", DEFAULT_SAMPLES), ("policy_argmax", 0)):
        # a fresh problem: its cost cache must not hold what the planners above asked
        fresh = scene_problem(name, seed)
        start = time.perf_counter()
        plan = PolicyPlanner(policy, samples).plan(fresh, seed)
        seconds = time.perf_counter() - start
        row[label] = {
            "cost": plan.cost,
            "gap_pct": gap(plan.cost, reference),
            "seconds": round(seconds, 4),
            "samples": samples,
        }
    return row


def summary(rows: list[dict]) -> dict:
    """Mean and worst gaps of each planner, and the policy's slowest plan."""
    out = {}
    for label in ("greedy", "policy", "policy_argmax"):
        gaps = [r[label]["gap_pct"] for r in rows]
        out[label] = {"mean_gap_pct": round(statistics.mean(gaps), 4), "max_gap_pct": max(gaps)}
    for label in ("policy", "policy_argmax"):
        times = [r[label]["seconds"] for r in rows]
        out[label]["mean_seconds"] = round(statistics.mean(times), 4)
        out[label]["max_seconds"] = max(times)
    out["certified_proven_optimal"] = sum(bool(r["certified"]["proven_optimal"]) for r in rows)
    out["problems"] = len(rows)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the JSON report here too")
    parser.add_argument("--seeds", type=int, default=3, help="layouts per structure")
    parser.add_argument("--policy", type=Path, help="policy file (default: the shipped one)")
    parser.add_argument("--structures", default=",".join(STRUCTURES), help="comma-separated")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    load_policy(args.policy)
    rows = []
    for name in args.structures.split(","):
        for seed in range(FIRST_SEED, FIRST_SEED + args.seeds):
            rows.append(bench(name, seed, args.policy))
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    report = {
        "benchmark": "policy_quality",
        "policy": str(args.policy or "shipped (planning/models/policy.pt)"),
        "cost": "GeometricCost: 0.25 m/s straight lines + 1 s overhead, 25 Hz timesteps",
        "reference": "CertifiedPlanner(time_limit=60) plan cost; gaps in percent above it",
        "machine": f"{os.cpu_count()} cores, torch 1 thread",
        "summary": summary(rows),
        "results": rows,
    }
    text = json.dumps(report, indent=1)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    print(json.dumps(report["summary"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
