"""Certified plans for every built-in tower and wall of up to 20 blocks the Panda can build, as
a user gets them: one `assemblyrl plan --structure S --planner certified --cost learned --json`
call each (the structure fed in batches where its blocks do not fit the default pick area; the
exact DP is each batch's reference). Walls too wide for the Panda's reach are left out (the
command refuses them).

Usage: python benchmarks/plan_sweep.py [--out docs/planning/plan_sweep.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from assemblyrl.errors import StructureError
from assemblyrl.sim.robots import ARMS
from assemblyrl.structures import get_builtin, validate
from assemblyrl.workcell import CellLayout

MAX_BLOCKS = 20
COMMAND = ["plan", "--planner", "certified", "--cost", "learned", "--json"]


def structures() -> list[str]:
    """tower:1..10 and every wall:LxC of at most `MAX_BLOCKS` blocks within the Panda's reach."""
    model = ARMS["panda"].model()
    names = [f"tower:{n}" for n in range(1, MAX_BLOCKS // 2 + 1)]
    for courses in range(1, 7):
        for bottom in range(2, MAX_BLOCKS + 1):
            try:  # some shapes cannot stand (a third course on two blocks), some are too wide
                structure = get_builtin(f"wall:{courses}x{bottom}")
                if len(structure.slots) > MAX_BLOCKS:
                    continue
                validate(structure, model.reach, CellLayout().build_origin, model.hand())
            except StructureError:
                continue
            names.append(f"wall:{courses}x{bottom}")
    return names


def plan(name: str) -> dict:
    began = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *COMMAND, "--structure", name],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        return {"structure": name, "error": done.stderr.strip()}
    report = json.loads(done.stdout)
    optimum = report["optimal_cost_timesteps"]
    return {
        "structure": name,
        "blocks": len(report["order"]),
        "batches": [len(b["slots"]) for b in report["batches"]],
        "cost_timesteps": report["cost_timesteps"],
        "lower_bound_timesteps": report["lower_bound_timesteps"],
        "proven_optimal": report["proven_optimal"],
        "optimal_cost_timesteps": optimum,
        "matches_dp": optimum is not None and abs(report["cost_timesteps"] - optimum) < 1e-6,
        "plan_seconds": report["seconds"],
        "command_seconds": round(time.perf_counter() - began, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the JSON here too")
    args = parser.parse_args()
    rows = []
    for name in structures():
        rows.append(plan(name))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    done = [r for r in rows if "error" not in r]
    result = {
        "command": "assemblyrl " + " ".join(COMMAND) + " --structure S",
        "structures": len(rows),
        "errors": len(rows) - len(done),
        "all_proven_optimal": all(r["proven_optimal"] for r in done),
        "all_match_dp": all(r["matches_dp"] for r in done),
        "max_plan_seconds": max(r["plan_seconds"] for r in done),
        "rows": rows,
    }
    text = json.dumps(result, indent=1)
    if args.out is not None:
        args.out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
