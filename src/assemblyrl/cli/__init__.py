"""`assemblyrl`: the command line.

Every subcommand is a module of this package (`run`, `detect`, `calibrate`, `plan`, `train`,
`compare`, `baseline`, `bench`) whose `add` declares its options and whose handler builds its
stage's typed request, which checks its own options before any work starts; the options they
share are declared once (`common.add_shared`). A user mistake (`AssemblyError`, a bad option,
an output that cannot be written) prints one line on stderr and exits with code 2, a harmless
oddity one warning line (`messages`). Ctrl-C or SIGTERM stops a command with exit code 130;
`run` keeps the episodes it finished.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading

from assemblyrl.cli import baseline, bench, calibrate, compare, detect, plan, run, train
from assemblyrl.cli.common import LOG, Parser
from assemblyrl.cli.messages import NORMAL, QUIET, VERBOSE, in_mode, speaking
from assemblyrl.errors import ArmFault, AssemblyError

EXIT_FAULT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: the commands, in the order `--help` lists them
COMMANDS = (run, detect, calibrate, plan, train, compare, baseline, bench)


class _ShowVersion(argparse.Action):
    """`--version`: the installed package's version (or the source tree's), then exit 0."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        kwargs.update(nargs=0, default=argparse.SUPPRESS)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from assemblyrl.version import version

        print(f"assemblyrl {version()}")
        parser.exit()


def _add_modes(parser: argparse.ArgumentParser, default) -> None:
    """`--quiet` / `--verbose`, before the command or after it (there: no default, so a
    command's parser does not undo what was given before it)."""
    modes = parser.add_mutually_exclusive_group()
    modes.add_argument(
        "-q",
        "--quiet",
        dest="mode",
        action="store_const",
        const=QUIET,
        default=default,
        help="only results and errors: no warnings, no progress",
    )
    modes.add_argument(
        "-v",
        "--verbose",
        dest="mode",
        action="store_const",
        const=VERBOSE,
        default=default,
        help="every warning as it comes, and the package's log at debug level",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="assemblyrl", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action=_ShowVersion, help="print the version and exit")
    _add_modes(parser, NORMAL)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add(sub)
    for command_parser in sub.choices.values():
        _add_modes(command_parser, argparse.SUPPRESS)
    return parser


def _terminate(signum, frame) -> None:
    # SIGTERM takes the same path as Ctrl-C: the current episode is abandoned, the rest kept.
    raise KeyboardInterrupt


def _os_error_line(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"cannot write or read {where}{exc.strerror or exc}"


def _reader_left() -> int:
    # Point stdout at /dev/null so the interpreter's final flush does not fail again.
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


def _command(argv: list[str] | None) -> int:
    """Parse, then run the command in its mode; repeated warnings are summed up on the way out
    (before an error line, which stays the last)."""
    with speaking() as said:
        args = build_parser().parse_args(argv)
        with in_mode(said, args.mode):
            options = {k: v for k, v in vars(args).items() if k not in ("handler", "mode")}
            LOG.debug("%s: %s", args.command, options)
            return args.handler(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `assemblyrl` console script."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    try:
        return _command(argv)
    except AssemblyError as exc:
        print(f"assemblyrl: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except ArmFault as exc:  # the real arm was stopped; its record is written
        print(f"assemblyrl: arm stopped: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_FAULT
    except BrokenPipeError:  # `assemblyrl ... | head`: the reader left, nothing to report
        return _reader_left()
    except SystemExit as exc:  # rich exits 1 itself when stdout's reader has left
        if isinstance(exc.__context__, BrokenPipeError):
            return _reader_left()
        raise
    except OSError as exc:  # a disk that filled up or a folder removed under a running command
        print(f"assemblyrl: error: {_os_error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        print(f"assemblyrl: {exc if str(exc) else 'interrupted'}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
