"""Motion profiles: constant-speed straight lines (before) vs time-optimal Ruckig (after).

For each registered arm (`--robots`) and structure (tower and wall), it runs `--seeds`
episodes (seeds `--seed`, `--seed` + 1, ...) of the fixed planner on the true block poses
under each motion profile, "constant" (before: with the previous release's skill heights and
margins) and "optimal" (after), and reports:

- the success rate, mean timesteps per episode and per block (`StepRecord.timesteps`);
- the share of the episode's timesteps spent in travel (TRAVEL moves), vertical moves (LINE
  moves), the gripper (grip actions, an arm braking before one included) and other (the rest:
  whatever the episode counts outside those actions). Per-action timesteps come from wrapping
  `SimManipulator.move` and `SimManipulator.grip` on the class while it runs; under the optimal
  profile a LINE move also counts the wait for fingers that a non-waiting grip left moving;
- the highest joint speed and acceleration in each episode's `JointTrace`, as fractions of
  the arm's published limits (`check_trace`: 10 ms speeds, 40 ms mean accelerations), the max
  over joints and episodes and per joint;
- `ratio_after_before`: optimal / constant mean timesteps, with the paper's reported episode
  timesteps (`paper_timesteps`) for reference.

    python benchmarks/motion.py --json [--plot docs/motion_speeds.png]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
from contextlib import contextmanager

import numpy as np

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.episode import Hooks, run_episode
from assemblyrl.pipeline import RunConfig
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.trace import JointTrace, check_trace
from assemblyrl.skills import Motion, SkillParams
from assemblyrl.structures import resolve_structure

PROFILES = ("constant", "optimal")  # before, after
#: the skills of the release before time-optimal motion (heights 5 cm, margins 20 / 12 mm),
#: which the constant profile ran with: "before" is that release's motion, on today's code
BEFORE_SKILLS = SkillParams(
    approach_height=0.05, retreat_height=0.05, pregrasp_margin=0.02, release_margin=0.012
)
STRUCTURES = ("tower", "wall")
#: episode timesteps the paper reports, for reference
PAPER_TIMESTEPS = {"tower": 315, "wall": 494}
KINDS = ("travel", "vertical", "gripper")


class ActionTally:
    """Timesteps of one cell's moves and grips, by kind (`KINDS`)."""

    def __init__(self) -> None:
        self.cell = None
        self.counts = dict.fromkeys(KINDS, 0)

    def start(self, cell) -> None:
        """Count the actions of `cell` from now on, from zero."""
        self.cell, self.counts = cell, dict.fromkeys(KINDS, 0)

    def add(self, backend: SimManipulator, kind: str, timesteps: int) -> None:
        if backend.cell is self.cell:
            self.counts[kind] += timesteps


@contextmanager
def counting_actions(tally: ActionTally):
    """Wrap `SimManipulator.move` and `.grip` to count into `tally`; restored on exit."""
    move, grip = SimManipulator.move, SimManipulator.grip

    def counted_move(backend, waypoint, following=None):
        result = move(backend, waypoint, following)
        kind = "travel" if waypoint.motion is Motion.TRAVEL else "vertical"
        tally.add(backend, kind, result.timesteps)
        return result

    def counted_grip(backend, *args, **kwargs):
        result = grip(backend, *args, **kwargs)
        tally.add(backend, "gripper", result.timesteps)
        return result

    SimManipulator.move, SimManipulator.grip = counted_move, counted_grip
    try:
        yield tally
    finally:
        SimManipulator.move, SimManipulator.grip = move, grip


def run_one(config: RunConfig, seed: int, tally: ActionTally) -> dict:
    """One episode: its record, action timesteps by kind and its trace checked."""
    trace = JointTrace()

    def on_cell(cell) -> None:
        trace.attach(cell)
        tally.start(cell)

    record = run_episode(config, seed, Hooks(on_cell=on_cell))
    model = ARMS[config.robot].model()
    check = check_trace(trace.array(), model.velocity_limits, model.acceleration_limits)
    return {"record": record, "counts": dict(tally.counts), "check": check, "trace": trace}


def summarize(runs: list[dict]) -> dict:
    """Success, timesteps, shares and the trace's worst fractions over a profile's episodes."""
    records = [r["record"] for r in runs]
    total = sum(r.timesteps for r in records)
    kinds = {k: sum(r["counts"][k] for r in runs) for k in KINDS}
    kinds["other"] = total - sum(kinds.values())
    velocity = np.max([r["check"].velocity for r in runs], axis=0)
    acceleration = np.max([r["check"].acceleration for r in runs], axis=0)
    steps = [s.timesteps for r in records for s in r.steps]
    return {
        "episodes": len(records),
        "success_rate": sum(r.success for r in records) / len(records),
        "mean_timesteps": _round(statistics.fmean(r.timesteps for r in records)),
        "mean_timesteps_per_block": _round(statistics.fmean(steps)) if steps else None,
        "timesteps": [r.timesteps for r in records],
        "share": {k: _round(v / total) if total else None for k, v in kinds.items()},
        "max_velocity_fraction": _round(float(velocity.max())),
        "max_acceleration_fraction": _round(float(acceleration.max())),
        "velocity_fraction_per_joint": [_round(float(v)) for v in velocity],
        "acceleration_fraction_per_joint": [_round(float(a)) for a in acceleration],
        "failures": {r.seed: r.failure for r in records if r.failure is not None},
    }


