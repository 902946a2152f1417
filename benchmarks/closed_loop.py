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
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

from assemblyrl.episode import run_episode
from assemblyrl.experiments.runs import RunRequest, build_config
from assemblyrl.metrics import Confusion, summarize

RATE = 0.2


def _request(structure: str, **options) -> RunRequest:
    # the fixed planner: the same plan with and without the looks, so the view cost is theirs
    return RunRequest(structure=structure, planner="fixed", **options)


def _episode(job: tuple) -> dict:
    name, structure, options, open_loop, seed = job
    config = build_config(_request(structure, **options))
    if open_loop:
        config = replace(config, inspect=False)
    record = run_episode(config, seed)
    return {"name": name, "record": record}


def _jobs(episodes: int) -> list[tuple]:
    jobs = []
    for structure in ("tower", "wall"):
        for seed in range(episodes):
            jobs.append((f"no_faults/{structure}/closed", structure, {}, False, seed))
            jobs.append((f"no_faults/{structure}/open", structure, {}, True, seed))
            faults = {"inject": ("drop", "nudge"), "fault_rate": RATE}
            jobs.append((f"faults/{structure}", structure, faults, False, seed))
    for kind in ("drop", "slip", "nudge", "miss", "noise"):
        for seed in range(episodes):
            options = {"inject": (kind,), "fault_rate": RATE}
            jobs.append((f"kinds/{kind}", "tower", options, False, seed))
    for structure in ("examples/cube_stairs.yaml", "examples/mixed.yaml"):
        for state in ("truth", "vision"):
            for seed in range(episodes // 2):
                jobs.append(
                    (f"sizes/{structure}/{state}", structure, {"state": state}, False, seed)
                )
    return jobs


def _group(records) -> dict:
    summary = summarize(records)
    return {
        "episodes": summary.episodes,
        "success_rate": summary.success_rate,
        "mean_timesteps": round(summary.mean_timesteps, 2),
        "mean_extra_timesteps": round(summary.mean_extra_timesteps, 2),
        "faults_injected": summary.faults_injected,
        "faults_effective": summary.faults_effective,
        "faults_detected": summary.faults_detected,
        "faults_detected_of_effective": sum(
            f.detected for r in records for f in r.faults if f.effective
        ),
        "faults_recovered": summary.faults_recovered,
        "verdicts": {**asdict(summary.verdicts), "agreement": summary.verdicts.agreement},
        "failures": [f"seed {r.seed}: {r.failure}" for r in records if not r.success],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="seeds 0.. per structure")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", help="write the JSON here too")
    args = parser.parse_args()
    if args.out:  # before hours of work, not after
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.touch()
    jobs = _jobs(args.episodes)
    done = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for item in pool.map(_episode, jobs):
            done.append(item)
            print(f"{len(done)}/{len(jobs)} {item['name']}", file=sys.stderr, flush=True)
    groups: dict[str, list] = {}
    for item in done:
        groups.setdefault(item["name"], []).append(item["record"])
    report = {"episodes": args.episodes, "fault_rate": RATE}
    report["groups"] = {name: _group(records) for name, records in sorted(groups.items())}
    for structure in ("tower", "wall"):
        closed = statistics.fmean(r.timesteps for r in groups[f"no_faults/{structure}/closed"])
        opened = statistics.fmean(r.timesteps for r in groups[f"no_faults/{structure}/open"])
        report[f"view_cost/{structure}"] = round(closed / opened - 1, 4)
    every = [i for records in groups.values() for r in records for i in r.inspections]
    confusion = Confusion.of(every)
    report["verdicts"] = {**asdict(confusion), "agreement": confusion.agreement}
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
