"""Reading image files and normalising image arrays for the detector.

Images are OpenCV-style arrays: ``uint8``, shape ``(H, W)`` for grayscale or ``(H, W, C)``
with channels in BGR(A) order, as `cv2.imread` returns them. Arrays from a renderer are
usually RGB(A); pass ``channels="rgb"`` for those.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from assemblyrl.errors import ImageError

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


def load_image(path: str | Path) -> np.ndarray:
    """Read an image file as a BGR ``uint8`` array of shape ``(H, W, 3)``.

    The whole file is decoded and checked before OpenCV decodes it, so a truncated PNG or
    JPEG is an error rather than a partly black image (OpenCV alone returns a partial
    JPEG with only a warning on stderr).

    Args:
        path: the image file (any format Pillow and OpenCV both read: PNG, JPEG, BMP, TIFF).

    Returns:
        The image, channels in BGR order as `cv2.imread` gives them.

    Raises:
        ImageError: the file is missing, is not an image, or is truncated or corrupt.
    """
    path = Path(path)
    if path.is_dir():
        raise ImageError(f"{path} is a folder, not an image file")
    if not path.is_file():
        raise ImageError(f"image file not found: {path}")
    data = path.read_bytes()
    _verify_complete(path, data)
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    except cv2.error:
        image = None
    if image is None:
        raise ImageError(f"{path}: OpenCV cannot decode this image; re-save it as PNG")
    return image


def _verify_complete(path: Path, data: bytes) -> None:
    """Decode every pixel with Pillow, which raises on truncated or corrupt data."""
    import io

    from PIL import Image, ImageFile, UnidentifiedImageError

    if not data:
        raise ImageError(f"{path}: file is empty, not an image")
    # Pillow's global switch would make truncated files load silently; refuse to run with it.
    if ImageFile.LOAD_TRUNCATED_IMAGES:
        raise ImageError(f"{path}: PIL.ImageFile.LOAD_TRUNCATED_IMAGES is set; unset it")
    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
    except UnidentifiedImageError:
        raise ImageError(f"{path}: not an image file (unknown format)") from None
    except (OSError, SyntaxError, ValueError) as exc:
        first_line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ImageError(f"{path}: truncated or corrupt image ({first_line})") from None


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
