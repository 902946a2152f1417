"""A grid rerun after a change in behaviour reruns the affected jobs: every record says which
code made it (its behaviour version), and only records of this code's version are reused;
older records (without the version) count as stale too, and the report says how many."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bench_fakes import SquareJob, attempts

from assemblyrl import provenance
from assemblyrl.errors import AssemblyWarning
from assemblyrl.experiments import bench as bench_module
from assemblyrl.experiments.bench import BenchRequest, bench
from assemblyrl.experiments.bench.grid import Grid
from assemblyrl.experiments.bench.runner import Backend, JobStore, LocalBackend, execute, run_jobs


class InProcess(Backend):
    """Runs each job here, when waited for (so a monkeypatched version is the worker's)."""

    name, workers = "here", 2

    def __init__(self) -> None:
        self._jobs: dict[int, object] = {}

    def submit(self, job, work: Path):
        self._jobs[len(self._jobs)] = job
        return len(self._jobs) - 1

    def wait(self, handles):
        return [(h, execute(self._jobs[h], str(Path("work")))) for h in handles]

    def close(self) -> None:
        pass


class Squares(Grid):
    """A grid of three fake jobs (the report's tables stay empty)."""

    def stages(self):
        return [[SquareJob(n, self.name.split(":", 1)[1]) for n in range(3)]]


def _grid(tally: str) -> Grid:
    return Squares(f"squares:{tally}", 1, 1, 1, 1, 1, 1, (), 1.0)


@pytest.fixture
def version(monkeypatch):
    """Set the behaviour version of "this code" (driver and in-process workers alike)."""

    def set_to(value: str) -> None:
        monkeypatch.setattr(provenance, "behaviour_version", lambda: value)

    return set_to


@pytest.fixture
def tally(tmp_path):
    folder = tmp_path / "tally"
    folder.mkdir()
    return str(folder)


def test_a_grid_rerun_after_a_change_in_behaviour_reruns_the_affected_jobs(
    tmp_path, tally, version, monkeypatch
):
    monkeypatch.setattr(bench_module, "_backend", lambda request, folder: InProcess())
    folder, grid = tmp_path / "b", _grid(tally)

    def run():
        return bench(BenchRequest(out=folder, grid=grid))

    version("v1")
    first = run()
    assert (first.done, first.resumed, first.stale) == (3, 0, 0)
    record = json.loads((folder / "jobs" / "square-2.json").read_text())
    assert record["behaviour"] == record["driver_behaviour"] == "v1"
    assert "behaviour version: v1" in (folder / "RESULTS.md").read_text()

    again = run()  # the same code: nothing runs
    assert (again.done, again.resumed, again.stale) == (3, 3, 0)
    assert [attempts(tally, n) for n in range(3)] == [1, 1, 1]

    version("v2")  # a change in behaviour: every job runs again
    changed = run()
    assert (changed.done, changed.resumed, changed.stale) == (3, 0, 3)
    assert "3 made by other code run again" in changed.text()
    assert [attempts(tally, n) for n in range(3)] == [2, 2, 2]
    assert json.loads((folder / "jobs" / "square-2.json").read_text())["behaviour"] == "v2"
    assert "behaviour version: v2" in (folder / "RESULTS.md").read_text()

    # a record of an older bench, without the field, is stale: only that job runs again
    path = folder / "jobs" / "square-1.json"
    old = json.loads(path.read_text())
    del old["behaviour"], old["driver_behaviour"]
    path.write_text(json.dumps(old))
    older = run()
    assert (older.resumed, older.stale) == (2, 1)
    assert [attempts(tally, n) for n in range(3)] == [2, 3, 2]


def test_a_report_only_run_reports_stale_records_and_runs_nothing(
    tmp_path, tally, version, monkeypatch
):
    monkeypatch.setattr(bench_module, "_backend", lambda request, folder: InProcess())
    folder, grid = tmp_path / "b", _grid(tally)
    version("v1")
    bench(BenchRequest(out=folder, grid=grid))
    marker = (folder / "bench.json").read_text()
    version("v2")
    summary = bench(BenchRequest(out=folder, grid=grid, report_only=True))
    assert (summary.done, summary.stale, summary.report_only) == (3, 3, True)
    assert "report only, 3 of 3 jobs on disk, 3 of them by other code" in summary.text()
    assert [attempts(tally, n) for n in range(3)] == [1, 1, 1]  # nothing ran
    assert (folder / "bench.json").read_text() == marker  # no invocation added
    line = "behaviour version: v1; 3 of these results were made by other code than this (v2)"
    assert line in (folder / "RESULTS.md").read_text()


def test_report_only_needs_a_bench_folder(tmp_path):
    from assemblyrl.errors import ConfigError

    with pytest.raises(ConfigError, match="no bench there"):
        BenchRequest(out=tmp_path / "none", report_only=True)


def test_records_carry_the_workers_version_and_a_driver_on_other_code_reruns_them(tmp_path, tally):
    jobs = [SquareJob(n, tally) for n in range(2)]
    backend = LocalBackend(2, tmp_path / "logs")
    try:
        run_jobs([jobs], JobStore(tmp_path, "abc"), backend)
        record = json.loads((tmp_path / "jobs" / "square-1.json").read_text())
        assert record["behaviour"] == provenance.behaviour_version()  # the spawned worker's
        same = run_jobs([jobs], JobStore(tmp_path, "abc"), backend)
        assert (same.resumed, same.stale) == (2, 0)
        # a driver on other code: the records are stale; the workers still run this code,
        # which the driver warns about (their records will be stale to it next time)
        with pytest.warns(AssemblyWarning, match="not the driver's other"):
            other = run_jobs([jobs], JobStore(tmp_path, "abc", behaviour="other"), backend)
    finally:
        backend.close()
    assert (other.resumed, other.stale) == (0, 2)
    assert [attempts(tally, n) for n in range(2)] == [2, 2]


def test_a_stale_job_does_not_go_on_from_the_files_other_code_left_in_its_work_folder(tmp_path):
    """A baseline of other code would otherwise go on from that code's final checkpoint:
    trained by it, only evaluated again. An interrupted rerun by this code goes on."""
    from bench_fakes import LeftoverJob

    job = LeftoverJob(0)
    record = tmp_path / "jobs" / f"{job.key}.json"

    def run() -> int:
        backend = LocalBackend(1, tmp_path / "logs")
        try:
            outcome = run_jobs([[job]], JobStore(tmp_path, "abc"), backend)
        finally:
            backend.close()
        return outcome.results[job.key].result.value

    def made_by_other_code() -> None:
        data = json.loads(record.read_text())
        data["behaviour"] = "other"
        record.write_text(json.dumps(data))

    assert run() == 0  # a first run: nothing left
    made_by_other_code()
    assert run() == 0  # the other code's files are gone before it runs again
    assert (tmp_path / "work" / f"{job.key}.behaviour").read_text() == (
        provenance.behaviour_version()
    )
    made_by_other_code()  # as if that rerun had been interrupted: its files are this code's
    assert run() == 1
