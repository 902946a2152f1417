"""Progress on stderr: the console every long stage draws its bar or spinner on.

Rich draws a live bar only where stderr is a terminal (`Console.is_terminal`), so a pipe or a
log file gets at most a bar's last frame, and stdout stays free for results (`--json`).
`silenced()` turns every bar off, for the command line's `--quiet`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    SpinnerColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
)
from rich.text import Text

_silent = False


def console() -> Console:
    """A rich console on stderr, quiet while `silenced`."""
    return Console(stderr=True, quiet=_silent)


@contextlib.contextmanager
def silenced(enabled: bool = True) -> Iterator[None]:
    """No progress drawn while inside (with `enabled`; else nothing changes)."""
    global _silent
    before = _silent
    _silent = before or enabled
    try:
        yield
    finally:
        _silent = before


class _Reading(ProgressColumn):
    """A column showing what a function says each time the bar redraws (no callbacks needed:
    the work only keeps a count, which the bar reads)."""

    def __init__(self, read: Callable[[], str]) -> None:
        super().__init__()
        self.read = read

    def render(self, task: Task) -> Text:
        return Text(self.read())


@contextlib.contextmanager
def counting(
    description: str, total: int, status: Callable[[], str] = str, unit: str = "batches"
) -> Iterator[Callable[[], None]]:
    """A spinner and a bar of `total` steps on stderr, with `status()` and the time elapsed;
    gone when done. Yields the function that advances it one step."""
    columns = (
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn(f"{{task.completed:.0f}}/{{task.total:.0f}} {unit}"),
        _Reading(status),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console(), transient=True) as progress:
        task = progress.add_task(description, total=total)
        yield lambda: progress.advance(task)
