"""Which code made a result: the package's behaviour version.

A bench record, a cached cost table or a cached calibration is only as good as the code that
made it. `behaviour_version()` names that code: a short SHA-256 over every file of the
package that can change a result (its Python modules and the models and robot assets it
ships), derived from their bytes, never bumped by hand. The files that only present results
(the command line, the bench's report, tables and plots, overlays) are left out, so
rewording a report or a help text does not throw away hours of finished jobs, while a change
to the simulator, the loop, the planners, vision or a job's own code does.

Only line endings are normalised (a checkout on Windows hashes as one on Linux); everything
else, comments and whitespace included, counts: telling a harmless edit from one that
changes behaviour is not something a hash can do, and erring towards a rerun is the honest
side.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

#: the package's own folder
PACKAGE = Path(__file__).resolve().parent
#: files and folders (relative to the package, POSIX) that only present results: changing
#: them changes no number a job, a cost table or a calibration produces
PRESENTATION = frozenset(
    {
        "cli.py",
        "cli",
        "experiments/bench/__init__.py",  # the bench's driver: options, folder, progress
        "experiments/bench/grid.py",  # which jobs a grid holds, not what each returns
        "experiments/bench/runner.py",  # where and when jobs run, not what they return
        "experiments/bench/report.py",
        "experiments/bench/tables.py",
        "experiments/bench/plots.py",
        "vision/draw.py",  # overlays on pictures
    }
)
#: folders whose every file ships with the package (pyproject's package-data) and is hashed
DATA = ("sim/robots/assets", "planning/models")
#: text files, whose line endings are normalised (everything else is hashed byte for byte)
TEXT = frozenset({".py", ".json", ".urdf", ".xml", ".yaml", ".yml", ".txt", ".csv"})
#: how many hex digits of the digest name a version
DIGITS = 12


def determining_files(root: Path = PACKAGE) -> list[Path]:
    """The files under `root` (a copy of the package) that determine results, sorted by
    their POSIX path relative to `root`."""
    found = []
    for path in root.rglob("*"):
        if not path.is_file():
            continue
        rel = path.relative_to(root)
        parts = rel.parts
        if "__pycache__" in parts or any(p.startswith(".") for p in parts):
            continue
        if any("/".join(parts[:k]) in PRESENTATION for k in range(1, len(parts) + 1)):
            continue
        data = any(rel.as_posix().startswith(f"{folder}/") for folder in DATA)
        if path.suffix == ".py" or data:
            found.append(rel)
    return [root / rel for rel in sorted(found, key=lambda r: r.as_posix())]


def digest(root: Path = PACKAGE) -> str:
    """The behaviour version of the package copy at `root` (uncached; see
    `behaviour_version`)."""
    sha = hashlib.sha256()
    for path in determining_files(root):
        content = path.read_bytes()
        if path.suffix in TEXT:  # one line ending everywhere
            content = content.replace(b"\r\n", b"\n")
        name = path.relative_to(root).as_posix().encode()
        # name and length first, so no two different file sets hash alike
        sha.update(b"%d:%s:%d:" % (len(name), name, len(content)))
        sha.update(content)
    return sha.hexdigest()[:DIGITS]


@functools.cache
def behaviour_version() -> str:
    """The behaviour version of the code this process runs (computed once per process).

    Bench records and the cost and calibration caches carry it; one made by code with
    another version is not reused.
    """
    return digest(PACKAGE)
