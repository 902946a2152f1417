"""Reliability on held-out layouts: how often `assemblyrl run` builds, judged strictly.

Every episode is `assemblyrl run` on its defaults (from vision, the paper's Q-learning on the
measured costs, the stereo depth sensor's errors, 5 mm and 5 degrees at rest) on a layout
drawn from a seed no test, tuning or earlier measurement used:

- `no_faults/<robot>/<structure>`: seeds 11500.. (`--layouts`, 100 by default);
- `faults/<kind>/<structure>`: the Panda, one fault kind at rate 0.2, seeds 31000..
  (`--fault-layouts`, 50 by default); `remove` takes blocks no spare replaces, so its
  episodes cannot build: `ended_cannot_finish` counts those that end saying so;
- `sizes/<structure file>/<vision|truth>`: structures of other block sizes, the Panda, no
  faults, seeds 21000.. (`--size-layouts`, 10 by default): the cube staircase and the
  mixed-size structure the loop was developed on, and the cube columns and the bridge it was
  not; the runs whose looks read the simulator (`truth`) report no verdicts (theirs agree by
  construction, and are no evidence of the robot's own).

Each group reports its success with a Wilson 95 % interval, the seed and reason of each
failure, the robot's verdicts against the scorer's (a false alarm: its look says a block is
out of place, the scorer says it is not; `alarm_precision`: the share of its verdicts "out of
place" the scorer confirms, `alarm_recall`: the share of the blocks the scorer finds out of
place when looked at that it said were; a verdict that a block is hidden, something resting
on it, is no claim either way: `hidden_in_place`, `hidden_out_of_place`), the noticings no
fault explains, and per fault kind
the noticing's recall and precision, median time to notice and to recover
(`metrics.noticing`).

    python benchmarks/reliability.py --parts no_faults --jobs 2 \
        --out docs/benchmarks/reliability.json

The episodes run as jobs of the bench's runner, each record kept in `--work` as it ends,
with the code version that made it: a rerun goes on where the last one stopped, and runs
again what other code made.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from dataclasses import asdict
from pathlib import Path

from assemblyrl.experiments.bench.jobs import ClosedLoopJob, structure_inputs
from assemblyrl.experiments.bench.runner import code_commit, run_script_jobs
from assemblyrl.experiments.bench.tables import wilson
from assemblyrl.faults import CANNOT_FINISH, FAULT_KINDS, SYMPTOMS
from assemblyrl.metrics import (
    Confusion,
    EpisodeRecord,
    FaultRecord,
    InspectionRecord,
    Recovery,
    noticing,
)
from assemblyrl.provenance import behaviour_version

#: the first seed of each part: ranges nothing else in the repository uses. Every range run
#: before (no faults 10000-10099, 11000-11204, 11300-11304, 11400-11404; faults 30000-30011,
#: 30100-30111, 30300-30305, 30400-30403, 30500-30504, 30600-30606, 30700-30725, 30800-30849,
#: 30900-30915; sizes 20000-20011, 20500-20604, 20700-20704, 20800-20801, 20900-20901) has been
#: reported once, and what failed there studied to change the loop: none is held out any more
NO_FAULT_SEEDS = 11_500
FAULT_SEEDS = 31_000
SIZE_SEEDS = 21_000
#: structures of other block sizes: two the loop was developed on, two it was not
SIZES = (
    "examples/cube_stairs.yaml",
    "examples/mixed.yaml",
    "examples/cube_columns.yaml",
    "examples/bridge.yaml",
)
RATE = 0.2
ROBOTS = ("panda", "kinova")
STRUCTURES = ("tower", "wall")
#: `assemblyrl run`'s own planner, not the closed-loop benchmark's fixed one
DEFAULTS = (("planner", "qlearning"),)


def jobs(
    parts: set[str],
    layouts: int,
    fault_layouts: int,
    first: int = NO_FAULT_SEEDS,
    first_fault: int = FAULT_SEEDS,
    size_layouts: int = 0,
    first_size: int = SIZE_SEEDS,
) -> list[ClosedLoopJob]:
    out = []
    # seed by seed, so that a run cut short has some of every group
    if "no_faults" in parts:
        for seed in range(first, first + layouts):
            for robot in ROBOTS:
                for structure in STRUCTURES:
                    options = (*DEFAULTS, ("robot", robot))
                    name = f"no_faults/{robot}/{structure}"
                    out.append(ClosedLoopJob(name, structure, options, False, seed))
    if "faults" in parts:
        for seed in range(first_fault, first_fault + fault_layouts):
            for kind in FAULT_KINDS:
                for structure in STRUCTURES:
                    options = (*DEFAULTS, ("inject", (kind,)), ("fault_rate", RATE))
                    name = f"faults/{kind}/{structure}"
                    out.append(ClosedLoopJob(name, structure, options, False, seed))
    if "sizes" in parts:
        digests = {structure: structure_inputs(structure) for structure in SIZES}
        for seed in range(first_size, first_size + size_layouts):
            for structure, digest in digests.items():
                for state in ("vision", "truth"):
                    options = (*DEFAULTS, ("state", state))
                    name = f"sizes/{structure}/{state}"
                    out.append(ClosedLoopJob(name, structure, options, False, seed, digest))
    return out


def group(records: list[dict], truth: bool = False) -> dict:
    """A group's summary (see the module); `truth`: its looks read the simulator, so its
    verdicts are left out."""
    n = len(records)
    built = sum(r["success"] for r in records)
    seeds = [r["seed"] for r in records]
    summary = {
        "episodes": n,
        "seeds": f"{min(seeds)}-{max(seeds)}",
        "built": built,
        "success_rate": round(built / n, 4),
        "wilson_95": tuple(round(end, 4) for end in wilson(built, n)),
        "mean_timesteps": round(statistics.fmean(r["timesteps"] for r in records), 1),
        "failures": [f"seed {r['seed']}: {r['failure']}" for r in records if not r["success"]],
        "ended_cannot_finish": sum((r["failure"] or "").startswith(CANNOT_FINISH) for r in records),
    }
    removing = [r for r in records if any(_removal(f) for f in r["faults"])]
    if removing:
        # an episode a block was taken from without a spare: the right ending says it cannot
        # be finished, and counts as many blocks short as were taken away
        summary["with_a_removal"] = len(removing)
        summary["right_reason"] = sum(_right_reason(r) for r in removing)
    episodes = [_episode(r) for r in records]
    verdicts = Confusion.of([i for e in episodes for i in e.inspections])
    # a false alarm: the robot's look says a block is out of place, the scorer says it is not;
    # a miss: the look passed a block the scorer finds out of place (`Confusion`)
    summary["verdicts"] = (
        None
        if truth
        else {
            **asdict(verdicts),
            "agreement": verdicts.agreement,
            "alarm_precision": verdicts.alarm_precision,
            "alarm_recall": verdicts.alarm_recall,
        }
    )
    summary["unexplained_noticings"] = sum(len(e.unexplained) for e in episodes)
    summary["noticing"] = {kind: asdict(n) for kind, n in noticing(episodes, SYMPTOMS).items()}
    return summary


def _removal(fault: dict) -> bool:
    return fault["kind"] == "remove" and fault["effective"]


def _right_reason(record: dict) -> bool:
    """An episode ended saying it cannot be finished, short by as many blocks as were taken."""
    failure = record["failure"] or ""
    if not failure.startswith(CANNOT_FINISH):
        return False
    short = sum(int(n) for n in re.findall(r"(\d+) of size", failure.split(";")[0]))
    return short == sum(_removal(f) for f in record["faults"])


def _episode(record: dict) -> EpisodeRecord:
    """The parts of an episode's JSON record `metrics.noticing` reads."""
    return EpisodeRecord(
        seed=record["seed"],
        success=record["success"],
        timesteps=record["timesteps"],
        dt=0.0,
        order=(),
        steps=(),
        blocks=(),
        inspections=tuple(InspectionRecord(**i) for i in record["inspections"]),
        faults=tuple(FaultRecord(**f) for f in record["faults"]),
        unexplained=tuple(Recovery(**u) for u in record.get("unexplained", ())),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts", default="no_faults,faults,sizes", help="no_faults, faults, sizes"
    )
    parser.add_argument("--layouts", type=int, default=100, help="per robot and structure")
    parser.add_argument("--fault-layouts", type=int, default=50, help="per kind and structure")
    parser.add_argument("--seed", type=int, default=NO_FAULT_SEEDS, help="first no-fault seed")
    parser.add_argument("--fault-seed", type=int, default=FAULT_SEEDS, help="first fault seed")
    parser.add_argument("--size-layouts", type=int, default=10, help="per structure and state")
    parser.add_argument("--size-seed", type=int, default=SIZE_SEEDS, help="first sizes seed")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--out", type=Path, help="write the JSON here too")
    parser.add_argument("--work", type=Path, default=Path("runs/reliability"), help="job store")
    args = parser.parse_args()
    parts = {p.strip() for p in args.parts.split(",") if p.strip()}
    unknown = parts - {"no_faults", "faults", "sizes"}
    if unknown:
        parser.error(f"unknown part(s): {', '.join(sorted(unknown))}")
    if args.out:  # before hours of work, not after
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.touch()
    todo = jobs(
        parts,
        args.layouts,
        args.fault_layouts,
        args.seed,
        args.fault_seed,
        args.size_layouts,
        args.size_seed,
    )
    outcome = run_script_jobs(todo, args.work, args.jobs, "episodes")
    groups: dict[str, list] = {}
    for job in todo:
        groups.setdefault(job.name, []).append(outcome.result(job).record)
    report = {
        "what": "assemblyrl run's defaults (vision, qlearning, measured costs, stereo depth, "
        "5 mm / 5 deg at rest) on held-out layouts",
        "command": "python benchmarks/reliability.py " + " ".join(sys.argv[1:]),
        "commit": code_commit(),
        "behaviour_version": behaviour_version(),
        "fault_rate": RATE,
        "groups": {
            name: group(records, name.endswith("/truth"))
            for name, records in sorted(groups.items())
        },
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
