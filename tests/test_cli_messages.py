"""What the command line says besides its result: --version, --quiet / --verbose, repeated
warnings summed up, and progress while `plan` works."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from assemblyrl.cli import main
from assemblyrl.cli.messages import NORMAL, QUIET, VERBOSE, Messages
from assemblyrl.errors import AssemblyWarning, warn
from assemblyrl.planning.costs import MeasuredCost, MeasurementFailed
from assemblyrl.version import source_version, version

#: a warning (`--overwrite` without `--out`), then an error, before any work starts
WARNS_THEN_FAILS = ["run", "--structure", "tower:1", "--state", "truth", "--overwrite"]
WARNS_THEN_FAILS += ["--inject", "nope"]


def cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
    )


def test_version_is_the_installed_packages(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"assemblyrl {version()}\n"


def test_version_falls_back_to_the_source_tree(monkeypatch, tmp_path):
    import importlib.metadata

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    pyproject = tmp_path / "pyproject.toml"
    pyproject.write_text('[tool.x]\nversion = "9"\n[project]\nname = "a"\nversion = "1.2.3"\n')
    assert source_version(pyproject) == "1.2.3"
    assert source_version(tmp_path / "missing.toml") == "unknown"
    tree = source_version(Path(__file__).parents[1] / "pyproject.toml")
    assert version() == tree != "unknown"


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_says_only_the_error(capsys, where):
    argv = ["--quiet", *WARNS_THEN_FAILS] if where == "before" else [*WARNS_THEN_FAILS, "-q"]
    assert main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("assemblyrl: error: unknown fault kind")


def test_normal_says_the_warning_and_the_error(capsys):
    assert main(WARNS_THEN_FAILS) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("assemblyrl: warning: --overwrite has no effect without --out")
    assert lines[1].startswith("assemblyrl: error: unknown fault kind")


def test_verbose_adds_the_packages_debug_log(capsys):
    assert main(["--verbose", *WARNS_THEN_FAILS]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("assemblyrl: debug: assemblyrl.cli: run: {")
    assert any(line.startswith("assemblyrl: warning: --overwrite") for line in lines)
    assert lines[-1].startswith("assemblyrl: error: unknown fault kind")


def test_quiet_and_verbose_together_are_refused(capsys):
    assert main(["plan", "--quiet", "--verbose"]) == 2
    assert "not allowed with" in capsys.readouterr().err


class _Dropping:
    """A cost lab whose every pick drops the block: the moves after it cannot start."""

    ROOT = "the block slipped out of the fingers"

    def reach(self, location, block, slot):
        return 10.0

    def pick(self, block, slot):
        raise MeasurementFailed(self.ROOT, 5)

    def carry(self, block, slot):
        raise MeasurementFailed(f"the move before it failed: {self.ROOT}", 0, self.ROOT)

    def place(self, slot):
        raise MeasurementFailed(f"the move before it failed: {self.ROOT}", 0, self.ROOT)


def _summary(mode: str, work) -> list[str]:
    """Do `work` with its warnings shown as in `mode`; the summary of repeated ones."""
    said = Messages()
    said.mode = mode
    with warnings.catch_warnings():
        warnings.simplefilter("always", AssemblyWarning)
        warnings.showwarning = said.show
        work()
    return said.summary()


def test_a_cascade_of_cost_lab_failures_is_one_warning_with_its_count(capsys):
    cost = MeasuredCost(_Dropping)

    def measure():
        for slot in ("s1", "s2", "s3"):
            cost("home", "B1", slot)  # each: pick, carry, place fail (reach is fine)
        warn("--overwrite has no effect without --out")

    summary = _summary(NORMAL, measure)
    lines = capsys.readouterr().err.splitlines()
    assert len(cost.failures) == 7  # one pick (grasp 0, whatever the slot), 3 carries, 3 places
    assert len(lines) == 2 and "pick B1|0 failed in the cost lab" in lines[0]
    assert lines[1] == "assemblyrl: warning: --overwrite has no effect without --out"
    assert summary == [
        "assemblyrl: warning: moves that failed in the cost lab from one failure "
        f"({_Dropping.ROOT}); each is charged a penalty, none is cached (×7)"
    ]


def test_the_same_warning_again_is_counted_and_verbose_shows_each(capsys):
    def twice():
        warn("a cache was rebuilt")
        warn("a  cache was\nrebuilt")  # the same, once on one line

    assert _summary(NORMAL, twice) == ["assemblyrl: warning: a cache was rebuilt (×2)"]
    assert len(capsys.readouterr().err.splitlines()) == 1
    assert _summary(VERBOSE, twice) == []
    assert len(capsys.readouterr().err.splitlines()) == 2
    assert _summary(QUIET, twice) == []
    assert capsys.readouterr().err == ""


def test_the_summary_comes_before_the_error_line(capsys, monkeypatch):
    import assemblyrl.cli.plan as plan_command

    def failing(args):
        for k in range(23):
            warn(f"carry B{k} failed", gist="carries failed")
        from assemblyrl.errors import ConfigError

        raise ConfigError("stopped")

    monkeypatch.setattr(plan_command, "command", failing)
    assert main(["plan"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "assemblyrl: warning: carry B0 failed",
        "assemblyrl: warning: carries failed (×23)",
        "assemblyrl: error: stopped",
    ]


PLAN = ["plan", "--structure", "tower:1", "--planner", "fixed", "--cost", "learned"]


def test_plan_shows_progress_on_a_terminal_and_not_when_quiet():
    shown = cli(*PLAN, "--json", env={"FORCE_COLOR": "1"})  # rich: stderr counts as a terminal
    assert shown.returncode == 0, shown.stderr
    assert "planning" in shown.stderr and "1/1 batches" in shown.stderr
    assert shown.stdout.count("\n") == 1  # the JSON object alone
    quiet = cli(*PLAN, "--quiet", env={"FORCE_COLOR": "1"})
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.startswith("fixed: B1->")
