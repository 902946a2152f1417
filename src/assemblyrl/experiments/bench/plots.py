"""The bench's pictures: small PNGs, each drawn only when its jobs have results."""

from __future__ import annotations

import io
from pathlib import Path

from assemblyrl.experiments.bench import tables as t
from assemblyrl.experiments.bench.grid import Grid
from assemblyrl.experiments.bench.jobs import BaselineJob
from assemblyrl.experiments.bench.runner import Outcome
from assemblyrl.outputs import atomic_write_bytes

DPI = 80


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=DPI)
    _plt().close(fig)
    atomic_write_bytes(path, buffer.getvalue())


def baseline_curves(grid: Grid, outcome: Outcome, path: Path) -> bool:
    """Training reward and success against timesteps, one line per algorithm and arm."""
    curves = {
        (job.structure, job.algo, job.robot): r.curve
        for job in (
            BaselineJob(a, s, robot, grid.baseline_timesteps, grid.baseline_eval)
            for a in grid.algorithms
            for s in grid.structures
            for robot in grid.robots
        )
        if (r := outcome.result(job)) is not None and r.curve
    }
    if not curves:
        return False
    plt = _plt()
    from matplotlib.ticker import EngFormatter

    fig, axes = plt.subplots(
        2, len(grid.structures), figsize=(5 * len(grid.structures), 6), squeeze=False
    )
    for col, structure in enumerate(grid.structures):
        for (s, algo, robot), curve in sorted(curves.items()):
            if s != structure:
                continue
            steps = [c[0] for c in curve]
            style = ".-" if robot == "panda" else ".--"
            label = f"{algo} ({t.ROBOT_LABEL[robot]})"
            axes[0][col].plot(steps, [c[1] for c in curve], style, lw=1, label=label)
            axes[1][col].plot(steps, [c[2] for c in curve], style, lw=1, label=label)
        axes[0][col].set(title=f"{structure}: training episode reward", ylabel="reward")
        axes[1][col].set(
            title=f"{structure}: training success",
            xlabel="timesteps",
            ylabel="success rate",
            ylim=(-0.02, 1.02),
        )
        for ax in axes[:, col]:  # "150k", not digits that run into each other
            ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        if any(s == structure for s, _, _ in curves):
            axes[0][col].legend(fontsize=7)
        else:  # a partial bench: say so rather than draw an empty frame without a word
            for ax in axes[:, col]:
                ax.text(
                    0.5,
                    0.5,
                    "not trained yet",
                    ha="center",
                    va="center",
                    transform=ax.transAxes,
                    color="grey",
                )
    _save(fig, path)
    return True


def qlearning(grid: Grid, outcome: Outcome, path: Path) -> bool:
    """The greedy plan's cost per training episode, the optimum as a dashed line."""
    rows = [c for c in t.convergence_rows(grid, outcome) if c.result is not None]
    if not rows:
        return False
    plt = _plt()
    fig, axes = plt.subplots(1, len(rows), figsize=(3.6 * len(rows), 3.2), squeeze=False)
    for ax, c in zip(axes[0], rows, strict=True):
        ax.plot(
            [p[0] for p in c.result.greedy_curve],
            [p[1] for p in c.result.greedy_curve],
            lw=1.2,
            label="greedy plan",
        )
        if c.result.optimal_cost is not None:
            ax.axhline(c.result.optimal_cost, color="k", ls="--", lw=1, label="optimum")
        ax.set(
            title=f"{c.structure}, {t.ROBOT_LABEL[c.robot]}",
            xlabel="episode",
            ylabel="plan cost (timesteps)",
        )
        ax.legend(fontsize=7)
    _save(fig, path)
    return True


def assembly_time(grid: Grid, outcome: Outcome, path: Path) -> bool:
    """Mean assembly time per planner, per arm and structure (successful runs), with one
    standard deviation as the error bar where two or more runs built."""
    rows = [
        r for r in t.method_rows(grid, outcome) if r.family == "high-level" and r.time_s is not None
    ]
    if not rows:
        return False
    plt = _plt()
    cells = [(robot, s) for robot in grid.robots for s in grid.structures]
    fig, ax = plt.subplots(figsize=(9, 3.6))
    width = 0.8 / len(grid.planners)
    for k, planner in enumerate(grid.planners):
        mine = {(r.robot, r.structure): r for r in rows if r.method == planner}
        xs = [i + k * width for i, cell in enumerate(cells) if cell in mine]
        shown = [mine[c] for c in cells if c in mine]
        errors = [r.time_sd_s or 0.0 for r in shown]
        ax.bar(xs, [r.time_s for r in shown], width, label=planner, yerr=errors, capsize=2)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(cells))])
    ax.set_xticklabels([f"{s}, {t.ROBOT_LABEL[robot]}" for robot, s in cells])
    ax.set(ylabel="mean assembly time (s)", title="assembly time per planner (vision state)")
    ax.legend(fontsize=7, ncol=4)
    _save(fig, path)
    return True


def scaling(grid: Grid, outcome: Outcome, path: Path) -> bool:
    """Planner seconds and gap to the lower bound against the block count."""
    rows = sorted(
        (s.result for s in t.scaling_rows(grid, outcome) if s.result is not None),
        key=lambda r: r.blocks,
    )
    if not rows:
        return False
    plt = _plt()
    fig, (ax_time, ax_gap) = plt.subplots(1, 2, figsize=(10, 3.6))
    names = dict.fromkeys(n for r in rows for n, _ in r.seconds)
    for name in names:
        points = [
            (r.blocks, dict(r.seconds)[name], {n: g for n, _, g in r.costs}[name])
            for r in rows
            if name in dict(r.seconds)
        ]
        blocks = [p[0] for p in points]
        ax_time.plot(blocks, [max(p[1], 1e-4) for p in points], "o-", lw=1, label=name)
        ax_gap.plot(blocks, [p[2] for p in points], "o-", lw=1, label=name)
    ax_time.set(xlabel="blocks", ylabel="seconds (wall clock)", yscale="log", title="planner time")
    ax_gap.set(xlabel="blocks", ylabel="% above the proven lower bound", title="plan cost gap")
    ax_time.legend(fontsize=7)
    _save(fig, path)
    return True


#: file name -> what draws it
PLOTS = {
    "baseline_curves.png": baseline_curves,
    "qlearning_convergence.png": qlearning,
    "assembly_time.png": assembly_time,
    "planner_scaling.png": scaling,
}


def draw(folder: Path, grid: Grid, outcome: Outcome) -> list[str]:
    """Every plot that has data, written into `folder`; their names."""
    return [name for name, plot in PLOTS.items() if plot(grid, outcome, folder / name)]
