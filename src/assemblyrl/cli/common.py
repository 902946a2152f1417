"""What every command shares: the parser, the options declared once, the report on stdout.

The shared options (`--structure`, `--robot`, `--seed`, `--out`, `--json`) are declared by
`add_shared` alone; a command says which it takes and words their help for itself.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

LOG = logging.getLogger("assemblyrl.cli")
#: how the command line names a structure
STRUCTURES = "tower, wall, tower:N, wall:LxC, FILE"
#: the help of `--out` for a command writing a folder
OUT_FOLDER = "output folder (default: a new runs/<timestamp>/)"


class HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults in help, but not "None", "False", or one the help already says."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit code 2)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpWithDefaults)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        from assemblyrl.errors import ConfigError

        raise ConfigError(f"{self.prog}: {message}")


@dataclass(frozen=True)
class Option:
    """How one command words a shared option: its help, and its default (None: unset)."""

    help: str
    default: object = None


def add_shared(
    parser: argparse.ArgumentParser,
    structure: Option | None = None,
    robot: Option | None = None,
    seed: Option | None = None,
    out: Option | None = None,
    json: bool = True,
) -> None:
    """Declare the shared options a command takes (None: it does not take that one)."""
    if structure is not None:
        parser.add_argument("--structure", default=structure.default, help=structure.help)
    if robot is not None:
        parser.add_argument("--robot", default=robot.default, help=robot.help)
    if seed is not None:
        default = 0 if seed.default is None else seed.default
        parser.add_argument("--seed", type=int, default=default, help=seed.help)
    if out is not None:
        parser.add_argument("--out", type=Path, default=out.default, help=out.help)
    if json:
        parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def names(registry) -> str:
    return ", ".join(registry)


def flag(name: str) -> str:
    """The option of an argparse destination (`speed_scale` -> `--speed-scale`)."""
    return "--" + name.replace("_", "-")


def refuse_others(args: argparse.Namespace, backend: str, options: dict) -> None:
    """Refuse every option of `options` given (not at its default) with `--backend backend`."""
    from assemblyrl.errors import ConfigError

    for name, default in options.items():
        if getattr(args, name, default) != default:
            raise ConfigError(f"{flag(name)} does not apply to --backend {backend}")


def numbers(text: str, count: int, option: str) -> tuple[float, ...]:
    from assemblyrl.errors import ConfigError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise ConfigError(f"{option} takes {count} comma-separated numbers, not {text!r}")
    return values


def add_speed_scale(parser, default: float | None = 1.0, extra: str = "") -> None:
    parser.add_argument(
        "--speed-scale",
        type=float,
        default=default,
        help="multiply every speed, acceleration and jerk limit by this (0.01 <= F <= 1)" + extra,
    )


def add_kortex(parser) -> None:
    """The real arm's options (`--backend kortex`)."""
    parser.add_argument(
        "--backend", default="sim", help="sim, or kortex: a real Kinova Gen3 through Kortex"
    )
    parser.add_argument("--robot-ip", help="the Gen3's address (kortex)")
    parser.add_argument("--username", help="Kortex user (kortex; else ASSEMBLYRL_KORTEX_USER)")
    parser.add_argument(
        "--password", help="Kortex password (kortex; else ASSEMBLYRL_KORTEX_PASSWORD)"
    )


def add_safety(parser) -> None:
    """The real arm's safety limits."""
    parser.add_argument(
        "--workspace",
        help="kortex: XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX the tool point stays in (m, the arm's base "
        "frame; default: 0.15,0.70,-0.45,0.40,0.00,0.45)",
    )
    parser.add_argument(
        "--table-z", type=float, help="kortex: the table's height (m, base frame; default 0)"
    )
    parser.add_argument(
        "--action-timeout", type=float, help="kortex: stop the arm after an action this long (30 s)"
    )


def workspace(args: argparse.Namespace):
    """The safety box and table of `--workspace` / `--table-z` (defaults where not given)."""
    from assemblyrl.backends.kortex import Workspace

    box = Workspace()
    if args.workspace is not None:
        limits = numbers(args.workspace, 6, "--workspace")
        box = Workspace(limits[0::2], limits[1::2], box.table_z)
    if args.table_z is not None:
        box = Workspace(box.low, box.high, args.table_z)
    return box


#: the planning options `run` and `plan` share: flag -> argparse settings
PLANNING_OPTIONS = {
    "--time-limit": {
        "type": float,
        "help": "certified planner: seconds per plan; the best plan and bound by then "
        "(default: 60)",
    },
    "--policy": {
        "type": Path,
        "help": "policy planner: the trained policy file (default: the one shipped with "
        "assemblyrl)",
    },
    "--cost": {
        "help": "what cost-aware planners plan on: measured (in the cost lab, per scene) or "
        "learned (predicted from geometry; no measuring) (default: measured)",
    },
    "--pick-area": {
        "metavar": "CX,CY,SX,SY",
        "help": "where the loose blocks lie: centre and size in metres, within the arm's reach "
        "(default: --pick-area=-0.2,-0.2,0.36,0.27: with '=' before a minus); blocks that "
        "do not fit come in batches, a refill between them",
    },
}


def add_planning(parser) -> None:
    for option, settings in PLANNING_OPTIONS.items():
        parser.add_argument(option, **settings)


@contextlib.contextmanager
def json_stdout(enabled: bool) -> Iterator:
    """Keep stdout for the one JSON object: anything else (PyBullet's C prints) goes to stderr."""
    if not enabled:
        yield sys.stdout
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    out = os.fdopen(os.dup(saved), "w")
    try:
        yield out
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        out.flush()
        out.close()


def report(args: argparse.Namespace, work: Callable[[], dict], text: Callable[[dict], str]) -> int:
    """Do a command's work and print its report: one strict JSON object with --json (stdout
    then holds nothing else), else `text` of it (nothing where that is empty)."""
    from assemblyrl.outputs import dumps

    began = time.perf_counter()
    with json_stdout(args.json) as out:
        result = work()
        LOG.debug("%s: done in %.1f s", args.command, time.perf_counter() - began)
        line = dumps(result) if args.json else text(result).rstrip("\n")
        if line:
            out.write(line + "\n")
    return 0
