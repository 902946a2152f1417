"""Calibration demonstrations: block centre in pixels and the arm displacement that reached it.

A user records their own in the lab, as the paper did (50 of them): put a block down, note
its detected centre, jog the arm from the observation pose to above the block, note the
displacement. The CSV file has the header ``x_px,y_px,dx_m,dy_m`` (other columns are
ignored) and one demonstration per row.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.errors import CalibrationError
from assemblyrl.outputs import atomic_write_text as write_text_atomic

#: The CSV columns, in the order they are written.
COLUMNS = ("x_px", "y_px", "dx_m", "dy_m")
#: Fewest demonstrations that determine the linear model.
MIN_DEMONSTRATIONS = 3


@dataclass(frozen=True)
class Demonstrations:
    """Paired samples; the arrays are read-only.

    Attributes:
        pixels: ``(N, 2)`` block centres (x_px, y_px).
        displacements: ``(N, 2)`` arm displacements (dx_m, dy_m) in metres.
    """

    pixels: np.ndarray
    displacements: np.ndarray

    def __post_init__(self) -> None:
        for name in ("pixels", "displacements"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise CalibrationError(
                    f"Demonstrations.{name} has shape {arr.shape}; expected (N, 2)"
                )
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if len(self.pixels) != len(self.displacements):
            raise CalibrationError(
                f"{len(self.pixels)} pixel rows but {len(self.displacements)} displacement rows"
            )

    def __len__(self) -> int:
        return len(self.pixels)


def _parse_row(path: Path, line: int, row: dict[str, str]) -> list[float]:
    values = []
    for column in COLUMNS:
        text = (row.get(column) or "").strip()
        try:
            value = float(text)
        except ValueError:
            raise CalibrationError(
                f"{path}: row {line}, column {column}: {text!r} is not a number"
            ) from None
        if not math.isfinite(value):
            raise CalibrationError(f"{path}: row {line}, column {column}: {text!r} is not finite")
        values.append(value)
    return values


def load_demonstrations_csv(path: str | Path) -> Demonstrations:
    """Read demonstrations from a CSV file with header ``x_px,y_px,dx_m,dy_m``.

    Blank lines are skipped. Row numbers in errors are the file's line numbers (the header
    is line 1).

    Raises:
        CalibrationError: the file is missing or unreadable, a column is missing, a value is
            not a finite number (naming the row and column), or there are fewer than 3 rows.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise CalibrationError(f"demonstration file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"cannot read demonstration file {path}: {exc}") from None
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in reader.fieldnames or []]
    reader.fieldnames = header
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise CalibrationError(
            f"{path}: missing column(s) {', '.join(missing)}; the header must contain "
            f"{','.join(COLUMNS)}"
        )
    rows = []
    for row in reader:
        if not any((v or "").strip() for v in row.values() if isinstance(v, str)):
            continue
        rows.append(_parse_row(path, reader.line_num, row))
    if len(rows) < MIN_DEMONSTRATIONS:
        raise CalibrationError(
            f"{path}: {len(rows)} demonstration row(s); at least {MIN_DEMONSTRATIONS} are "
            "needed to fit the model"
        )
    data = np.array(rows)
    return Demonstrations(pixels=data[:, :2], displacements=data[:, 2:])


def save_demonstrations_csv(demos: Demonstrations, path: str | Path) -> Path:
    """Write demonstrations as CSV (atomically) with the header ``x_px,y_px,dx_m,dy_m``.

    Values are written with ``repr`` precision, so loading gives the same floats back.

    Raises:
        CalibrationError: the file cannot be written.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for (x, y), (dx, dy) in zip(demos.pixels, demos.displacements, strict=True):
        writer.writerow([repr(float(v)) for v in (x, y, dx, dy)])
    try:
        return write_text_atomic(path, out.getvalue())
    except OSError as exc:
        raise CalibrationError(f"cannot write demonstration file {path}: {exc.strerror}") from None
