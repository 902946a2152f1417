"""The Python API: `build` assembles a structure in simulation as `assemblyrl run` does.

`build` is `assemblyrl run` without the command line: the same `RunRequest` (so the same
defaults, the same checks, the same one-line errors naming the option as the command line
spells it), the same run folder, the same `RunResult` (what `--json` prints). Its options and
their defaults are RunRequest's fields, read from it, never written out twice.

Importing `assemblyrl` does not import this module (nor PyBullet): `assemblyrl.build` loads it
on first use.
"""

from __future__ import annotations

import inspect
from dataclasses import MISSING, fields

from assemblyrl.errors import ConfigError
from assemblyrl.experiments.run_report import RunResult
from assemblyrl.experiments.runs import RunRequest, run_and_report
from assemblyrl.progress import silenced
from assemblyrl.structures.io import StructureSpec

#: build()'s options: RunRequest's fields, with their defaults (structure is the first)
OPTIONS = {field.name: field for field in fields(RunRequest)}


def build(structure: StructureSpec = OPTIONS["structure"].default, **options) -> RunResult:
    """Assemble `structure` in a simulated cell, as `assemblyrl run` does with the same options.

    Args:
        structure: a built-in's name (``"tower"``, ``"wall:3x5"``), a structure file (a str or
            a `pathlib.Path`) or a `Structure`.
        **options: any of `assemblyrl run`'s, by RunRequest's field names (`robot`, `state`,
            `planner`, `seed`, `episodes`, `out`, ...; see the signature for their defaults),
            plus `progress` (default True: the progress bars on a terminal's stderr, as the
            command line draws them; False: none).

    Returns:
        The run's `RunResult`: `success` (every episode built the structure), `records` (per
        episode: success, timesteps, order, inspections, ...), `summary`, `out` (the run's
        folder, as the command line writes it: a new one under ``runs/`` unless `out` is given),
        and `to_json()` (what ``assemblyrl run --json`` prints).

    Raises:
        ConfigError: an unknown option or a bad value, before any work.
        StructureError: a structure that cannot be read or built by the robot, before any
            episode.
        AssemblyError: any other mistake in the input (a calibration file that cannot be read).
        Interrupted: Ctrl-C; the episodes finished are kept in the run's folder.
    """
    progress = options.pop("progress", True)
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ConfigError(
            f"build() has no option {unknown[0]!r}; its options: "
            f"{', '.join(name for name in OPTIONS if name != 'structure')}, progress"
        )
    request = RunRequest(structure=structure, **options)
    with silenced(not progress):
        return run_and_report(request, quiet=True)


def _signature() -> inspect.Signature:
    """build()'s signature as `help()` and editors show it: RunRequest's fields and defaults."""
    parameters = []
    for name, field in OPTIONS.items():
        kind = inspect.Parameter.KEYWORD_ONLY
        if name == "structure":
            kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
        default = field.default
        if default is MISSING:
            factory = field.default_factory
            default = inspect.Parameter.empty if factory is MISSING else factory()
        parameters.append(inspect.Parameter(name, kind, default=default, annotation=field.type))
    parameters.append(
        inspect.Parameter(
            "progress", inspect.Parameter.KEYWORD_ONLY, default=True, annotation="bool"
        )
    )
    return inspect.Signature(parameters, return_annotation="RunResult")


build.__signature__ = _signature()  # type: ignore[attr-defined]
