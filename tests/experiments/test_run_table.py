"""The table `assemblyrl run` prints: the fault and failure columns only where a run has one."""

from __future__ import annotations

from rich.console import Console

from assemblyrl.experiments.run_report import RunResult, print_summary
from assemblyrl.metrics import EpisodeRecord, FaultRecord, Recovery
from assemblyrl.tasks import Tolerances


def table(*records) -> str:
    console = Console(width=200, record=True)
    result = RunResult("tower-3", "panda", "vision", "fixed", Tolerances(), 1, records, True)
    print_summary(console, result, "runs/x")
    return console.export_text().splitlines()[2]  # the header row (after title and rule)


def record(**fields) -> EpisodeRecord:
    return EpisodeRecord(seed=0, success=True, timesteps=300, dt=0.04, order=(), steps=(),
                         blocks=(), **fields)  # fmt: skip


def test_a_run_without_faults_or_failures_shows_only_the_usual_columns():
    header = table(record())
    assert "timesteps" in header and "worst block" in header
    for column in ("faults", "recoveries", "extra", "failure"):
        assert column not in header


def test_faults_recoveries_and_failures_bring_their_columns():
    fault = FaultRecord("drop", 10, "block B1 let go", True, True, "dropped", False)
    noticed = Recovery("dropped", "L1-a", "B1", "the block slipped out", 12)
    failed = record(faults=(fault,), recoveries=(noticed,), extra_timesteps=40, failure="x")
    header = table(failed)
    for column in ("faults", "recoveries", "extra", "failure"):
        assert column in header
