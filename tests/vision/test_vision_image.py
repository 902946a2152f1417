"""Image loading: good files load, bad files raise ImageError naming the file."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from assemblyrl.errors import ImageError
from assemblyrl.vision.image import load_image, to_bgr, to_gray


@pytest.fixture
def picture() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)


@pytest.mark.parametrize("ext", [".png", ".bmp"])
def test_lossless_files_load_exactly(tmp_path, picture, ext):
    path = tmp_path / f"frame{ext}"
    cv2.imwrite(str(path), picture)
    np.testing.assert_array_equal(load_image(path), picture)


def test_grayscale_png_loads_as_three_channel_bgr(tmp_path, picture):
    gray = cv2.cvtColor(picture, cv2.COLOR_BGR2GRAY)
    path = tmp_path / "gray.png"
    cv2.imwrite(str(path), gray)
    loaded = load_image(path)
    assert loaded.shape == (48, 64, 3)
    np.testing.assert_array_equal(loaded[..., 1], gray)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.png"
    with pytest.raises(ImageError, match="not found") as info:
        load_image(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("content", [b"hello, I am text", b""], ids=["text", "empty"])
def test_file_that_is_not_an_image(tmp_path, content):
    path = tmp_path / "fake.png"
    path.write_bytes(content)
    with pytest.raises(ImageError, match="not an image") as info:
        load_image(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("ext", [".png", ".jpg"])
def test_truncated_image_is_an_error_not_a_partial_image(tmp_path, picture, ext):
    full = tmp_path / f"full{ext}"
    cv2.imwrite(str(full), np.tile(picture, (8, 8, 1)))
    data = full.read_bytes()
    cut = tmp_path / f"cut{ext}"
    cut.write_bytes(data[: len(data) // 2])
    # OpenCV alone returns a half-grey JPEG here, which is exactly what must not happen.
    with pytest.raises(ImageError, match="truncated") as info:
        load_image(cut)
    assert str(cut) in str(info.value) and "\n" not in str(info.value)


def test_directory_is_not_an_image(tmp_path):
    with pytest.raises(ImageError, match="is a folder"):
        load_image(tmp_path)


def test_to_gray_and_to_bgr_shapes(picture):
    assert to_gray(picture).shape == (48, 64)
    assert to_bgr(picture[..., 0]).shape == (48, 64, 3)
    rgba = cv2.cvtColor(picture, cv2.COLOR_BGR2RGBA)
    np.testing.assert_array_equal(to_bgr(rgba, "rgb"), picture)
    np.testing.assert_array_equal(to_gray(rgba, "rgb"), to_gray(picture))


def test_to_bgr_copies(picture):
    out = to_bgr(picture)
    out[:] = 0
    assert picture.any()


def test_unknown_channel_order(picture):
    with pytest.raises(ImageError, match="channel order"):
        to_gray(picture, "hsv")
