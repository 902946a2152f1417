"""Progress on stderr: the console every long stage draws its bar or spinner on.

Rich draws a live bar only where stderr is a terminal (`Console.is_terminal`), so a pipe or a
log file gets at most a bar's last frame, and stdout stays free for results (`--json`).
`silenced()` turns every bar off, for the command line's `--quiet`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rich.console import Console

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
