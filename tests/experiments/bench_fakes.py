"""Jobs for the bench runner's tests: they count their attempts in files (workers are other
processes), fail or die on the attempts they are told to, and return a known number."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from assemblyrl.experiments.bench.jobs import BaselineResult, RecordResult, Result


@dataclass(frozen=True)
class Squared(Result):
    value: int


@dataclass(frozen=True)
class SquareJob:
    """n squared after `sleep` s; raises on the attempts in `fail_on`, exits its worker on
    those in `die_on` (attempts counted from 1 in `tally`)."""

    kind: ClassVar[str] = "square"
    returns: ClassVar[type[Result]] = Squared
    n: int
    tally: str
    fail_on: tuple[int, ...] = ()
    die_on: tuple[int, ...] = ()
    sleep: float = 0.0  # seconds of work before the result
    wait_for: int | None = None  # on its first attempt, start work once job `wait_for` has

    @property
    def key(self) -> str:
        return f"square-{self.n}"

    def run(self, work: Path) -> Squared:
        attempt = attempts(self.tally, self.n) + 1
        with open(Path(self.tally) / f"{self.n}-{attempt}", "w"):
            pass
        deadline = time.monotonic() + 60
        while attempt == 1 and self.wait_for is not None and time.monotonic() < deadline:
            if attempts(self.tally, self.wait_for):
                break
            time.sleep(0.05)
        if attempt in self.die_on:
            os._exit(3)  # the worker process dies, as one killed or out of memory would
        time.sleep(self.sleep)
        if attempt in self.fail_on:
            raise RuntimeError(f"attempt {attempt} of {self.n} fails")
        return Squared(self.n * self.n)


def attempts(tally: str, n: int) -> int:
    """How many times job `n` has started."""
    return sum(1 for p in Path(tally).iterdir() if p.name.startswith(f"{n}-"))


def started(tally: str, key: str) -> int:
    """How many times the job of `key` has started (jobs that count by key)."""
    return sum(1 for p in Path(tally).iterdir() if p.name.startswith(f"{key}@"))


def _start(tally: str, key: str) -> int:
    attempt = started(tally, key) + 1
    (Path(tally) / f"{key}@{attempt}").touch()
    return attempt


@dataclass(frozen=True)
class FakeLoopJob:
    """An episode of `benchmarks/closed_loop.py`'s groups without the simulator: a record of
    the fields the script reads, `timesteps` long (and one placement both verdicts call in)."""

    kind: ClassVar[str] = "closed_loop"
    returns: ClassVar[type[Result]] = RecordResult
    name: str
    seed: int
    timesteps: int
    tally: str

    @property
    def key(self) -> str:
        return f"fake-{self.name.replace('/', '-')}-s{self.seed}"

    def run(self, work: Path) -> RecordResult:
        _start(self.tally, self.key)
        inspection = {
            "slot": "s1",
            "block": "A",
            "robot_ok": True,
            "truth_ok": True,
            "reason": None,
            "at_timestep": 1,
        }
        record = {
            "seed": self.seed,
            "success": True,
            "timesteps": self.timesteps,
            "extra_timesteps": 0,
            "failure": None,
            "faults": [],
            "inspections": [inspection],
        }
        return RecordResult(record)


@dataclass(frozen=True)
class FakeBaselineJob:
    """A run of `benchmarks/baselines.py` without training: the files `assemblyrl baseline`
    leaves in its folder (`work/<key>`), the report saying which attempt wrote it."""

    kind: ClassVar[str] = "baseline"
    returns: ClassVar[type[Result]] = BaselineResult
    algo: str
    structure: str
    tally: str

    @property
    def key(self) -> str:
        return f"fake-baseline-{self.algo}-{self.structure}"

    def run(self, work: Path) -> BaselineResult:
        import json

        attempt = _start(self.tally, self.key)
        folder = work / self.key
        folder.mkdir(parents=True, exist_ok=True)
        report = {
            "algo": self.algo,
            "structure": self.structure,
            "timesteps": 4,
            "success_rate": 0.0,
            "mean_reward": -3.0,
            "train_steps_per_s": 2.0,
            "projected_hours_50m": 1.0,
            "attempt": attempt,
        }
        (folder / "report.json").write_text(json.dumps(report))
        rows = [f"{t},-1.0,2,0.0,0.1" for t in (2, 4)]
        header = "timesteps,episode_reward,episode_length,success,wall_s"
        (folder / "curve.csv").write_text("\n".join([header, *rows]) + "\n")
        (folder / "curve.png").write_bytes(b"png")
        (folder / "evaluation.gif").write_bytes(b"gif")
        return BaselineResult(0.0, -3.0, 2.0, None, 0.0, 1, 2, ((4.0, -1.0, 0.0),), 0.1)


@dataclass(frozen=True)
class LeftoverJob:
    """Leaves a file in its work folder (as a baseline leaves its checkpoints) and returns
    1 if an earlier run had left it there, 0 if it started with nothing."""

    kind: ClassVar[str] = "leftover"
    returns: ClassVar[type[Result]] = Squared
    n: int

    @property
    def key(self) -> str:
        return f"leftover-{self.n}"

    def run(self, work: Path) -> Squared:
        folder = work / self.key
        left = (folder / "left").exists()
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "left").touch()
        return Squared(int(left))
