"""`assemblyrl bench`: the paper's tables, and ours, from real runs on one machine or on Ray.

The grid (`grid.py`) is a list of independent jobs (`jobs.py`): executed episodes of every
high-level planner, trained low-level baselines, calibrations, the detector's accuracy,
Q-learning's convergence and the planners' scaling. The runner (`runner.py`) runs them in local
processes or as Ray tasks and keeps each finished one on disk, so a rerun of the same command
goes on where the last one stopped; a record made by other code (its behaviour version,
`assemblyrl.provenance`, is not this code's) is stale and its job runs again. The report
(`tables.py`, `report.py`, `plots.py`) is made from whatever is finished: `RESULTS.md`, CSV
files and PNG plots in the output folder, written again after an interruption too.
"""

from __future__ import annotations

import contextlib
import json
import re
import statistics
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from assemblyrl import provenance
from assemblyrl.errors import ConfigError, Interrupted
from assemblyrl.experiments.bench import plots, report
from assemblyrl.experiments.bench.grid import GRIDS, Grid
from assemblyrl.experiments.bench.runner import (
    Backend,
    JobStore,
    LocalBackend,
    Outcome,
    RayBackend,
    code_commit,
    machine,
    run_jobs,
)
from assemblyrl.outputs import atomic_write_json, atomic_write_text, check_output_dir
from assemblyrl.progress import console as progress_console
from assemblyrl.validation import require_choice, require_int, require_number

BACKENDS = {"local": "processes on this machine", "ray": "Ray tasks (the `ray` extra)"}
MAX_WORKERS = 4096
#: the file that marks a folder as a bench's (and says which grid it holds)
MARKER = "bench.json"
#: the file a running bench locks (one bench per folder)
LOCK = ".lock"
#: a Ray cluster's address: the head's GCS (HOST:PORT), a Ray Client one, or a running local one
RAY_ADDRESS = re.compile(
    r"auto|(ray://)?([A-Za-z0-9_.\-]+|\[[0-9a-fA-F:.]+\]):(?P<port>[0-9]{1,5})"
)
#: how often RESULTS.md is written while jobs run (and at the end, and on an interruption)
REPORT_EVERY_S = 300.0


@dataclass(frozen=True)
class BenchRequest:
    """The options of `assemblyrl bench`, checked when made (the folder and extras too).

    Attributes:
        quick: the small grid (minutes) instead of the full one (hours).
        out: the folder; None: runs/bench (runs/bench-quick). A folder a bench of the same
            grid wrote is gone on with; any other folder must be empty or new.
        backend: "local" or "ray".
        ray_address: a running Ray cluster's address; None: a local Ray (ray only).
        workers: jobs at once; None: every CPU here (local) or in the cluster (ray).
        budget_min: minutes this invocation may take: a job starts only if the mean time of
            the finished jobs of its kind (none yet: no estimate, it starts) ends it within
            them; jobs in flight always finish, the rest wait for the next invocation. None:
            no limit.
        grid: a grid of one's own instead of the named one (tests).
        report_only: run nothing: write the report from every record in the folder, those
            made by other code (stale) too, and say how many those are. The folder must
            hold a bench of this grid.
    """

    quick: bool = False
    out: Path | None = None
    backend: str = "local"
    ray_address: str | None = None
    workers: int | None = None
    budget_min: float | None = None
    grid: Grid | None = None
    report_only: bool = False

    def __post_init__(self) -> None:
        require_choice("backend", self.backend, BACKENDS)
        if self.ray_address is not None:
            if self.backend != "ray":
                raise ConfigError("--ray-address needs --backend ray")
            form = RAY_ADDRESS.fullmatch(self.ray_address)
            if not form or (form.group("port") and int(form.group("port")) > 65535):
                raise ConfigError(
                    f"--ray-address {self.ray_address!r}: expected HOST:PORT, [IPv6]:PORT, "
                    "ray://HOST:PORT or auto"
                )
        if self.workers is not None:
            require_int("--workers", self.workers, 1, MAX_WORKERS)
        if self.budget_min is not None:
            require_number("--budget", self.budget_min, positive=True)
        if self.report_only:
            self._check_folder()
            if not (self.folder / MARKER).is_file():
                raise ConfigError(f"--out {self.folder}: no bench there ({MARKER}) to report on")
            return
        if self.backend == "ray":
            from assemblyrl.experiments.bench.runner import _import_ray

            _import_ray()
        from assemblyrl.baselines.sb3 import require_extra

        require_extra()  # the baselines and the policy planner need torch and SB3
        self._check_folder()

    @property
    def the_grid(self) -> Grid:
        return self.grid or GRIDS["quick" if self.quick else "full"]

    @property
    def folder(self) -> Path:
        if self.out is not None:
            return Path(self.out)
        return Path("runs") / ("bench-quick" if self.quick else "bench")

    @property
    def command(self) -> str:
        """The command that makes this grid in this folder (--budget only splits the work
        into invocations, each listed in the report with its own budget)."""
        parts = ["assemblyrl bench"] + (["--quick"] if self.quick else [])
        parts += ["--out", str(self.folder), "--backend", self.backend]
        if self.ray_address is not None:
            parts += ["--ray-address", self.ray_address]
        if self.workers is not None:
            parts += ["--workers", str(self.workers)]
        return " ".join(parts)

    def _check_folder(self) -> None:
        folder = check_output_dir(self.folder, "--out")
        if not folder.is_dir() or all(p.name == LOCK for p in folder.iterdir()):
            return  # new, empty, or left with only the lock by a bench that could not start
        marker = folder / MARKER
        try:
            grid = json.loads(marker.read_text(encoding="utf-8"))["grid"]
        except (OSError, ValueError, KeyError, TypeError):
            raise ConfigError(
                f"--out {folder} holds files and no bench ({MARKER}); name a new or empty folder"
            ) from None
        if grid != self.the_grid.name:
            raise ConfigError(
                f"--out {folder} holds the {grid} grid's jobs, not the {self.the_grid.name} "
                "one; name another folder"
            )


