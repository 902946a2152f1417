"""What a command says on stderr besides its result: warnings, the package's log, progress.

Normally each warning is one line as it comes, and one that comes again (the same text, or the
same `AssemblyWarning.gist`: a cascade of one cause) is counted, and said once more at the end
with its count ("... (×23)"). `--quiet`: only results and errors (no warnings, no progress).
`--verbose`: every warning as it comes, and the `assemblyrl` log at debug level.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from collections import Counter
from collections.abc import Iterator

from assemblyrl.errors import AssemblyWarning

QUIET, NORMAL, VERBOSE = "quiet", "normal", "verbose"
#: the package's logger, which `--verbose` shows at debug level
LOG = logging.getLogger("assemblyrl")


def one_line(message: Warning | str, category: type[Warning]) -> str:
    text = " ".join(str(message).split())
    if not issubclass(category, AssemblyWarning):
        text = f"{category.__name__}: {text}"
    return text


class Messages:
    """Shows warnings as the mode says, counting each distinct one for the summary."""

    def __init__(self) -> None:
        self.mode = NORMAL
        self.counts: Counter[str] = Counter()

    def show(self, message, category, filename, lineno, file=None, line=None) -> None:
        """`warnings.showwarning`: the first of each gist now; repeats counted (or, verbose,
        shown too)."""
        text = one_line(message, category)
        gist = getattr(message, "gist", None) or text
        self.counts[gist] += 1
        if self.mode == VERBOSE or (self.mode == NORMAL and self.counts[gist] == 1):
            print(f"assemblyrl: warning: {text}", file=sys.stderr)

    def summary(self) -> list[str]:
        """One line per warning that came more than once, with its count."""
        if self.mode != NORMAL:
            return []
        return [
            f"assemblyrl: warning: {gist} (×{count})"
            for gist, count in self.counts.items()
            if count > 1
        ]


@contextlib.contextmanager
def speaking() -> Iterator[Messages]:
    """Route warnings through a `Messages` (its mode set once the options are parsed); on the
    way out, print the summary of repeated warnings, so it comes before an error line."""
    said = Messages()
    with warnings.catch_warnings():
        warnings.showwarning = said.show
        # the command line says every warning of its own, whatever filters its caller set
        warnings.simplefilter("always", AssemblyWarning)
        try:
            yield said
        finally:
            for text in said.summary():
                print(text, file=sys.stderr)


@contextlib.contextmanager
def in_mode(said: Messages, mode: str) -> Iterator[None]:
    """Set the mode for the command's work: progress off when quiet, the log on when verbose."""
    from assemblyrl.progress import silenced

    said.mode = mode
    handler, level = None, LOG.level
    if mode == VERBOSE:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("assemblyrl: debug: %(name)s: %(message)s"))
        LOG.addHandler(handler)
        LOG.setLevel(logging.DEBUG)
    try:
        with silenced(mode == QUIET):
            yield
    finally:
        if handler is not None:
            LOG.removeHandler(handler)
            LOG.setLevel(level)
