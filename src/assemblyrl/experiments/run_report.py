"""The result of `assemblyrl run`: a frozen value, its JSON, and its table."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from assemblyrl.metrics import EpisodeRecord, Summary, summarize
from assemblyrl.pipeline import RunConfig
from assemblyrl.tasks import Tolerances


@dataclass(frozen=True)
class RunResult:
    """What a run measured so far.

    Attributes:
        structure, robot, state, planner: what was run.
        requested: episodes asked for.
        records: the finished episodes, in order.
        complete: every requested episode finished.
        stopped: why the run ended early ("interrupted", "crashed: ..."), if it did.
    """

    structure: str
    robot: str
    state: str
    planner: str
    tolerances: Tolerances
    requested: int
    records: tuple[EpisodeRecord, ...]
    complete: bool
    stopped: str | None = None

    @classmethod
    def of(cls, config: RunConfig, requested: int, records, complete: bool, stopped=None):
        return cls(
            config.structure.name,
            config.robot,
            config.state,
            config.planner,
            config.tolerances,
            requested,
            tuple(records),
            complete,
            stopped,
        )

    @property
    def summary(self) -> Summary:
        return summarize(self.records)

    def to_json(self) -> dict:
        """The JSON report (what `--json` prints and `results.json` holds)."""
        return {
            "structure": self.structure,
            "robot": self.robot,
            "state": self.state,
            "planner": self.planner,
            "complete": self.complete,
            "stopped": self.stopped,
            "episodes_requested": self.requested,
            **asdict(self.summary),
            "tolerances": asdict(self.tolerances),
            "runs": [r.to_json() for r in self.records],
        }


def print_summary(console: Console, result: RunResult, out: Path) -> None:
    """A table of the episodes and one line of totals."""
    title = f"{result.structure} with {result.robot}"
    table = Table(title=f"{title} (state {result.state}, planner {result.planner})")
    for column in ("seed", "success", "timesteps", "time (s)", "worst block", "failure"):
        table.add_column(column)
    for run in result.records:
        worst = max(run.blocks, key=lambda b: b.position_error_m, default=None)
        table.add_row(
            str(run.seed),
            "yes" if run.success else "[red]no",
            str(run.timesteps),
            f"{run.assembly_time_s:.2f}",
            f"{worst.slot} {worst.position_error_m * 1000:.1f} mm" if worst else "",
            run.failure or "",
        )
    console.print(table)
    summary = result.summary
    error = summary.median_position_error_m
    median = "n/a" if error is None else f"{error * 1000:.2f} mm"
    console.print(
        f"success rate {summary.success_rate:.2f}, mean {summary.mean_timesteps:.0f} "
        f"timesteps ({summary.mean_assembly_time_s:.1f} s), median block error "
        f"{median}; results in {out}",
        soft_wrap=True,
    )
