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
from assemblyrl.inputs import quote, read_input_file, show_path
from assemblyrl.outputs import atomic_write_text as write_text_atomic

#: The CSV columns, in the order they are written.
COLUMNS = ("x_px", "y_px", "dx_m", "dy_m")
#: Fewest demonstrations that determine the linear model.
MIN_DEMONSTRATIONS = 3
#: Largest demonstration file read: a million rows; the paper used 50.
MAX_CSV_BYTES = 64 << 20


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


#: Largest magnitude a column may hold: pixel coordinates of any sane image, and arm
#: displacements far beyond any arm's reach (m); larger values are typos or unit mistakes,
#: and would overflow the fit.
LIMITS = {"x_px": 1e5, "y_px": 1e5, "dx_m": 10.0, "dy_m": 10.0}


def _parse_row(name: str, line: int, columns: dict[str, int], cells: list[str]) -> list[float]:
    values = []
    for column in COLUMNS:
        text = cells[columns[column]].strip()
        try:
            value = float(text)
        except ValueError:
            raise CalibrationError(
                f"{name}: row {line}, column {column}: {quote(text)} is not a number"
            ) from None
        if not math.isfinite(value):
            raise CalibrationError(
                f"{name}: row {line}, column {column}: {quote(text)} is not finite"
            )
        if abs(value) > LIMITS[column]:
            raise CalibrationError(
                f"{name}: row {line}, column {column}: {quote(text)} is out of range "
                f"(at most {LIMITS[column]:g} in size; displacements are in metres)"
            )
        values.append(value)
    return values


def load_demonstrations_csv(path: str | Path) -> Demonstrations:
    """Read demonstrations from a CSV file with header ``x_px,y_px,dx_m,dy_m``.

    Blank lines are skipped. Row numbers in errors are the file's line numbers (the header
    is line 1).

    Raises:
        CalibrationError: one line naming the file: it is missing, a folder or a pipe,
            unreadable or not text; a column is missing or repeated; a row has more or fewer
            cells than the header; a value is not a finite number (naming the row and
            column); or there are fewer than 3 rows.
    """
    name = show_path(path)
    data = read_input_file(path, "demonstration file", CalibrationError, MAX_CSV_BYTES)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CalibrationError(
            f"{name}: not a text file (byte {exc.start} is not UTF-8); demonstrations are CSV"
        ) from None
    rows = list(_csv_rows(name, text))
    if not rows:
        raise CalibrationError(
            f"{name}: the file is empty: missing column(s) {', '.join(COLUMNS)}; the header "
            f"must contain {','.join(COLUMNS)}"
        )
    columns = _header(name, rows[0][1])
    values = [
        _parse_row(name, line, columns, _cells(name, line, cells, rows[0][1]))
        for line, cells in rows[1:]
    ]
    if len(values) < MIN_DEMONSTRATIONS:
        raise CalibrationError(
            f"{name}: {len(values)} demonstration row(s); at least {MIN_DEMONSTRATIONS} are "
            "needed to fit the model"
        )
    array = np.array(values)
    return Demonstrations(pixels=array[:, :2], displacements=array[:, 2:])


def _csv_rows(name: str, text: str):
    """(line number, cells) of each non-blank CSV record; csv's own errors as one line."""
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        for cells in reader:
            if any(cell.strip() for cell in cells):
                yield reader.line_num, cells
    except csv.Error as exc:  # a NUL byte, a field past csv's size limit
        raise CalibrationError(
            f"{name}: line {reader.line_num} is not valid CSV: {quote(str(exc))}"
        ) from None


def _header(name: str, cells: list[str]) -> dict[str, int]:
    """The position of each needed column in the header."""
    header = [cell.strip() for cell in cells]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise CalibrationError(
            f"{name}: missing column(s) {', '.join(missing)}; the header must contain "
            f"{','.join(COLUMNS)}, got {quote(','.join(header))}"
        )
    repeated = [c for c in COLUMNS if header.count(c) > 1]
    if repeated:
        raise CalibrationError(f"{name}: column {repeated[0]} appears more than once in the header")
    return {column: header.index(column) for column in COLUMNS}


def _cells(name: str, line: int, cells: list[str], header: list[str]) -> list[str]:
    # A short row would read as empty cells, a long one drop values that belong to no column;
    # empty cells past the header (a trailing comma) are harmless.
    if len(cells) < len(header) or any(cell.strip() for cell in cells[len(header) :]):
        raise CalibrationError(
            f"{name}: row {line} has {len(cells)} cells but the header has {len(header)}"
        )
    return cells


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
