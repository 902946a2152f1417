"""The closed loop, measured: faults recovered, what the looks cost, how often the robot's own
verdict agrees with the simulator's truth.

Every number comes from `assemblyrl run`'s own episode code (`episode.run_episode`) on the
default settings but the fixed planner (vision, the paper's detector, the Panda); the parts:

- `no_faults`: tower and wall from vision, with the closed loop and without it
  (`--no-inspect`, the paper's open loop) on the same seeds: success, mean timesteps, and
  `view_cost` = closed / open - 1, the extra time the looks at the build cost;
- `faults`: tower and wall with `--inject drop,nudge --fault-rate 0.2`: success, faults
  injected / effective / detected / recovered, extra timesteps;
- `kinds`: each fault kind alone on the tower at rate 0.2 (as many episodes);
- `sizes`: the cube staircase and the mixed-size structure from truth and from vision;
- `verdicts`: the robot's verdict against the scorer's over every placement of every run.

    python benchmarks/closed_loop.py --episodes 20 --jobs 2 --out docs/closed_loop/results.json

The episodes run as jobs of the bench's runner (`assemblyrl.experiments.bench.runner`), in
`--jobs` local processes, each kept in `--work` as it finishes: a rerun goes on where the last
one stopped, and runs again only the episodes that other code (another behaviour version) or
another version of a structure file ran.
"""

from __future__ import annotations

import argparse
import json
import statistics
from dataclasses import asdict
from pathlib import Path

from assemblyrl.experiments.bench.jobs import ClosedLoopJob, structure_inputs
from assemblyrl.experiments.bench.runner import run_script_jobs
from assemblyrl.metrics import Confusion, FaultRecord, InspectionRecord

RATE = 0.2


def _jobs(episodes: int) -> list[ClosedLoopJob]:
    jobs = []
    for structure in ("tower", "wall"):
        for seed in range(episodes):
            jobs.append(ClosedLoopJob(f"no_faults/{structure}/closed", structure, (), False, seed))
            jobs.append(ClosedLoopJob(f"no_faults/{structure}/open", structure, (), True, seed))
            faults = (("inject", ("drop", "nudge")), ("fault_rate", RATE))
            jobs.append(ClosedLoopJob(f"faults/{structure}", structure, faults, False, seed))
    for kind in ("drop", "slip", "nudge", "miss", "noise"):
        for seed in range(episodes):
            options = (("inject", (kind,)), ("fault_rate", RATE))
            jobs.append(ClosedLoopJob(f"kinds/{kind}", "tower", options, False, seed))
    for structure in ("examples/cube_stairs.yaml", "examples/mixed.yaml"):
        digest = structure_inputs(structure)
        for state in ("truth", "vision"):
            for seed in range(episodes // 2):
                name, options = f"sizes/{structure}/{state}", (("state", state),)
                jobs.append(ClosedLoopJob(name, structure, options, False, seed, digest))
    return jobs


def _group(records: list[dict], truth: bool = False) -> dict:
    """What `metrics.summarize` says of the episodes, from their JSON records (`truth`: runs
    whose looks read the simulator, whose verdicts are no evidence of the robot's own)."""
    n = len(records)
    faults = [FaultRecord(**f) for r in records for f in r["faults"]]
    verdicts = Confusion.of([InspectionRecord(**i) for r in records for i in r["inspections"]])
    return {
        "episodes": n,
        "success_rate": sum(r["success"] for r in records) / n,
        "mean_timesteps": round(statistics.fmean(r["timesteps"] for r in records), 2),
        "mean_extra_timesteps": round(statistics.fmean(r["extra_timesteps"] for r in records), 2),
        "faults_injected": len(faults),
        "faults_effective": sum(f.effective for f in faults),
        "faults_detected": sum(f.detected for f in faults),
        "faults_detected_of_effective": sum(f.detected for f in faults if f.effective),
        "faults_recovered": sum(f.recovered for f in faults),
        "verdicts": None if truth else {**asdict(verdicts), "agreement": verdicts.agreement},
        "failures": [f"seed {r['seed']}: {r['failure']}" for r in records if not r["success"]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="seeds 0.. per structure")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", help="write the JSON here too")
    parser.add_argument(
        "--work",
        type=Path,
        default=Path("runs/closed_loop"),
        help="the job store: each finished episode's record, kept for a rerun",
    )
    args = parser.parse_args()
    if args.out:  # before hours of work, not after
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.touch()
    jobs = _jobs(args.episodes)

    outcome = run_script_jobs(jobs, args.work, args.jobs, "episodes")
    groups: dict[str, list] = {}
    for job in jobs:
        groups.setdefault(job.name, []).append(outcome.result(job).record)
    report = {"episodes": args.episodes, "fault_rate": RATE}
    report["groups"] = {
        name: _group(records, name.endswith("/truth")) for name, records in sorted(groups.items())
    }
    for structure in ("tower", "wall"):
        closed = statistics.fmean(r["timesteps"] for r in groups[f"no_faults/{structure}/closed"])
        opened = statistics.fmean(r["timesteps"] for r in groups[f"no_faults/{structure}/open"])
        report[f"view_cost/{structure}"] = round(closed / opened - 1, 4)
    # the robot's own verdicts: from vision, never from runs whose looks read the simulator
    every = [
        i
        for name, records in groups.items()
        if not name.endswith("/truth")
        for r in records
        for i in r["inspections"]
    ]
    confusion = Confusion.of([InspectionRecord(**i) for i in every])
    report["verdicts"] = {**asdict(confusion), "agreement": confusion.agreement}
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
