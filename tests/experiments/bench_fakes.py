"""Jobs for the bench runner's tests: they count their attempts in files (workers are other
processes), fail or die on the attempts they are told to, and return a known number."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from assemblyrl.experiments.bench.jobs import Result


@dataclass(frozen=True)
class Squared(Result):
    value: int


@dataclass(frozen=True)
class SquareJob:
    """n squared; raises on the attempts in `fail_on`, exits its worker on those in `die_on`
    (attempts counted from 1 in `tally`)."""

    kind: ClassVar[str] = "square"
    returns: ClassVar[type[Result]] = Squared
    n: int
    tally: str
    fail_on: tuple[int, ...] = ()
    die_on: tuple[int, ...] = ()

    @property
    def key(self) -> str:
        return f"square-{self.n}"

    def run(self, work: Path) -> Squared:
        attempt = attempts(self.tally, self.n) + 1
        with open(Path(self.tally) / f"{self.n}-{attempt}", "w"):
            pass
        if attempt in self.die_on:
            os._exit(3)  # the worker process dies, as one killed or out of memory would
        if attempt in self.fail_on:
            raise RuntimeError(f"attempt {attempt} of {self.n} fails")
        return Squared(self.n * self.n)


def attempts(tally: str, n: int) -> int:
    """How many times job `n` has started."""
    return sum(1 for p in Path(tally).iterdir() if p.name.startswith(f"{n}-"))