def measure(
    robot: str, structure: str, seeds: list[int], tally: ActionTally, traces: dict | None = None
) -> dict:
    """Both profiles on one arm and structure, and their ratio (first traces kept in `traces`)."""
    row: dict = {}
    for profile in PROFILES:
        config = RunConfig(
            resolve_structure(structure),
            robot=robot,
            state="truth",
            planner="fixed",
            motion=MotionConfig(profile),
            skills=BEFORE_SKILLS if profile == "constant" else SkillParams(),
        )
        runs = [run_one(config, seed, tally) for seed in seeds]
        if traces is not None:
            traces[profile] = runs[0]["trace"]
        row[profile] = summarize(runs)
    before, after = row["constant"]["mean_timesteps"], row["optimal"]["mean_timesteps"]
    row["ratio_after_before"] = _round(after / before) if before else None
    row["paper_timesteps"] = PAPER_TIMESTEPS.get(structure)
    return row


def table(results: dict) -> str:
    """A short readable table of `results` (arm -> structure -> row)."""
    head = ("arm", "structure", "profile", "ok", "steps", "/block", "trav", "vert", "grip")
    lines = ["{:<8}{:<10}{:<10}{:>5}{:>8}{:>8}{:>6}{:>6}{:>6}{:>7}{:>7}".format(*head, "v", "a")]
    for robot, rows in results.items():
        for structure, row in rows.items():
            for profile in PROFILES:
                s = row[profile]
                share = [f"{100 * (s['share'][k] or 0):.0f}%" for k in KINDS]
                lines.append(
                    f"{robot:<8}{structure:<10}{profile:<10}{s['success_rate']:>5.0%}"
                    f"{s['mean_timesteps']:>8.1f}{s['mean_timesteps_per_block'] or 0:>8.1f}"
                    + "".join(f"{v:>6}" for v in share)
                    + f"{s['max_velocity_fraction']:>7.2f}{s['max_acceleration_fraction']:>7.2f}"
                )
            lines.append(
                f"{'':<18}after/before {row['ratio_after_before']} "
                f"(paper: {row['paper_timesteps']} timesteps)"
            )
    return "\n".join(lines)


def plot_speeds(traces: dict[str, JointTrace], limits, path: str, title: str) -> None:
    """Each joint's measured speed over its limit, per profile, over one episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(traces), 1, figsize=(9, 2.6 * len(traces)), sharex=True)
    for ax, (profile, trace) in zip(np.atleast_1d(axes), traces.items(), strict=True):
        rows = trace.array()
        t, q = rows[5:, 0], rows[:, 1:-1]
        speed = np.abs(q[5:] - q[:-5]) / (rows[5, 0] - rows[0, 0]) / np.asarray(limits)
        for j in range(speed.shape[1]):
            ax.plot(t, speed[:, j], lw=0.8, label=f"q{j + 1}")
        ax.axhline(1.0, color="k", ls="--", lw=1)
        ax.set_ylabel("speed / limit")
        ax.set_title(f"{profile}: {t[-1]:.1f} s traced, worst {speed.max():.3f} of the limit")
    axes[-1].set_xlabel("time since the episode started (s)")
    axes[0].legend(ncol=7, fontsize=7, loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _round(value: float) -> float:
    return round(value, 4)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--robots", default=",".join(ARMS), help="comma-separated arms")
    parser.add_argument("--structures", default=",".join(STRUCTURES), help="comma-separated")
    parser.add_argument("--seeds", type=int, default=3, help="episodes per profile")
    parser.add_argument("--seed", type=int, default=100, help="first seed")
    parser.add_argument(
        "--plot", help="PNG of joint speeds over limits, first arm and structure, first seed"
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    seeds = list(range(args.seed, args.seed + args.seeds))
    tally = ActionTally()
    with tempfile.TemporaryDirectory() as cache, counting_actions(tally):
        os.environ.setdefault("ASSEMBLYRL_CACHE", cache)
        robots, structures = args.robots.split(","), args.structures.split(",")
        first: dict = {}
        results = {
            robot: {
                s: measure(robot, s, seeds, tally, first if not first else None) for s in structures
            }
            for robot in robots
        }
    if args.plot:
        limits = ARMS[robots[0]].model().velocity_limits
        plot_speeds(first, limits, args.plot, f"{robots[0]}, {structures[0]}, seed {seeds[0]}")
    report = {
        "benchmark": "motion",
        "state": "truth",
        "planner": "fixed",
        "seeds": seeds,
        "profiles": {"before": "constant", "after": "optimal"},
        "paper_timesteps": PAPER_TIMESTEPS,
        "results": results,
    }
    print(json.dumps(report, indent=2) if args.json else table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
