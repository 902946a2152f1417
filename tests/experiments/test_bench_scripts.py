"""`benchmarks/closed_loop.py` and `benchmarks/baselines.py` run their jobs on the bench's
runner: each finished job is a record in the job store, saying which code made it (its
behaviour version); a rerun reuses the records of this code and runs again those of other
code, and the scripts' JSON stays what it was. Fake jobs stand in for the episodes and the
training runs (the scripts' `_jobs`), so nothing is simulated."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest
from bench_fakes import FakeBaselineJob, FakeLoopJob, started

from assemblyrl.provenance import behaviour_version

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
#: what each group of the closed loop's JSON holds, in its order
GROUP_FIELDS = [
    "episodes",
    "success_rate",
    "mean_timesteps",
    "mean_extra_timesteps",
    "faults_injected",
    "faults_effective",
    "faults_detected",
    "faults_detected_of_effective",
    "faults_recovered",
    "verdicts",
    "failures",
]


def _script(name: str, monkeypatch):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def tally(tmp_path):
    folder = tmp_path / "tally"
    folder.mkdir()
    return str(folder)


def _make_stale(store: Path, key: str) -> None:
    """Make the record of `key` one of other code (another behaviour version)."""
    path = store / "jobs" / f"{key}.json"
    record = json.loads(path.read_text())
    record["behaviour"] = "other"
    path.write_text(json.dumps(record))


def _record(store: Path, key: str) -> dict:
    return json.loads((store / "jobs" / f"{key}.json").read_text())


def test_closed_loop_runs_on_the_bench_runner_and_reruns_only_stale_records(
    tmp_path, tally, monkeypatch, capsys
):
    script = _script("closed_loop", monkeypatch)
    jobs = [
        FakeLoopJob(f"no_faults/{structure}/{loop}", seed, steps + seed, tally)
        for structure in ("tower", "wall")
        for loop, steps in (("closed", 110), ("open", 100))
        for seed in range(2)
    ]
    monkeypatch.setattr(script, "_jobs", lambda episodes: jobs)
    store, out = tmp_path / "store", tmp_path / "docs" / "results.json"
    argv = ["closed_loop.py", "--episodes", "2", "--jobs", "2", "--work", str(store)]
    monkeypatch.setattr(sys, "argv", [*argv, "--out", str(out)])

    script.main()
    first = capsys.readouterr().out
    report = json.loads(out.read_text())
    assert json.loads(first) == report
    assert list(report) == [
        "episodes",
        "fault_rate",
        "groups",
        "view_cost/tower",
        "view_cost/wall",
        "verdicts",
    ]
    assert (report["episodes"], report["fault_rate"]) == (2, script.RATE)
    group = report["groups"]["no_faults/wall/closed"]
    assert list(group) == GROUP_FIELDS
    assert (group["episodes"], group["mean_timesteps"], group["failures"]) == (2, 110.5, [])
    assert report["view_cost/tower"] == round(110.5 / 100.5 - 1, 4)
    assert report["verdicts"] == {
        "both_ok": 8,
        "missed": 0,
        "false_alarm": 0,
        "both_failed": 0,
        "hidden_in_place": 0,
        "hidden_out_of_place": 0,
        "agreement": 1.0,
    }
    for job in jobs:  # every episode is a record of the runner's store, by this code
        record = _record(store, job.key)
        assert record["kind"] == "closed_loop"
        assert record["behaviour"] == record["driver_behaviour"] == behaviour_version()
    assert [started(tally, job.key) for job in jobs] == [1] * len(jobs)

    script.main()  # the same code: every record is reused, nothing runs
    assert capsys.readouterr().out == first
    assert [started(tally, job.key) for job in jobs] == [1] * len(jobs)

    stale = jobs[3]
    _make_stale(store, stale.key)  # made by other code: that episode alone runs again
    script.main()
    captured = capsys.readouterr()
    assert captured.out == first
    assert "1 episodes kept by other code were run again" in captured.err
    assert [started(tally, job.key) for job in jobs] == [2 if job is stale else 1 for job in jobs]
    assert _record(store, stale.key)["behaviour"] == behaviour_version()


def test_baselines_run_on_the_bench_runner_and_rerun_only_stale_records(
    tmp_path, tally, monkeypatch, capsys
):
    script = _script("baselines", monkeypatch)
    jobs = [
        FakeBaselineJob(algo, structure, tally)
        for structure in ("tower", "wall")
        for algo in ("ddpg", "tqc")
    ]
    monkeypatch.setattr(script, "_jobs", lambda args: jobs)
    store, docs = tmp_path / "store", tmp_path / "docs"
    argv = ["baselines.py", "--jobs", "2", "--work", str(store), "--docs", str(docs)]
    monkeypatch.setattr(sys, "argv", argv)

    script.main()
    summary = json.loads((docs / "summary.json").read_text())
    assert list(summary) == ["command", "machine", "reports"]
    assert [(r["algo"], r["structure"]) for r in summary["reports"]] == [
        (job.algo, job.structure) for job in jobs
    ]
    for job in jobs:
        name = f"{job.algo}-{job.structure}"
        for suffix in (".json", ".csv", ".png", ".gif"):
            assert (docs / f"{name}{suffix}").is_file(), name + suffix
        record = _record(store, job.key)
        assert record["kind"] == "baseline"
        assert record["behaviour"] == record["driver_behaviour"] == behaviour_version()
    assert (docs / "comparison.png").stat().st_size > 0
    assert "ddpg  tower 4 steps  success 0.00" in capsys.readouterr().out

    script.main()  # the same code: nothing is trained again
    assert [started(tally, job.key) for job in jobs] == [1] * len(jobs)

    stale = jobs[2]
    _make_stale(store, stale.key)  # trained by other code: that run alone runs again
    script.main()
    assert "1 runs kept by other code were run again" in capsys.readouterr().err
    assert [started(tally, job.key) for job in jobs] == [2 if job is stale else 1 for job in jobs]
    reports = json.loads((docs / "summary.json").read_text())["reports"]
    assert [r["attempt"] for r in reports] == [2 if job is stale else 1 for job in jobs]
    assert json.loads((docs / "ddpg-wall.json").read_text())["attempt"] == 2


def test_the_closed_loop_jobs_are_named_by_all_their_settings_and_their_files(monkeypatch):
    script = _script("closed_loop", monkeypatch)
    jobs = script._jobs(2)
    assert len({job.key for job in jobs}) == len(jobs) == 2 * 3 * 2 + 5 * 2 + 2 * 2 * 1
    sizes = [job for job in jobs if job.name.startswith("sizes/")]
    assert sizes and all(len(job.inputs) == 8 for job in sizes)  # the structure file's bytes
    assert all(job.inputs == "" for job in jobs if job not in sizes)  # built-ins: the code's
    job = jobs[0]
    assert job.key.startswith("loop-no_faults-tower-closed-") and job.key.endswith("-s0")
    # another fault rate, or another version of a structure file: another job, never a record
    # of the old one
    other_rate = type(job)(job.name, job.structure, (("fault_rate", 0.3),), False, 0)
    other_file = type(job)(job.name, job.structure, job.options, False, 0, "0badf00d")
    assert len({job.key, other_rate.key, other_file.key}) == 3


def test_the_reliability_sizes_are_other_block_sizes_from_vision_and_truth(monkeypatch):
    monkeypatch.chdir(BENCHMARKS.parent)  # the structure files' paths are the repository's
    script = _script("reliability", monkeypatch)
    jobs = script.jobs({"sizes"}, 0, 0, size_layouts=2)
    assert len({job.key for job in jobs}) == len(jobs) == 2 * len(script.SIZES) * 2
    assert {job.seed for job in jobs} == {script.SIZE_SEEDS, script.SIZE_SEEDS + 1}
    assert all(len(job.inputs) == 8 for job in jobs)  # a new version of a file: new jobs
    states = {dict(job.options)["state"] for job in jobs}
    assert states == {"vision", "truth"}
    # runs whose looks read the simulator report no verdicts: theirs agree by construction
    record = {"seed": 1, "success": True, "timesteps": 10, "failure": None, "faults": []}
    record["inspections"] = [{"slot": "s1", "block": "B1", "robot_ok": True, "truth_ok": True}]
    assert script.group([record], truth=True)["verdicts"] is None
    assert script.group([record])["verdicts"]["both_ok"] == 1