@dataclass(frozen=True)
class BenchSummary:
    """What a bench invocation did and where its report is."""

    out: str
    grid: str
    backend: str
    workers: int
    jobs: int
    done: int
    resumed: int
    failed: int
    wall_s: float
    files: tuple[str, ...]
    deferred: int = 0  # not started this time: past --budget
    #: records on disk made by code of another behaviour version: run again (reported
    #: as they are with `report_only`)
    stale: int = 0
    report_only: bool = False

    def to_json(self) -> dict:
        from dataclasses import asdict

        return asdict(self)

    def text(self) -> str:
        state = "complete" if self.done == self.jobs else f"{self.done} of {self.jobs} jobs"
        failed = f", {self.failed} failed (listed in RESULTS.md)" if self.failed else ""
        if self.deferred:
            failed += f", {self.deferred} left for the next run (--budget)"
        if self.report_only:
            stale = f", {self.stale} of them by other code (stale)" if self.stale else ""
            return (
                f"bench {self.grid}: report only, {self.done} of {self.jobs} jobs on disk"
                f"{stale}; report: {Path(self.out) / 'RESULTS.md'}"
            )
        stale = f", {self.stale} made by other code run again" if self.stale else ""
        return (
            f"bench {self.grid}: {state}{failed}; {self.resumed} found done on disk{stale}; "
            f"{self.wall_s / 60:.1f} min on {self.workers} {self.backend} workers; "
            f"report: {Path(self.out) / 'RESULTS.md'}"
        )


def bench(request: BenchRequest) -> BenchSummary:
    """Run what the grid still lacks, then write the report from every finished job.

    An interruption (Ctrl-C, SIGTERM) stops the jobs in flight; the finished ones stay on disk
    and the report is written from them before `Interrupted` goes on. Any other error of the
    run writes the report too before it goes on.
    """
    grid, folder = request.the_grid, request.folder
    if request.report_only:
        return _report_only(request, grid, folder)
    folder.mkdir(parents=True, exist_ok=True)
    with _only_bench_in(folder):
        backend = _backend(request, folder)  # an unreachable cluster: nothing written
        try:
            earlier = _mark(folder, grid)
            return _bench(request, grid, folder, backend, earlier)
        finally:
            backend.close()


