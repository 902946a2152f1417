"""Reading the files the package takes as input: one check for every reader.

Every reader (structure files, calibration models, demonstration CSVs, images, caches) gets
its bytes through `read_input_file`, which refuses a missing path, a folder, a pipe or device,
an unreadable or oversized file with one line naming the file; `quote` and `show_path` keep
what messages print short and on one line.
"""

from __future__ import annotations

import os
import reprlib
import stat

from assemblyrl.errors import AssemblyError

_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = 80
_SHORT.maxlist = _SHORT.maxdict = _SHORT.maxtuple = 6
_SHORT.maxlevel = 3


def quote(value: object, limit: int = 80) -> str:
    """`repr(value)` cut to at most `limit` characters, on one line, for error messages."""
    text = " ".join(_SHORT.repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def show_path(path: str | os.PathLike[str]) -> str:
    """A path as messages print it: as is, or escaped if it holds control characters."""
    text = os.fsdecode(path)
    return text if text.isprintable() else ascii(text)


_NOT_REGULAR = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"))
_NOT_REGULAR += ((stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def read_input_file(
    path: str | os.PathLike[str], what: str, error: type[AssemblyError], max_bytes: int
) -> bytes:
    """The bytes of a regular file the package reads as input, refused with one clear line.

    Args:
        path: the file.
        what: what the file should be, for messages (e.g. "structure file").
        error: the exception class raised for every problem.
        max_bytes: larger files are refused before they are read.

    Raises:
        error: naming the file, for a missing path, a folder, a pipe or device, a file that
            cannot be read, or one larger than `max_bytes`.
    """
    name, article = show_path(path), "an" if what[0] in "aeiou" else "a"
    try:
        # O_NONBLOCK: opening a FIFO nobody writes to returns at once instead of hanging.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise error(f"{name}: not found: no such {what}") from None
    except (OSError, ValueError) as exc:
        if os.path.isdir(path):  # Windows refuses to open folders at all
            raise error(f"{name}: is a folder, not {article} {what}") from None
        raise error(f"{name}: cannot open the {what}: {_reason(exc)}") from None
    try:
        _check_regular(os.fstat(fd), name, what, error, max_bytes)
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(max_bytes + 1)  # +1: a file that grew since fstat is refused too
    except OSError as exc:
        raise error(f"{name}: cannot read the {what}: {_reason(exc)}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise error(f"{name}: {_too_large(len(data), what, max_bytes)}")
    return data


def _check_regular(
    info: os.stat_result, name: str, what: str, error: type[AssemblyError], max_bytes: int
) -> None:
    article = "an" if what[0] in "aeiou" else "a"
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{name}: is a folder, not {article} {what}")
    for test, kind in _NOT_REGULAR:
        if test(info.st_mode):
            raise error(f"{name}: is {kind}, not a regular file; give {article} {what}")
    if info.st_size > max_bytes:
        raise error(f"{name}: {_too_large(info.st_size, what, max_bytes)}")


def _reason(exc: Exception) -> str:
    return " ".join(str(getattr(exc, "strerror", None) or exc or type(exc).__name__).split())


def _too_large(size: int, what: str, limit: int) -> str:
    return f"{size / 2**20:.1f} MiB is too large for a {what} (at most {limit / 2**20:.1f} MiB)"
