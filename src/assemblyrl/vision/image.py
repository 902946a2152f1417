"""Reading image files and normalising image arrays for the detector.

Images are OpenCV-style arrays: ``uint8``, shape ``(H, W)`` for grayscale or ``(H, W, C)``
with channels in BGR(A) order, as `cv2.imread` returns them. Arrays from a renderer are
usually RGB(A); pass ``channels="rgb"`` for those.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from assemblyrl.errors import ImageError
from assemblyrl.inputs import read_input_file, show_path

#: Channel orders an input array may use, mapped to the OpenCV conversions to grayscale for
#: three and four channels.
_TO_GRAY: dict[str, dict[int, int]] = {
    "bgr": {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY},
    "rgb": {3: cv2.COLOR_RGB2GRAY, 4: cv2.COLOR_RGBA2GRAY},
}
_TO_BGR: dict[str, dict[int, int]] = {
    "bgr": {3: -1, 4: cv2.COLOR_BGRA2BGR},
    "rgb": {3: cv2.COLOR_RGB2BGR, 4: cv2.COLOR_RGBA2BGR},
}


#: Largest image `load_image` decodes: a camera frame is a few megapixels (the wrist camera
#: 0.3, a 4K frame 8.3); the paper detector's full-frame denoising takes about 0.7 s per
#: megapixel here, so a larger frame would take minutes (and decoding it gigabytes).
MAX_IMAGE_PIXELS = 16_000_000
MAX_IMAGE_SIDE = 8_192
#: Largest image file read (an uncompressed 16-megapixel 16-bit RGBA TIFF fits).
MAX_IMAGE_BYTES = 512 << 20


def load_image(path: str | Path) -> np.ndarray:
    """Read an image file as a BGR ``uint8`` array of shape ``(H, W, 3)``.

    The header's size is checked first (Pillow reads headers lazily), then the whole file is
    decoded and checked before OpenCV decodes it, so a truncated PNG or JPEG is an error
    rather than a partly black image (OpenCV alone returns a partial JPEG with only a
    warning on stderr).

    Args:
        path: the image file (any format Pillow and OpenCV both read: PNG, JPEG, BMP, TIFF).

    Returns:
        The image, channels in BGR order as `cv2.imread` gives them.

    Raises:
        ImageError: one line naming the file: it is missing, a folder or a pipe, unreadable,
            empty, not an image, truncated or corrupt, or larger than `MAX_IMAGE_PIXELS`
            pixels or `MAX_IMAGE_SIDE` pixels a side.
    """
    name = show_path(path)
    data = read_input_file(path, "image file", ImageError, MAX_IMAGE_BYTES)
    _verify_complete(name, data)
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    except cv2.error:
        image = None
    if image is None:
        raise ImageError(f"{name}: OpenCV cannot decode this image; re-save it as PNG")
    return image


def _verify_complete(name: str, data: bytes) -> None:
    """Check the size in the header, then decode every pixel with Pillow, which raises on
    truncated or corrupt data."""
    import io
    import warnings

    from PIL import Image, ImageFile, UnidentifiedImageError

    if not data:
        raise ImageError(f"{name}: file is empty, not an image")
    # Pillow's global switch would make truncated files load silently; refuse to run with it.
    if ImageFile.LOAD_TRUNCATED_IMAGES:
        raise ImageError(f"{name}: PIL.ImageFile.LOAD_TRUNCATED_IMAGES is set; unset it")
    try:
        with warnings.catch_warnings(record=True) as caught:
            # Pillow only warns of a "decompression bomb" and decodes it anyway; it is refused
            # below with the size, as any image over the limits is, before a pixel is decoded.
            warnings.simplefilter("always", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as img:
                bomb = any(issubclass(w.category, Image.DecompressionBombWarning) for w in caught)
                _check_size(name, img.size, bomb)
                img.load()
    except UnidentifiedImageError:
        raise ImageError(f"{name}: not an image file (unknown format)") from None
    except Image.DecompressionBombError as exc:  # raised by Image.open past twice its limit
        found = re.search(r"\((\d+) pixels\)", str(exc))  # its message has only the count
        pixels = int(found[1]) if found else MAX_IMAGE_PIXELS + 1
        _refuse_size(name, "", pixels, 0, bomb=True)
    except (OSError, SyntaxError, ValueError, EOFError) as exc:
        first_line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ImageError(f"{name}: truncated or corrupt image ({first_line[:80]})") from None


def _check_size(name: str, size: tuple[int, int], bomb: bool = False) -> None:
    width, height = size
    _refuse_size(name, f"{width}x{height}, ", width * height, max(width, height), bomb)


def _refuse_size(name: str, shown: str, pixels: int, side: int, bomb: bool) -> None:
    shown += f"{pixels / 1e6:.1f} megapixels"
    if pixels > MAX_IMAGE_PIXELS or side > MAX_IMAGE_SIDE:
        raise ImageError(
            f"{name}: the image ({shown}) is too large: at most {MAX_IMAGE_PIXELS / 1e6:g} "
            f"megapixels and {MAX_IMAGE_SIDE} pixels a side; scale it down"
        )
    if bomb:  # only where a caller lowered Pillow's limit below ours
        raise ImageError(f"{name}: the image ({shown}) is over PIL.Image.MAX_IMAGE_PIXELS")


def _as_uint8(image: np.ndarray) -> np.ndarray:
    """Return ``image`` as contiguous ``uint8``; 16-bit images are scaled down."""
    if image.dtype == np.uint8:
        return np.ascontiguousarray(image)
    if image.dtype == np.uint16:
        return np.ascontiguousarray((image.astype(np.uint32) * 255 + 32767) // 65535).astype(
            np.uint8
        )
    raise ImageError(
        f"image has dtype {image.dtype}; expected uint8 (or uint16): "
        "convert with (img * 255).clip(0, 255).astype(np.uint8)"
    )


def _check_shape(image: np.ndarray, channels: str) -> int:
    """Validate shape and channel order; return the number of channels (1, 3 or 4)."""
    if channels not in _TO_GRAY:
        raise ImageError(f"unknown channel order {channels!r}; use one of {sorted(_TO_GRAY)}")
    if not isinstance(image, np.ndarray):
        raise ImageError(f"image must be a numpy array, got {type(image).__name__}")
    if image.ndim == 2:
        n = 1
    elif image.ndim == 3 and image.shape[2] in (1, 3, 4):
        n = image.shape[2]
    else:
        raise ImageError(
            f"image has shape {image.shape}; expected (H, W) or (H, W, C) with C in 1, 3, 4"
        )
    if image.shape[0] < 3 or image.shape[1] < 3:
        raise ImageError(f"image of shape {image.shape} is too small to detect anything in")
    return n


def to_gray(image: np.ndarray, channels: str = "bgr") -> np.ndarray:
    """Convert an image array to a contiguous ``uint8`` grayscale array ``(H, W)``.

    Args:
        image: ``(H, W)``, ``(H, W, 1)``, ``(H, W, 3)`` or ``(H, W, 4)``, ``uint8`` or
            ``uint16``.
        channels: ``"bgr"`` (OpenCV order, the default) or ``"rgb"`` (most renderers);
            an alpha channel, if any, is ignored.

    Raises:
        ImageError: the array's shape, dtype or channel order is not usable.
    """
    n = _check_shape(image, channels)
    image = _as_uint8(image)
    if n == 1:
        return np.ascontiguousarray(image.reshape(image.shape[:2]))
    return cv2.cvtColor(image, _TO_GRAY[channels][n])


def to_bgr(image: np.ndarray, channels: str = "bgr") -> np.ndarray:
    """Convert an image array to a new ``uint8`` BGR array ``(H, W, 3)`` (for drawing on).

    Args:
        image: as for `to_gray`.
        channels: ``"bgr"`` or ``"rgb"``.

    Raises:
        ImageError: the array's shape, dtype or channel order is not usable.
    """
    n = _check_shape(image, channels)
    image = _as_uint8(image)
    if n == 1:
        return cv2.cvtColor(image.reshape(image.shape[:2]), cv2.COLOR_GRAY2BGR)
    code = _TO_BGR[channels][n]
    return image.copy() if code == -1 else cv2.cvtColor(image, code)


#: Immerkær's kernel: the difference of two Laplacians, blind to a frame's smooth shading
_NOISE_KERNEL = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], dtype=np.float64)


def noise_level(gray: np.ndarray) -> float:
    """A grayscale image's noise standard deviation (grey levels), Immerkær's estimator.

    J. Immerkær, "Fast noise variance estimation", CVIU 64(2), 1996: the mean absolute
    response to a kernel that cancels linear shading, scaled to a Gaussian's sigma. Edges add
    a little, so a clean frame of a few blocks reads under one grey level.
    """
    height, width = gray.shape
    if height < 3 or width < 3:
        return 0.0
    response = cv2.filter2D(gray.astype(np.float64), -1, _NOISE_KERNEL)[1:-1, 1:-1]
    return float(np.sqrt(np.pi / 2) * np.abs(response).sum() / (6 * (width - 2) * (height - 2)))
