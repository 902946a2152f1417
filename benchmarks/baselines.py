"""The measured comparison of the low-level HER baselines (issue 10): every algorithm on the
tower and the wall, `--jobs` runs side by side, each resumable.

    python benchmarks/baselines.py --timesteps 150000 --eval-episodes 50 --jobs 2

Each run is `assemblyrl baseline --algo A --structure S --timesteps N --eval-episodes K
--seed 0 --out runs/baselines/A-S --json`. A run folder with a checkpoint goes on with
`--resume` (one with a report of exactly N steps, the same seed and evaluation is kept); one
stopped before its first checkpoint starts again with `--overwrite`. Each run's report,
learning curve (CSV and PNG) and the GIF of its first held-out layout go to
`docs/baselines/`, with `summary.json` (every report, and the machine) and `comparison.png`
(the training curves side by side).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ALGOS = ("ddpg", "td3", "sac", "tqc")
STRUCTURES = ("tower", "wall")


def run_one(algo: str, structure: str, args) -> dict:
    folder = args.work / f"{algo}-{structure}"
    report_file = folder / "report.json"
    if report_file.is_file():
        report = json.loads(report_file.read_text())
        same = (report["seed"], report["eval_episodes"]) == (args.seed, args.eval_episodes)
        # a report from before the evaluation counted blocks is evaluated again (the same
        # layouts, deterministic actions: the same episodes) by a resume with nothing to train
        if same and report["timesteps"] == args.timesteps and "mean_blocks_placed" in report:
            return report
    command = [
        "assemblyrl", "baseline", "--algo", algo, "--structure", structure,
        "--timesteps", str(args.timesteps), "--eval-episodes", str(args.eval_episodes),
        "--seed", str(args.seed), "--out", str(folder), "--json",
    ]  # fmt: skip
    if (folder / "checkpoint.json").is_file():
        command.append("--resume")
    elif folder.exists():  # stopped before its first checkpoint: nothing to go on from
        command.append("--overwrite")
    args.work.mkdir(parents=True, exist_ok=True)
    with open(args.work / f"{algo}-{structure}.log", "a") as log:
        log.write(" ".join(command) + "\n")
        log.flush()
        done = subprocess.run(command, stdout=subprocess.PIPE, stderr=log, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}); see its log")
    return json.loads(done.stdout)


def comparison_png(reports: list[dict], work: Path, path: Path, window: int = 20) -> None:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex="col")
    for column, structure in enumerate(STRUCTURES):
        for report in (r for r in reports if r["structure"] == structure):
            with open(work / f"{report['algo']}-{structure}" / "curve.csv") as handle:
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
    jobs = [(a, s) for s in args.structures.split(",") for a in args.algos.split(",")]
    with ThreadPoolExecutor(args.jobs) as pool:
        reports = list(pool.map(lambda job: run_one(*job, args), jobs))
    args.docs.mkdir(parents=True, exist_ok=True)
    for report in reports:
        name = f"{report['algo']}-{report['structure']}"
        for file, suffix in (
            ("report.json", ".json"),
            ("curve.csv", ".csv"),
            ("curve.png", ".png"),
            ("evaluation.gif", ".gif"),
        ):
            shutil.copyfile(args.work / name / file, args.docs / f"{name}{suffix}")
    summary = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor(), "jobs": args.jobs},
        "reports": reports,
    }
    (args.docs / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    comparison_png(reports, args.work, args.docs / "comparison.png")
    for r in reports:
        print(
            f"{r['algo']:5s} {r['structure']:5s} {r['timesteps']} steps  success "
            f"{r['success_rate']:.2f}  reward {r['mean_reward']:.1f}  "
            f"{r['train_steps_per_s']:.0f} steps/s  50M: {r['projected_hours_50m']:.0f} h"
        )


if __name__ == "__main__":
    main()
