"""Demonstration CSV files: round trip and the errors a user gets for a bad file."""

from __future__ import annotations

import numpy as np
import pytest

from assemblyrl.errors import CalibrationError
from assemblyrl.vision.calibrate import (
    Demonstrations,
    load_demonstrations_csv,
    save_demonstrations_csv,
)


def test_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    demos = Demonstrations(rng.uniform(0, 640, (7, 2)), rng.normal(0, 0.1, (7, 2)))
    path = save_demonstrations_csv(demos, tmp_path / "demos.csv")
    assert path.read_text().splitlines()[0] == "x_px,y_px,dx_m,dy_m"
    loaded = load_demonstrations_csv(path)
    np.testing.assert_array_equal(loaded.pixels, demos.pixels)
    np.testing.assert_array_equal(loaded.displacements, demos.displacements)
    assert len(loaded) == 7


def test_column_order_extra_columns_blank_lines_and_spaces(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text(
        "note, dy_m ,dx_m,y_px,x_px\na,0.2,0.1,20,10\n\nb,0.4,0.3,40,30\nc, 0.6,0.5,60,50\n"
    )
    demos = load_demonstrations_csv(path)
    np.testing.assert_array_equal(demos.pixels, [[10, 20], [30, 40], [50, 60]])
    np.testing.assert_array_equal(demos.displacements, [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])


def test_arrays_are_read_only():
    demos = Demonstrations(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError):
        demos.pixels[0, 0] = 1.0


def test_missing_file(tmp_path):
    with pytest.raises(CalibrationError, match="not found"):
        load_demonstrations_csv(tmp_path / "none.csv")


def test_missing_column_is_named(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("x_px,y_px,dx_m\n1,2,3\n4,5,6\n7,8,9\n")
    with pytest.raises(CalibrationError, match="missing column\\(s\\) dy_m") as info:
        load_demonstrations_csv(path)
    assert str(path) in str(info.value)


def test_non_number_names_row_and_column(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("x_px,y_px,dx_m,dy_m\n1,2,0.1,0.2\n3,4,oops,0.2\n5,6,0.1,0.2\n")
    with pytest.raises(CalibrationError, match="row 3, column dx_m: 'oops' is not a number"):
        load_demonstrations_csv(path)


def test_empty_cell_and_infinity_are_errors(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("x_px,y_px,dx_m,dy_m\n1,2,0.1,0.2\n3,,0.1,0.2\n5,6,0.1,0.2\n")
    with pytest.raises(CalibrationError, match="row 3, column y_px"):
        load_demonstrations_csv(path)
    path.write_text("x_px,y_px,dx_m,dy_m\n1,2,0.1,inf\n3,4,0.1,0.2\n5,6,0.1,0.2\n")
    with pytest.raises(CalibrationError, match="row 2, column dy_m: 'inf' is not finite"):
        load_demonstrations_csv(path)


@pytest.mark.parametrize("rows", [0, 2])
def test_fewer_than_three_rows(tmp_path, rows):
    path = tmp_path / "d.csv"
    path.write_text("x_px,y_px,dx_m,dy_m\n" + "1,2,0.1,0.2\n" * rows)
    with pytest.raises(CalibrationError, match=f"{rows} demonstration row\\(s\\); at least 3"):
        load_demonstrations_csv(path)


def test_empty_file_reports_missing_columns(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("")
    with pytest.raises(CalibrationError, match="missing column"):
        load_demonstrations_csv(path)
