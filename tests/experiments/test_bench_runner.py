"""The bench runner: retried once, failures reported and tried again later, a dead worker
survived, finished jobs kept on disk and not run again."""

from __future__ import annotations

import json

import pytest
from bench_fakes import SquareJob, attempts

from assemblyrl.errors import AssemblyWarning
from assemblyrl.experiments.bench.runner import (
    JobStore,
    LocalBackend,
    Outcome,
    code_commit,
    run_jobs,
)


@pytest.fixture
def tally(tmp_path):
    folder = tmp_path / "tally"
    folder.mkdir()
    return str(folder)


def _run(tmp_path, jobs, workers=2, on_change=None, outcome=None):
    backend = LocalBackend(workers, tmp_path / "logs")
    try:
        kwargs = {} if on_change is None else {"on_change": on_change}
        return run_jobs([jobs], JobStore(tmp_path, "abc"), backend, outcome=outcome, **kwargs)
    finally:
        backend.close()


def test_results_are_kept_on_disk_and_a_rerun_runs_nothing(tmp_path, tally):
    jobs = [SquareJob(n, tally) for n in range(4)]
    first = _run(tmp_path, jobs)
    assert {k: s.result.value for k, s in first.results.items()} == {
        f"square-{n}": n * n for n in range(4)
    }
    record = json.loads((tmp_path / "jobs" / "square-3.json").read_text())
    # the commit is the worker's own code (here the same as the driver's), the store's if none
    assert record["result"] == {"value": 9} and record["commit"] == (code_commit() or "abc")
    assert record["attempts"] == 1
    second = _run(tmp_path, jobs)
    assert second.resumed == 4 and second.results.keys() == first.results.keys()
    assert [attempts(tally, n) for n in range(4)] == [1, 1, 1, 1]


def test_a_job_that_fails_once_is_run_again(tmp_path, tally):
    outcome = _run(tmp_path, [SquareJob(2, tally, fail_on=(1,))])
    assert outcome.results["square-2"].result.value == 4 and not outcome.failed
    assert json.loads((tmp_path / "jobs" / "square-2.json").read_text())["attempts"] == 2


def test_a_job_that_fails_twice_is_reported_then_tried_again_by_a_rerun(tmp_path, tally):
    job = SquareJob(5, tally, fail_on=(1, 2))
    outcome = _run(tmp_path, [job, SquareJob(6, tally)])
    assert "square-5" not in outcome.results and "square-6" in outcome.results
    assert "attempt 2 of 5 fails" in outcome.failed["square-5"]
    failure = json.loads((tmp_path / "jobs" / "failed" / "square-5.json").read_text())
    assert failure["attempts"] == 2 and "attempt 2 of 5 fails" in failure["error"]
    assert not (tmp_path / "jobs" / "square-5.json").exists()
    again = _run(tmp_path, [job, SquareJob(6, tally)])  # attempt 3 passes
    assert again.results["square-5"].result.value == 25 and not again.failed
    assert not (tmp_path / "jobs" / "failed" / "square-5.json").exists()
    assert attempts(tally, 5) == 3 and attempts(tally, 6) == 1


def test_a_worker_that_dies_costs_an_attempt_not_the_run(tmp_path, tally):
    jobs = [SquareJob(1, tally, die_on=(1,)), SquareJob(2, tally), SquareJob(3, tally)]
    outcome = _run(tmp_path, jobs, workers=1)
    assert {k: s.result.value for k, s in outcome.results.items()} == {
        "square-1": 1,
        "square-2": 4,
        "square-3": 9,
    }
    assert not outcome.failed


def test_a_dying_worker_does_not_charge_its_neighbour(tmp_path, tally):
    # job 1 kills its worker every time; job 2 is at work beside it when it first does
    killer = SquareJob(1, tally, die_on=(1, 2, 3), wait_for=2)
    neighbour = SquareJob(2, tally, sleep=3.0)
    outcome = _run(tmp_path, [killer, neighbour], workers=2)
    assert outcome.results["square-2"].result.value == 4
    assert json.loads((tmp_path / "jobs" / "square-2.json").read_text())["attempts"] == 1
    # both came back lost (uncharged) and ran again alone, where job 1 died twice more
    assert "worker died" in outcome.failed["square-1"]
    failure = json.loads((tmp_path / "jobs" / "failed" / "square-1.json").read_text())
    assert failure["attempts"] == 2
    assert attempts(tally, 1) == 3 and attempts(tally, 2) == 2


def test_progress_never_shows_more_running_than_workers(tmp_path, tally):
    seen = []
    _run(
        tmp_path,
        [SquareJob(n, tally) for n in range(5)],
        workers=2,
        on_change=lambda d, r, f: seen.append((d, r, f)),
    )
    assert max(r for _, r, _ in seen) == 2
    assert seen[-1] == (5, 0, 0)


def test_an_interrupted_run_keeps_what_finished(tmp_path, tally):
    outcome = Outcome()

    def stop(done, running, failed):
        if done >= 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(
            tmp_path,
            [SquareJob(n, tally) for n in range(6)],
            workers=1,
            on_change=stop,
            outcome=outcome,
        )
    assert len(outcome.results) == 1
    assert len(list((tmp_path / "jobs").glob("square-*.json"))) == 1


def test_an_unreadable_record_is_run_again_with_a_warning(tmp_path, tally):
    _run(tmp_path, [SquareJob(7, tally)])
    (tmp_path / "jobs" / "square-7.json").write_text("{not json")
    with pytest.warns(AssemblyWarning, match="square-7.json: unreadable"):
        outcome = _run(tmp_path, [SquareJob(7, tally)])
    assert outcome.results["square-7"].result.value == 49 and attempts(tally, 7) == 2