@contextlib.contextmanager
def _only_bench_in(folder: Path) -> Iterator[None]:
    """Hold the folder's lock: two benches in one folder would run every job twice."""
    import fcntl

    with open(folder / LOCK, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(
                f"--out {folder}: another bench is running there; wait for it or stop it"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _backend(request: BenchRequest, folder: Path) -> Backend:
    if request.backend == "ray":
        return RayBackend(request.workers, request.ray_address)
    return LocalBackend(request.workers or _cpus(), folder / "logs")


def _mark(folder: Path, grid: Grid) -> tuple[report.Invocation, ...]:
    """Mark the folder as this grid's; the invocations that worked on it before."""
    earlier = _earlier(folder)
    _write_marker(folder, grid, earlier)
    return earlier


def _earlier(folder: Path) -> tuple[report.Invocation, ...]:
    """The invocations that worked on the folder before, as its marker lists them."""
    try:
        runs = json.loads((folder / MARKER).read_text(encoding="utf-8")).get("invocations", [])
        return tuple(report.Invocation.from_json(r) for r in runs)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return ()  # a new folder (or one an older bench marked)


def _write_marker(folder: Path, grid: Grid, runs: tuple[report.Invocation, ...]) -> None:
    marker = {"grid": grid.name, "invocations": [asdict(r) for r in runs]}
    atomic_write_json(folder / MARKER, marker)


def _bench(request, grid: Grid, folder: Path, backend: Backend, earlier) -> BenchSummary:
    stages = grid.stages()
    planned = sum(len(s) for s in stages)
    store = JobStore(folder, code_commit())
    run = _Run(request, grid, backend, planned, earlier)
    outcome = run.outcome
    try:
        with _progress() as progress:
            task = progress.add_task(f"bench {grid.name}", total=planned, running=0, failed=0)

            def on_change(done: int, running: int, failed: int) -> None:
                progress.update(task, completed=done, running=running, failed=failed)
                if time.monotonic() - run.written >= REPORT_EVERY_S:  # a report to look at
                    run.write()

            run_jobs(stages, store, backend, on_change, outcome, run.may_start)
    except KeyboardInterrupt:
        run.write()
        raise Interrupted(
            f"interrupted with {len(outcome.results)} of {planned} jobs done; they are kept in "
            f"{folder / 'jobs'} and RESULTS.md shows them; run the same command to go on"
        ) from None
    except BaseException:
        run.write()  # what finished is reported; the error goes on
        raise
    files = run.write()
    return BenchSummary(
        str(folder),
        grid.name,
        backend.name,
        backend.workers,
        planned,
        len(outcome.results),
        outcome.resumed,
        len(outcome.failed),
        round(time.monotonic() - run.start, 1),
        files,
        len(outcome.deferred),
        outcome.stale,
    )


def _report_only(request: BenchRequest, grid: Grid, folder: Path) -> BenchSummary:
    """The report of every record in `folder`, whatever code made them; nothing runs and
    no invocation is added."""
    with _only_bench_in(folder):
        earlier = _earlier(folder)
        store = JobStore(folder, code_commit())
        run = _Run(request, grid, None, sum(len(s) for s in grid.stages()), earlier)
        for job in (j for stage in grid.stages() for j in stage):
            found = store.load(job)
            if found is not None:
                run.outcome.results[job.key] = found
                run.outcome.resumed += 1
                run.outcome.stale += not store.current(found)
        files = run.write()
    outcome = run.outcome
    return BenchSummary(
        str(folder),
        grid.name,
        "none",
        0,
        run.planned,
        len(outcome.results),
        outcome.resumed,
        0,
        round(time.monotonic() - run.start, 1),
        files,
        stale=outcome.stale,
        report_only=True,
    )


class _Run:
    """This invocation: its results so far, and the report written from them (`backend`
    None: a report only, which adds no invocation)."""

    def __init__(self, request, grid: Grid, backend: Backend | None, planned: int, earlier) -> None:
        self.request, self.grid, self.backend, self.planned = request, grid, backend, planned
        self.earlier = earlier
        self.outcome = Outcome()
        self.start = time.monotonic()
        self.started = datetime.now(timezone.utc).isoformat(timespec="seconds")
        self.written = self.start

    def may_start(self, job) -> bool:
        """Whether `job` is expected to end within --budget (always, without one)."""
        budget = self.request.budget_min
        if budget is None:
            return True
        left = self.start + 60 * budget - time.monotonic()
        kind = [s.seconds for s in self.outcome.results.values() if type(s.result) is job.returns]
        return left > 0 and (statistics.fmean(kind) if kind else 0.0) <= left

    def invocation(self) -> report.Invocation:
        ran = len(self.outcome.results) - self.outcome.resumed
        wall = round(time.monotonic() - self.start, 1)
        host = machine()["host"]
        return report.Invocation(
            self.started,
            wall,
            self.backend.name,
            self.backend.workers,
            host,
            ran,
            self.request.budget_min,
        )

    def write(self) -> tuple[str, ...]:
        folder, outcome = self.request.folder, self.outcome
        invocations = self.earlier
        if self.backend is not None:
            invocations = (*self.earlier, self.invocation())
            _write_marker(folder, self.grid, invocations)
        written = report.write_csvs(folder, self.grid, outcome)
        drawn = plots.draw(folder, self.grid, outcome)
        commits = tuple(sorted({s.commit for s in outcome.results.values() if s.commit}))
        behaviours = tuple(
            sorted({s.behaviour or report.UNKNOWN for s in outcome.results.values()})
        )
        header = report.Header(
            self.request.command,
            machine(),
            commits,
            self.planned,
            invocations,
            behaviours=behaviours,
            behaviour=provenance.behaviour_version(),
            stale=outcome.stale if self.backend is None else 0,
        )
        atomic_write_text(folder / "RESULTS.md", report.markdown(header, self.grid, outcome, drawn))
        self.written = time.monotonic()
        return tuple(
            str(p) for p in [folder / "RESULTS.md", *written, *(folder / d for d in drawn)]
        )


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def _progress() -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("done · {task.fields[running]} running · {task.fields[failed]} failed"),
        TimeElapsedColumn(),
        console=progress_console(),
    )
