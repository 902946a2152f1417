"""The result of `assemblyrl run`: a frozen value, its JSON, and its table."""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from assemblyrl.faults import SYMPTOMS
from assemblyrl.metrics import EpisodeRecord, Summary, noticing, summarize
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
        out: the run's folder (config.json, episodes.jsonl, results.json, overlays), where
            known; not part of the JSON report, which is written into it.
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
    out: Path | None = None

    @classmethod
    def of(cls, config: RunConfig, requested: int, records, complete: bool, stopped=None, out=None):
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
            out,
        )

    @property
    def success(self) -> bool:
        """Every requested episode ran and built the structure."""
        return self.complete and all(record.success for record in self.records)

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
            **self._summary_json(),
            "tolerances": asdict(self.tolerances),
            "runs": [r.to_json() for r in self.records],
        }

    def _summary_json(self) -> dict:
        summary = asdict(self.summary)
        summary["verdicts"]["agreement"] = self.summary.verdicts.agreement
        if self.state == "truth":
            # the looks read the simulator: its verdicts agree by construction, and are no
            # evidence of the robot's own
            summary["verdicts"] = None
        summary["noticing"] = {
            kind: asdict(n) for kind, n in noticing(self.records, SYMPTOMS).items()
        }
        summary["unexplained"] = sum(len(r.unexplained) for r in self.records)
        return summary


COLUMNS = ("seed", "success", "timesteps", "time (s)", "worst block")


def print_summary(console: Console, result: RunResult, out: Path) -> None:
    """A table of the episodes and the totals: success, times, faults, verdicts. The columns of
    batches, faults, recoveries and failures show only where a run has one, so the usual table
    fits a terminal."""
    title = f"{result.structure} with {result.robot}"
    table = Table(title=f"{title} (state {result.state}, planner {result.planner})")
    records = result.records
    optional = {
        "batches": any(r.batches > 1 for r in records),
        "faults": any(r.faults for r in records),
        "recoveries": any(r.recoveries for r in records),
        "extra timesteps": any(r.extra_timesteps for r in records),
        "failure": any(r.failure for r in records),
    }
    shown = [*COLUMNS, *(name for name, used in optional.items() if used)]
    for column in shown:
        table.add_column(column)
    for run in records:
        worst = max(run.blocks, key=lambda b: b.position_error_m, default=None)
        cells = {
            "seed": str(run.seed),
            "success": "yes" if run.success else "[red]no",
            "timesteps": str(run.timesteps),
            "time (s)": f"{run.assembly_time_s:.2f}",
            "worst block": f"{worst.slot} {worst.position_error_m * 1000:.1f} mm" if worst else "",
            "batches": str(run.batches),
            "faults": _faults(run),
            "recoveries": _recoveries(run),
            "extra timesteps": str(run.extra_timesteps),
            "failure": run.failure or "",
        }
        table.add_row(*(cells[column] for column in shown))
    console.print(table)
    summary = result.summary
    confusion = summary.verdicts
    if confusion.total and result.state != "truth":
        console.print(
            f"robot's verdict vs the truth over {confusion.total} placements: "
            f"{confusion.agreement:.1%} agree ({confusion.both_ok} both ok, "
            f"{confusion.both_failed} both failed, {confusion.missed} missed, "
            f"{confusion.false_alarm} false alarms"
            + (
                f"; {confusion.hidden_in_place + confusion.hidden_out_of_place} hidden, "
                "looked at again"
                if confusion.hidden_in_place + confusion.hidden_out_of_place
                else ""
            )
            + ")",
            soft_wrap=True,
        )
    if summary.faults_injected:
        console.print(
            f"faults: {summary.faults_injected} injected, {summary.faults_effective} took "
            f"effect, {summary.faults_detected} detected, {summary.faults_recovered} in "
            f"episodes that built; mean extra timesteps {summary.mean_extra_timesteps:.1f}",
            soft_wrap=True,
        )
    error = summary.median_position_error_m
    median = "n/a" if error is None else f"{error * 1000:.2f} mm"
    within = f"{result.tolerances.position * 1000:g} mm, {result.tolerances.yaw_deg:g} deg"
    console.print(
        f"success rate {summary.success_rate:.2f} (placed within {within}), mean "
        f"{summary.mean_timesteps:.0f} timesteps ({summary.mean_assembly_time_s:.1f} s), median "
        f"block error {median}; results in {out}",
        soft_wrap=True,
    )


def _faults(run) -> str:
    """Each fault's kind, marked ✓ if the robot noticed it, ✗ if not, - if it did nothing."""
    marks = []
    for fault in run.faults:
        mark = "✓" if fault.detected else ("✗" if fault.effective else "-")
        marks.append(f"{fault.kind}{mark}")
    return " ".join(marks)


def _recoveries(run) -> str:
    """What the robot noticed, by kind, with counts: "dropped, too few blocks x2"."""
    counts = Counter(r.trigger for r in run.recoveries)
    return ", ".join(f"{t} x{n}" if n > 1 else t for t, n in counts.items())
