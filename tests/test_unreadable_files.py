"""Every file the package reads: a bad one raises the package's error, one line naming it.

Each reader is tried on the same filesystem defects (a missing path, a folder, a pipe, a
device, a file that cannot be read or is too large, an empty file, binary garbage), then on
the content defects of its own format.
"""

from __future__ import annotations

import errno
import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import assemblyrl.structures.io as structure_io
import assemblyrl.vision.calibrate as calibrate
import assemblyrl.vision.demonstrations as demonstrations
import assemblyrl.vision.image as image
from assemblyrl.errors import CalibrationError, ImageError, StructureError
from assemblyrl.structures import load_structure, resolve_structure
from assemblyrl.vision.calibrate import load_model
from assemblyrl.vision.demonstrations import load_demonstrations_csv
from assemblyrl.vision.image import load_image

# reader, its error, a suffix, the module constant bounding the file size
READERS = {
    "structure": (load_structure, StructureError, ".yaml", (structure_io, "MAX_STRUCTURE_BYTES")),
    "model": (load_model, CalibrationError, ".json", (calibrate, "MAX_MODEL_BYTES")),
    "demos": (load_demonstrations_csv, CalibrationError, ".csv", (demonstrations, "MAX_CSV_BYTES")),
    "image": (load_image, ImageError, ".png", (image, "MAX_IMAGE_BYTES")),
}
SLOT = "{id: a, position: [0.0, 0.0, 0.0075]}"
GOOD = {
    "structure": f"slots: [{SLOT}]\n".encode(),
    "model": b'{"kind": "linear", "coefficients": [[0.0005, 0, -0.1], [0, -0.0005, 0.1]]}',
    "demos": b"x_px,y_px,dx_m,dy_m\n1,2,0.1,0.2\n3,5,0.1,0.2\n5,1,0.3,0.2\n",
}


def refuse(reader: str, path: Path, pattern: str | None = None) -> str:
    """The reader's message for `path`: its own error, one line, naming the file."""
    load, error, _, _ = READERS[reader]
    with pytest.raises(error, match=pattern) as info:
        load(path)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message
    assert str(path) in message
    assert len(message) < 300, message  # quotes at most ~80 characters of what it found
    return message


def bad_file(tmp_path: Path, reader: str, content: bytes) -> Path:
    path = tmp_path / f"bad{READERS[reader][2]}"
    path.write_bytes(content)
    return path


@pytest.mark.parametrize("reader", READERS)
def test_a_missing_file(tmp_path, reader):
    refuse(reader, tmp_path / f"missing{READERS[reader][2]}", "not found")


@pytest.mark.parametrize("reader", READERS)
def test_a_folder(tmp_path, reader):
    folder = tmp_path / f"folder{READERS[reader][2]}"
    folder.mkdir()
    refuse(reader, folder, "is a folder")


@pytest.mark.parametrize("reader", READERS)
def test_a_named_pipe_is_refused_without_waiting_for_a_writer(tmp_path, reader):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no named pipes on this platform")
    fifo = tmp_path / f"pipe{READERS[reader][2]}"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []

    def read() -> None:
        try:
            refuse(reader, fifo, "named pipe")
        except BaseException as exc:  # re-raised in the test's thread
            outcome.append(exc)
        else:
            outcome.append(None)

    worker = threading.Thread(target=read, daemon=True)
    worker.start()
    worker.join(timeout=5)
    if worker.is_alive():  # unblock the reader so the test run can go on
        with open(fifo, "wb"):
            pass
        pytest.fail("the reader blocked on a named pipe")
    if outcome[0] is not None:
        raise outcome[0]


@pytest.mark.parametrize("reader", READERS)
def test_a_device(reader):
    if not Path(os.devnull).exists() or os.name == "nt":
        pytest.skip("no /dev/null")
    refuse(reader, Path(os.devnull), "character device")


@pytest.mark.parametrize("reader", READERS)
def test_a_file_that_cannot_be_read(tmp_path, reader, monkeypatch):
    path = bad_file(tmp_path, reader, b"x")
    real_open = os.open

    def denied(name, *args, **kwargs):  # chmod 000 does not stop root, which CI may be
        if os.fspath(name) == os.fspath(path):
            raise PermissionError(errno.EACCES, "Permission denied", os.fspath(name))
        return real_open(name, *args, **kwargs)

    monkeypatch.setattr(os, "open", denied)
    refuse(reader, path, "Permission denied")


