"""The behaviour version: derived from the files that determine results, blind to those that
only present them (the command line, the bench's report), to line endings and to caches."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from assemblyrl import provenance
from assemblyrl.provenance import PACKAGE, behaviour_version, determining_files, digest


@pytest.fixture
def copy(tmp_path) -> Path:
    """A copy of the package's source, to change."""
    root = tmp_path / "assemblyrl"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_the_version_is_the_packages_digest_computed_once():
    version = behaviour_version()
    assert len(version) == provenance.DIGITS and int(version, 16) >= 0
    assert version == digest(PACKAGE) and behaviour_version() is version  # once
    names = {p.relative_to(PACKAGE).as_posix() for p in determining_files()}
    assert {"sim/world.py", "experiments/bench/jobs.py", "planning/models/policy.pt"} <= names
    assert "experiments/bench/report.py" not in names and "cli.py" not in names


def test_a_copy_hashes_alike_and_a_change_to_the_simulator_or_a_model_changes_it(copy):
    assert digest(copy) == digest(PACKAGE)
    world = copy / "sim" / "world.py"
    world.write_text(world.read_text() + "# one more line\n")
    assert digest(copy) != digest(PACKAGE)
    world.write_bytes((PACKAGE / "sim" / "world.py").read_bytes())
    model = copy / "planning" / "models" / "policy.pt"
    model.write_bytes(model.read_bytes() + b"\0")
    assert digest(copy) != digest(PACKAGE)


@pytest.mark.parametrize(
    "changed",
    ["cli.py", "cli/bench.py", "experiments/bench/report.py", "experiments/bench/plots.py"],
)
def test_a_change_that_only_presents_results_keeps_it(copy, changed):
    path = copy / changed
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("print('worded otherwise')\n")
    (copy / "sim" / "__pycache__").mkdir()
    (copy / "sim" / "__pycache__" / "world.cpython-311.pyc").write_bytes(b"cache")
    assert digest(copy) == digest(PACKAGE)


def test_line_endings_do_not_count(copy):
    loop = copy / "tasks.py"
    loop.write_bytes(loop.read_bytes().replace(b"\n", b"\r\n"))
    assert digest(copy) == digest(PACKAGE)


def test_a_new_module_counts(copy):
    (copy / "sim" / "extra.py").write_text("X = 1\n")
    assert digest(copy) != digest(PACKAGE)


def test_every_file_the_package_ships_is_hashed():
    """pyproject's package-data lies in the data folders the version covers."""
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    if not pyproject.exists():
        pytest.skip("no source checkout")
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    patterns = tomllib.loads(pyproject.read_text())["tool"]["setuptools"]["package-data"]
    for pattern in patterns["assemblyrl"]:
        assert any(pattern.startswith(f"{folder}/") for folder in provenance.DATA), pattern
