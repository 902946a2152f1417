"""The package's version: the installed distribution's, else the source tree's pyproject."""

from __future__ import annotations

import re
from pathlib import Path

#: the project table's version line in pyproject.toml
_VERSION_LINE = re.compile(r'^version\s*=\s*"([^"]+)"', re.MULTILINE)


def version() -> str:
    """The version of the assemblyrl installed, or of the source tree it runs from."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    try:
        return installed("assemblyrl")
    except PackageNotFoundError:
        return source_version(Path(__file__).resolve().parents[2] / "pyproject.toml")


def source_version(pyproject: Path) -> str:
    """The `[project]` version in `pyproject` ("unknown" where there is none)."""
    try:
        text = pyproject.read_text(encoding="utf-8")
    except OSError:
        return "unknown"
    project = text.partition("[project]")[2].split("\n[", 1)[0]
    found = _VERSION_LINE.search(project)
    return found.group(1) if found else "unknown"
