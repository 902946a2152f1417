"""Jobs for the bench runner's tests: they count their attempts in files (workers are other
processes), fail or die on the attempts they are told to, and return a known number."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from assemblyrl.experiments.bench.jobs import RecordResult, Result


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
