"""Where runs write, and how: every file is written to a temporary name, then renamed."""

from __future__ import annotations

import json
import os
import tempfile
from datetime import datetime
from pathlib import Path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` so a reader sees the old file or the new one, never a mix.

    Missing parent folders are created. Raises OSError when the folder cannot be written
    (callers turn that into their own error naming the file).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file private to the user; results are ordinary files.
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, value: object) -> Path:
    return atomic_write_text(path, json.dumps(value, indent=2) + "\n")


def default_run_dir(root: str | os.PathLike = "runs") -> Path:
    """`runs/<timestamp>/`, unique even for two runs started in the same second."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    candidate, n = Path(root) / stamp, 1
    while candidate.exists():
        n += 1
        candidate = Path(root) / f"{stamp}-{n}"
    return candidate


def cache_dir() -> Path:
    """Where fitted calibrations and measured cost tables are kept between runs.

    `$ASSEMBLYRL_CACHE` if set, else ~/.cache/assemblyrl.
    """
    root = os.environ.get("ASSEMBLYRL_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "assemblyrl"