@pytest.mark.parametrize("reader", READERS)
def test_a_file_over_the_size_limit_is_not_read(tmp_path, reader, monkeypatch):
    module, constant = READERS[reader][3]
    monkeypatch.setattr(module, constant, 1000)
    refuse(reader, bad_file(tmp_path, reader, b"0" * 5000), "too large")


@pytest.mark.parametrize("reader", READERS)
def test_an_empty_file(tmp_path, reader):
    refuse(reader, bad_file(tmp_path, reader, b""), "empty")


@pytest.mark.parametrize("reader", READERS)
def test_binary_garbage(tmp_path, reader):
    garbage = np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes()
    refuse(reader, bad_file(tmp_path, reader, garbage))


@pytest.mark.parametrize("reader", ["structure", "model", "demos"])
def test_truncated_text(tmp_path, reader):
    good = GOOD[reader]
    bad_file(tmp_path, reader, good)
    assert READERS[reader][0](tmp_path / f"bad{READERS[reader][2]}")  # whole, it loads
    refuse(reader, bad_file(tmp_path, reader, good[: len(good) * 2 // 3]))


@pytest.mark.parametrize("reader", ["structure", "model", "demos"])
def test_a_long_text_file_is_quoted_not_printed(tmp_path, reader):
    """A few lines like /etc/passwd: the message quotes a little of it, on one line."""
    passwd = "".join(f"user{i}:x:{i}:{i}:User {i}:/home/user{i}:/bin/bash\n" for i in range(200))
    message = refuse(reader, bad_file(tmp_path, reader, passwd.encode()))
    assert message.count("/bin/bash") <= 2  # the whole file has 200


# -- structure files -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "text", "pattern"),
    [
        ("deep.yaml", "[" * 20000 + "]" * 20000, "nested too deeply"),
        ("deep.json", "[" * 20000 + "]" * 20000, "nested too deeply"),
        (
            "digits.json",
            '{"slots": [{"id": "a", "position": [' + "9" * 5000 + "]}]}",
            "unreadable value",
        ),
        ("digits.yaml", "slots: [{id: a, position: [" + "9" * 400 + ", 0, 0.0075]}]", "finite"),
        ("date.yaml", "name: 2020-02-30\nslots: []\n", "unreadable value"),
        ("long_id.yaml", "slots: [{id: " + "q" * 300 + ", position: [0, 0, 0.0075]}]", "64"),
        ("tab_id.yaml", 'slots: [{id: "a\\tb", position: [0, 0, 0.0075]}]', "printable"),
        ("newline.yaml", 'name: "x\\ny"\nslots: [' + SLOT + "]\n", "printable"),
    ],
)
def test_structure_content(tmp_path, name, text, pattern):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    refuse("structure", path, pattern)


def test_a_byte_order_mark_is_not_an_error(tmp_path):
    path = tmp_path / "bom.json"
    path.write_text('\ufeff{"slots": [{"id": "a", "position": [0, 0, 0.0075]}]}', "utf-8")
    assert load_structure(path).ids == ("a",)


def test_a_structure_spec_naming_a_folder_says_so(tmp_path):
    folder = tmp_path / "mystructure"
    folder.mkdir()
    with pytest.raises(StructureError, match="is a folder") as info:
        resolve_structure(str(folder))
    assert str(folder) in str(info.value)


# -- calibration models ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("model", "pattern"),
    [
        ({"kind": "linear", "coefficients": [[1, 2, 3], [4, 5]]}, "2x3 matrix"),
        ({"kind": "linear", "coefficients": [[1, 2], [3, 4]]}, "2x3 matrix"),
        ({"kind": "linear", "coefficients": [[float("nan"), 0, 0], [0, 1, 0]]}, "NaN"),
        ({"kind": "linear", "coefficients": [["1", 0, 0], [0, 1, 0]]}, "numbers"),
        ({"kind": "linear", "coefficients": [[True, 0, 0], [0, 1, 0]]}, "numbers"),
        ({"kind": "linear", "coefficients": [[0, 0, 1], [0, 0, 2]]}, "degenerate"),
        ({"kind": "homography", "matrix": [[0, 0, 1], [0, 1, 0], [1, 0, 0]]}, "non-zero"),
        ({"kind": "homography", "matrix": [[1, 2, 3], [2, 4, 6], [0, 0, 1]]}, "degenerate"),
        ({"kind": "neural"}, "unknown model kind"),
        ({"kind": ["linear"]}, "unknown model kind"),
        ({"kind": "linear", "coefficients": [[1, 0, 0], [0, 1, 0]], "format_version": 9}, "9"),
        ({"coefficients": [[1, 0, 0], [0, 1, 0]]}, "'kind'"),
        ("[" * 20000 + "]" * 20000, "not a calibration model"),
    ],
)
def test_model_content(tmp_path, model, pattern):
    text = model if isinstance(model, str) else json.dumps(model)
    refuse("model", bad_file(tmp_path, "model", text.encode()), pattern)


# -- demonstration files ---------------------------------------------------------------------

HEADER = "x_px,y_px,dx_m,dy_m\n"


@pytest.mark.parametrize(
    ("rows", "pattern"),
    [
        ("1,2,3,4\n5,abc,7,8\n9,1,2,3\n", "row 3, column y_px: 'abc' is not a number"),
        ("1,2,3,4\n5,6,nan,8\n9,1,2,3\n", "row 3, column dx_m: 'nan' is not finite"),
        ("1,2,3,4\n5,6\n9,1,2,3\n", "row 3 has 2 cells but the header has 4"),
        ("1,2,3,4\n5,6,7,8,9,10\n9,1,2,3\n", "row 3 has 6 cells"),
        ("1,2,3,4\n5,6,7,8\n9,1,2", "row 4 has 3 cells"),
        ("1,2,3,4\n5," + "x" * 5000 + ",7,8\n9,1,2,3\n", "is not a number"),
        ('1,"' + "x" * 200_000 + '",3,4\n', "not valid CSV"),
    ],
)
def test_demonstration_rows(tmp_path, rows, pattern):
    refuse("demos", bad_file(tmp_path, "demos", (HEADER + rows).encode()), pattern)


def test_a_repeated_demonstration_column(tmp_path):
    text = "x_px,x_px,y_px,dx_m,dy_m\n1,2,3,4,5\n5,0,7,8,3\n9,1,2,3,4\n"
    refuse("demos", bad_file(tmp_path, "demos", text.encode()), "x_px appears more than once")


def test_empty_cells_past_the_header_are_harmless(tmp_path):
    path = bad_file(tmp_path, "demos", (HEADER + "1,2,3,4,\n5,0,7,8,\n9,1,2,3\n").encode())
    assert len(load_demonstrations_csv(path)) == 3


# -- images ----------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [(8193, 4), (4, 8193), (4100, 4100)])
def test_an_oversized_image_is_refused_before_it_is_decoded(tmp_path, size, monkeypatch):
    path = tmp_path / "big.png"
    Image.new("1", size).save(path)

    def decoded(self, *args, **kwargs):
        raise AssertionError("the image was decoded before its size was checked")

    monkeypatch.setattr(Image.Image, "load", decoded)
    message = refuse("image", path, "too large")
    assert f"{size[0]}x{size[1]}" in message and "16 megapixels" in message


@pytest.mark.parametrize("limit", [300, 100], ids=["bomb-warning", "bomb-error"])
def test_pillows_decompression_bomb_checks_are_the_same_error(tmp_path, limit, monkeypatch):
    path = tmp_path / "small.png"
    Image.new("L", (20, 20)).save(path)
    assert load_image(path).shape == (20, 20, 3)
    # 400 pixels: over 300 Pillow warns and decodes anyway, over twice 100 it raises
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", limit)
    refuse("image", path, "MAX_IMAGE_PIXELS")


def test_a_truncated_image(tmp_path):
    path = tmp_path / "cut.png"
    Image.fromarray(np.random.default_rng(0).integers(0, 256, (64, 64), np.uint8)).save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    refuse("image", path, "truncated")
