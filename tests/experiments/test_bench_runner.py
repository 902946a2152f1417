"""The bench runner: retried once, failures reported and tried again later, a dead worker
survived, finished jobs kept on disk and not run again."""

from __future__ import annotations

import json

import pytest
from bench_fakes import SquareJob, attempts

from assemblyrl.errors import AssemblyWarning
from assemblyrl.experiments.bench.runner import (
    Backend,
    Finished,
    JobStore,
    LocalBackend,
    Outcome,
    code_commit,
    run_jobs,
)
from assemblyrl.provenance import behaviour_version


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
    # the commit is the worker's own code (here the same as the driver's), beside the driver's
    assert record["result"] == {"value": 9} and record["commit"] == code_commit()
    assert record["driver_commit"] == "abc"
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
    killer = SquareJob(1, tally, die_on=(1, 2, 3, 4), wait_for=2)
    neighbour = SquareJob(2, tally, sleep=10.0)
    outcome = _run(tmp_path, [killer, neighbour], workers=2)
    assert outcome.results["square-2"].result.value == 4
    assert json.loads((tmp_path / "jobs" / "square-2.json").read_text())["attempts"] == 1
    # lost together (uncharged) twice, then each alone, where job 1 died twice more; on a
    # loaded machine the pool may notice the death only once job 2 has finished, and job 1
    # then dies alone from the start (the scripted test below pins the order down)
    assert "worker died" in outcome.failed["square-1"]
    failure = json.loads((tmp_path / "jobs" / "failed" / "square-1.json").read_text())
    assert failure["attempts"] == 2 and failure["commit"] is None
    assert attempts(tally, 1) >= 2


class _Scripted(Backend):
    """Two workers; a death of job 1 beside others loses them all, alone it is its own."""

    name, workers = "scripted", 2

    def __init__(self):
        self.flights: list[tuple[int, ...]] = []  # the jobs in flight at each wait
        self._flight: dict[int, SquareJob] = {}
        self._next = 0

    def submit(self, job, work):
        self._next += 1
        self._flight[self._next] = job
        return self._next

    def wait(self, handles):
        jobs = {h: self._flight.pop(h) for h in handles}
        self.flights.append(tuple(sorted(j.n for j in jobs.values())))
        if any(j.n == 1 for j in jobs.values()):  # job 1's worker dies
            lost = len(jobs) > 1
            return [(h, Finished("", None, "worker died", 0.0, "", lost=lost)) for h in jobs]
        here = behaviour_version()
        return [
            (h, Finished(j.key, {"value": j.n**2}, None, 0.0, "x", "c", behaviour=here))
            for h, j in jobs.items()
        ]


def test_lost_jobs_run_again_together_then_alone_and_only_a_lone_death_is_charged(tmp_path):
    backend = _Scripted()
    jobs = [SquareJob(n, "unused") for n in (1, 2, 3)]
    outcome = run_jobs([jobs], JobStore(tmp_path, "abc"), backend)
    # together, together again (uncharged both times), then job 1 alone twice (charged)
    # and job 2 alone; job 3 waits for the lone runs, then runs
    assert backend.flights[:2] == [(1, 2), (1, 2)]
    assert sorted(backend.flights[2:5]) == [(1,), (1,), (2,)] and backend.flights[5:] == [(3,)]
    assert outcome.failed.keys() == {"square-1"}
    assert json.loads((tmp_path / "jobs" / "failed" / "square-1.json").read_text())["attempts"] == 2
    for n in (2, 3):
        assert json.loads((tmp_path / "jobs" / f"square-{n}.json").read_text())["attempts"] == 1


def test_a_pool_broken_under_running_jobs_returns_them_all_and_serves_again(tmp_path, tally):
    backend = LocalBackend(2, tmp_path / "logs")
    try:
        work = tmp_path / "work"
        running = backend.submit(SquareJob(1, tally, sleep=5.0), work)
        dying = backend.submit(SquareJob(2, tally, die_on=(1,), wait_for=1), work)
        assert dying.exception(timeout=60) is not None  # the pool is broken now
        late = backend.submit(SquareJob(3, tally), work)  # submitted to the broken pool
        out = dict(backend.wait([running, dying, late]))
        assert set(out) == {running, dying, late}  # none left behind to be waited on forever
        assert out[dying].lost and out[late].lost and "worker died" in out[late].error
        # the running job broke with the pool; on a loaded machine the pool may notice the
        # death only after it finished, and then its result stands
        assert out[running].lost or out[running].result == {"value": 1}
        again = backend.submit(SquareJob(4, tally), work)
        ((handle, done),) = backend.wait([again])
        assert handle is again and done.result == {"value": 16}
    finally:
        backend.close()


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


def test_jobs_the_budget_refuses_are_deferred_neither_run_nor_failed(tmp_path, tally):
    backend = LocalBackend(2, tmp_path / "logs")
    try:
        jobs = [SquareJob(n, tally) for n in range(4)]
        outcome = run_jobs(
            [jobs], JobStore(tmp_path, "abc"), backend, may_start=lambda job: job.n < 2
        )
    finally:
        backend.close()
    assert sorted(outcome.results) == ["square-0", "square-1"] and not outcome.failed
    assert sorted(outcome.deferred) == ["square-2", "square-3"]
    assert attempts(tally, 2) == attempts(tally, 3) == 0
