"""The measured comparison of the low-level HER baselines (issue 10): every algorithm on the
tower and the wall, `--jobs` runs side by side, each resumable.

    python benchmarks/baselines.py --timesteps 150000 --eval-episodes 50 --jobs 2

Each run is the bench's baseline job (`assemblyrl.experiments.bench.jobs.BaselineJob`: what
`assemblyrl baseline --algo A --structure S --timesteps N --eval-episodes K --seed 0` does,
on one torch thread), run by the bench's runner in `--jobs` local processes and kept in the
job store `--work`: a finished run is not run again (unless other code, another behaviour
version, made it), and an interrupted one goes on from its last checkpoint in
`--work/work/<job>/`. Each run's report, learning curve (CSV and PNG) and the GIF of its first
held-out layout go to `docs/baselines/`, with `summary.json` (every report, and the machine)
and `comparison.png` (the training curves side by side).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
from pathlib import Path

from assemblyrl.experiments.bench.jobs import BaselineJob
from assemblyrl.experiments.bench.runner import run_script_jobs, work_folder

ALGOS = ("ddpg", "td3", "sac", "tqc")
STRUCTURES = ("tower", "wall")
ROBOT = "panda"  # `assemblyrl baseline`'s default


def _jobs(args) -> list[BaselineJob]:
    """One run per structure and algorithm, in the order of the reports."""
    return [
        BaselineJob(a, s, ROBOT, args.timesteps, args.eval_episodes, args.seed)
        for s in args.structures.split(",")
        for a in args.algos.split(",")
    ]


def run_all(jobs: list[BaselineJob], args) -> list[dict]:
    """Run what the job store lacks; every run's report (report.json), in `jobs`' order."""

    run_script_jobs(jobs, args.work, args.jobs, "runs")
    return [json.loads((folder(job, args) / "report.json").read_text()) for job in jobs]


def folder(job: BaselineJob, args) -> Path:
    """A job's run folder (`BaselineJob.run` trains in its work folder's `key`)."""
    return work_folder(args.work) / job.key


def comparison_png(reports: list[dict], folders: list[Path], path: Path, window: int = 20) -> None:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex="col")
    for column, structure in enumerate(STRUCTURES):
        for report, run in zip(reports, folders, strict=True):
            if report["structure"] != structure:
                continue
            with open(run / "curve.csv") as handle:
                rows = list(csv.DictReader(handle))
            if not rows:
                continue
            steps = np.array([int(r["timesteps"]) for r in rows])
            k = min(window, len(rows))
            for row, key in enumerate(("episode_reward", "success")):
                values = np.convolve([float(r[key]) for r in rows], np.ones(k) / k, "valid")
                axes[row, column].plot(steps[k - 1 :], values, label=report["algo"])
        axes[0, column].set_title(f"{structure}: training episodes (mean of {window})")
        axes[0, column].set_ylabel("episode reward")
        axes[1, column].set_ylabel("success rate")
        axes[1, column].set_ylim(-0.05, 1.05)
        axes[1, column].set_xlabel("timesteps")
        if axes[0, column].lines:
            axes[0, column].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--algos", default=",".join(ALGOS))
    parser.add_argument("--structures", default=",".join(STRUCTURES))
    parser.add_argument("--work", type=Path, default=Path("runs/baselines"))
    parser.add_argument("--docs", type=Path, default=Path("docs/baselines"))
    args = parser.parse_args()
    jobs = _jobs(args)
    reports = run_all(jobs, args)
    folders = [folder(job, args) for job in jobs]
    args.docs.mkdir(parents=True, exist_ok=True)
    for report, run in zip(reports, folders, strict=True):
        name = f"{report['algo']}-{report['structure']}"
        for file, suffix in (
            ("report.json", ".json"),
            ("curve.csv", ".csv"),
            ("curve.png", ".png"),
            ("evaluation.gif", ".gif"),
        ):
            shutil.copyfile(run / file, args.docs / f"{name}{suffix}")
    summary = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor(), "jobs": args.jobs},
        "reports": reports,
    }
    (args.docs / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    comparison_png(reports, folders, args.docs / "comparison.png")
    for r in reports:
        print(
            f"{r['algo']:5s} {r['structure']:5s} {r['timesteps']} steps  success "
            f"{r['success_rate']:.2f}  reward {r['mean_reward']:.1f}  "
            f"{r['train_steps_per_s']:.0f} steps/s  50M: {r['projected_hours_50m']:.0f} h"
        )


if __name__ == "__main__":
    main()
