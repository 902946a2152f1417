"""The package's exceptions.

`AssemblyError` subclasses mark user mistakes (a bad file, a bad image, an unreachable target, a
missing optional dependency): the CLI prints their message as one line and exits with code 2.
Their messages name the thing that is wrong and, where there is one, the fix.
"""

from __future__ import annotations


class AssemblyError(Exception):
    """Base class of every error caused by the user's input or setup."""


class StructureError(AssemblyError):
    """A structure file or definition is invalid."""


class ImageError(AssemblyError):
    """An image could not be read or is not usable."""


class CalibrationError(AssemblyError):
    """A calibration file or demonstration set is invalid."""


class PlanningError(AssemblyError):
    """A sequencing problem, plan or planner setting is invalid."""


class ConfigError(AssemblyError):
    """A command-line option or configuration value is invalid."""


#: where pip finds the CPU build of torch on any machine
TORCH_CPU_INDEX = "https://download.pytorch.org/whl/cpu"


class MissingDependencyError(AssemblyError):
    """An optional dependency is not installed."""

    def __init__(self, package: str, extra: str) -> None:
        # assemblyrl installs from its clone, not from PyPI; and torch from PyPI is the
        # multi-GB CUDA build unless the CPU one is asked for by its index
        install = f"pip install -e '.[{extra}]' in the assemblyrl clone"
        if package == "torch":
            install = f"pip install torch --index-url {TORCH_CPU_INDEX}, then {install}"
        super().__init__(f"{package} is not installed; install it with: {install}")


class ArmFault(Exception):
    """A real arm was stopped mid-run: an aborted action, a timeout, a lost link, a pose
    refused by the safety limits. Not a user mistake: the CLI prints it and exits with 1."""


class AssemblyWarning(UserWarning):
    """Something harmless the user should know: an ignored option, a cache recomputed.

    The CLI prints each as one line on stderr (`assemblyrl: warning: ...`), and a warning that
    comes again (the same text, or the same `gist`) once more at the end, with its count.

    Attributes:
        gist: what warnings of one cause share (default: the whole text), so a cascade of
            them (every move after one failed grasp) is counted as one.
    """

    def __init__(self, message: str = "", gist: str | None = None) -> None:
        super().__init__(message)
        self.gist = " ".join(str(message if gist is None else gist).split())


def warn(message: str, gist: str | None = None) -> None:
    """Issue an `AssemblyWarning` (one line; the CLI prints it on stderr).

    Args:
        message: the warning, naming the thing and the fix.
        gist: what the warnings of the same cause share (see `AssemblyWarning.gist`).
    """
    import warnings

    warnings.warn(AssemblyWarning(message, gist), stacklevel=2)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a command; the message says what was kept."""
