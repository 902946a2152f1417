"""Where runs write, and how.

Every file is written to a temporary name, then renamed, so a reader sees the old file or the
new one. Every output location is checked before any work starts (`check_output_file`,
`check_output_dir`, `RunDirectory`), so a path that cannot be written costs the user nothing,
and JSON is always strict (no NaN or Infinity, which strict parsers reject).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import weakref
from collections.abc import Iterable
from datetime import datetime
from pathlib import Path

from assemblyrl.errors import ConfigError

try:
    import fcntl
except ImportError:  # Windows: the exclusive claim file alone keeps two runs apart
    fcntl = None

#: the file a run holds an OS lock on while it writes into its folder (the lock goes with
#: the process, so a run that crashed leaves no stale lock behind)
LOCK_FILE = ".assemblyrl-lock"


def strict_json(value: object) -> object:
    """`value` with every non-finite float replaced by None (JSON `null`)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def dumps(value: object, indent: int | None = None) -> str:
    """Standard JSON text of `value`: non-finite numbers become null, never NaN."""
    return json.dumps(strict_json(value), indent=indent, allow_nan=False)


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
    return atomic_write_text(path, dumps(value, indent=2) + "\n")


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe(folder: Path, option: str, target: Path) -> None:
    """Create and remove a file in `folder`: the only test of writability that never lies."""
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".assemblyrl-probe-"):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(f"{option} {target}: cannot write in {folder} ({reason})") from None


def _check_parents(path: Path, option: str) -> None:
    existing = _nearest_existing(path.parent)
    if not existing.is_dir():
        raise ConfigError(f"{option} {path}: {existing} is a file, not a folder")
    _probe(existing, option, path)


def check_output_file(path: Path, option: str, suffix: str | None = None) -> Path:
    """Refuse an output file that could not be written, before any work starts.

    Args:
        path: the file to be written (missing parent folders will be created).
        option: the option that named it, for the message.
        suffix: the required extension (e.g. ".png"), if any.
    """
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise ConfigError(f"{option} must name a {suffix} file, got {path}")
    if path.is_dir():
        raise ConfigError(f"{option} {path} is a folder; name a file")
    if path.exists() and not path.is_file():
        raise ConfigError(f"{option} {path} exists and is not a regular file")
    _check_parents(path, option)
    return path


def check_output_dir(path: Path, option: str) -> Path:
    """Refuse an output folder that is a file or could not be written, before work starts."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path} exists and is not a folder")
    if path.is_dir():
        _probe(path, option, path)
    else:
        _check_parents(path, option)
    return path


def distinct_outputs(paths: Iterable[tuple[str, Path | None]]) -> None:
    """Refuse two options that name the same output file (one would overwrite the other)."""
    seen: dict[Path, str] = {}
    for option, path in paths:
        if path is None:
            continue
        resolved = Path(path).resolve()
        if resolved in seen:
            raise ConfigError(f"{seen[resolved]} and {option} both name {path}")
        seen[resolved] = option


class RunDirectory:
    """A run's output folder, checked up front and written as the run goes.

    A folder that already holds files is refused unless `overwrite` is set; then the files a
    previous run wrote there (`owned`) are removed when the run starts, and nothing else is.
    The run holds a lock on the folder (`LOCK_FILE`) from `start` until it ends (`release`, or
    the process's end), and claims the first of them (created exclusively), so two runs never
    write into one folder: a run given the same `--out` as one running is refused, with
    `--overwrite` too, and a default folder (`default_run_dir`) taken meanwhile is replaced by
    a fresh one. Episode
    records are appended to a JSON-lines file as they finish, so a run that is interrupted or
    crashes keeps every episode it finished.
    """

    def __init__(
        self,
        path: Path | None,
        owned: Iterable[str],
        overwrite: bool = False,
        option: str = "--out",
    ) -> None:
        self.default = path is None
        self.option = "the default run folder" if self.default else option
        self.path = check_output_dir(default_run_dir() if path is None else Path(path), self.option)
        self.owned = tuple(owned)
        self.overwrite = overwrite and not self.default  # a fresh folder has nothing to replace
        self._lock = None
        if not self.overwrite:
            self._refuse_files()

    def _refuse_files(self) -> None:
        names = sorted(p.name for p in self.path.iterdir()) if self.path.is_dir() else []
        names = [name for name in names if name != LOCK_FILE]
        if names:
            shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
            raise ConfigError(
                f"{self.option} {self.path} already holds files ({shown}); choose a new folder "
                "or pass --overwrite"
            )

    def start(self) -> Path:
        """Create and claim the folder (removing a previous run's files if overwriting)."""
        for _ in range(100):
            self.path.mkdir(parents=True, exist_ok=True)
            if self._locked():
                if self.overwrite:  # only now: a run still writing there keeps its files
                    self._remove_owned()
                elif not self.default:
                    self._refuse_files()  # files may have arrived since the check
                taken = self.default and any(p.name != LOCK_FILE for p in self.path.iterdir())
                if not taken and self._claim():
                    return self.path
                self.release()
            if not self.default:
                raise ConfigError(f"{self.option} {self.path}: another run is writing there")
            self.path = default_run_dir(self.path.parent)
        raise ConfigError(f"cannot find a free run folder beside {self.path}")

    def _locked(self) -> bool:
        """Take the folder's lock; False if another run holds it."""
        if fcntl is None:
            return True
        handle = open(self.path / LOCK_FILE, "a")  # noqa: SIM115  (held until the run ends)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            return False
        self._lock = handle
        self._release = weakref.finalize(self, handle.close)  # closing it releases the lock
        return True

    def release(self) -> None:
        """Let the folder go (the run has ended); another run may write there now."""
        if self._lock is not None:
            self._release()
            self._lock = None

    def _claim(self) -> bool:
        if not self.owned:
            return True
        try:
            os.close(os.open(self.path / self.owned[0], os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return False
        return True

    def _remove_owned(self) -> None:
        for name in self.owned:
            target = self.path / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()

    def append_jsonl(self, name: str, value: object) -> None:
        """Append one JSON line and flush it to disk (it survives a crash after this call)."""
        with open(self.path / name, "a", encoding="utf-8") as handle:
            handle.write(dumps(value) + "\n")
            handle.flush()
            os.fsync(handle.fileno())

    def write_json(self, name: str, value: object) -> Path:
        return atomic_write_json(self.path / name, value)

    def write_bytes(self, name: str | Path, data: bytes) -> Path:
        """Write a file in the folder (an absolute `name` is written where it says)."""
        return atomic_write_bytes(self.path / name, data)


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
