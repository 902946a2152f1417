"""Foreground segmentation of blocks on a plain table seen from above.

The steps are small functions, each selected by name from a registry, so the detector's
parameters choose them without if/elif chains:

* denoise: ``"nlm"`` (non-local means, the paper's choice) or ``"gaussian"`` (the fast one);
* background: ``"poly"`` (a quadratic surface fitted robustly, which follows a lighting
  gradient) or ``"median"`` (one grey level for the whole table);
* threshold on ``|gray - background|``: ``"noise"`` (a multiple of the table's noise
  level, the default) or ``"otsu"``, both floored at a minimum contrast so that an empty
  table segments to nothing. Otsu splits the histogram in two, so with a faint block and a
  strong one in the same image it can put the threshold between them and lose the faint
  one (measured: a 35-grey-level block beside a 140-level one was missed in half the
  scenes); the noise rule finds both.

Blocks may be darker or brighter than the table; only their grey-level distance from it
matters. A block whose grey level is within the minimum contrast of the table's is not seen.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

#: The background model is fitted on the image shrunk by this factor (speed; it is smooth).
_BACKGROUND_SHRINK = 8
#: Robust-fit iterations and the inlier cut, in robust standard deviations.
_POLY_ITERATIONS = 4
_POLY_INLIER_SIGMAS = 2.5
#: MAD to standard deviation for a normal distribution.
_MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class SegmentSettings:
    """Everything the segmentation needs, copied from `DetectParams`.

    Attributes:
        denoise: name in `DENOISERS`.
        background: name in `BACKGROUNDS`.
        threshold: name in `THRESHOLDS`.
        min_contrast: smallest grey-level distance from the table that counts as a block.
        noise_sigmas: for ``threshold="noise"``, the threshold in table-noise sigmas.
        nlm_h: non-local means filter strength.
        nlm_template_window: non-local means template window (odd, pixels).
        nlm_search_window: non-local means search window (odd, pixels).
        gaussian_sigma: standard deviation of the fast Gaussian filter, pixels.
        morph_kernel: side of the opening/closing kernel in pixels (0 or 1: none).
    """

    denoise: str
    background: str
    threshold: str
    min_contrast: float
    noise_sigmas: float
    nlm_h: float
    nlm_template_window: int
    nlm_search_window: int
    gaussian_sigma: float
    morph_kernel: int


def _denoise_nlm(gray: np.ndarray, s: SegmentSettings) -> np.ndarray:
    return cv2.fastNlMeansDenoising(gray, None, s.nlm_h, s.nlm_template_window, s.nlm_search_window)


def _denoise_gaussian(gray: np.ndarray, s: SegmentSettings) -> np.ndarray:
    if s.gaussian_sigma <= 0:
        return gray
    return cv2.GaussianBlur(gray, (0, 0), s.gaussian_sigma)


def _background_median(gray: np.ndarray) -> np.ndarray:
    level = float(np.median(gray[::4, ::4]))
    return np.full(gray.shape, level, dtype=np.float32)


@functools.lru_cache(maxsize=8)
def _poly_design(width: int, height: int) -> np.ndarray:
    """Quadratic-surface design matrix over a ``height`` x ``width`` grid, coords in [-1, 1]."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    x = (xs.ravel() / max(width - 1, 1)) * 2 - 1
    y = (ys.ravel() / max(height - 1, 1)) * 2 - 1
    design = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
    design.flags.writeable = False
    return design


def _background_poly(gray: np.ndarray) -> np.ndarray:
    """Fit a quadratic grey-level surface to the table, ignoring the blocks as outliers.

    The fit uses the normal equations of the 6-term surface: the design matrix has
    coordinates in [-1, 1], so they are well conditioned, and they are far faster than a
    general least-squares solver on a 4800 x 6 problem.
    """
    h, w = gray.shape
    sw, sh = max(w // _BACKGROUND_SHRINK, 3), max(h // _BACKGROUND_SHRINK, 3)
    small = cv2.resize(gray, (sw, sh), interpolation=cv2.INTER_AREA).astype(np.float64)
    values = small.ravel()
    design = _poly_design(sw, sh)
    weights = np.ones(values.size)
    coef = np.zeros(design.shape[1])
    for _ in range(_POLY_ITERATIONS):
        normal = (design * weights[:, None]).T @ design
        coef = np.linalg.lstsq(normal, design.T @ (values * weights), rcond=None)[0]
        residual = values - design @ coef
        sigma = _MAD_TO_SIGMA * float(np.median(np.abs(residual[weights > 0]))) + 0.5
        new_weights = (np.abs(residual) <= _POLY_INLIER_SIGMAS * sigma).astype(np.float64)
        if new_weights.sum() < 2 * design.shape[1] or np.array_equal(new_weights, weights):
            break
        weights = new_weights
    surface = (design @ coef).reshape(sh, sw).astype(np.float32)
    return cv2.resize(surface, (w, h), interpolation=cv2.INTER_LINEAR)


def _threshold_otsu(diff: np.ndarray, s: SegmentSettings) -> float:
    diff8 = np.clip(diff, 0, 255).astype(np.uint8)
    otsu, _ = cv2.threshold(diff8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(otsu)


def _threshold_noise(diff: np.ndarray, s: SegmentSettings) -> float:
    # Most pixels are table, so the median distance from the background is table noise.
    sigma = _MAD_TO_SIGMA * float(np.median(diff[::4, ::4]))
    return s.noise_sigmas * sigma


DENOISERS: dict[str, Callable[[np.ndarray, SegmentSettings], np.ndarray]] = {
    "nlm": _denoise_nlm,
    "gaussian": _denoise_gaussian,
}
BACKGROUNDS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "poly": _background_poly,
    "median": _background_median,
}
THRESHOLDS: dict[str, Callable[[np.ndarray, SegmentSettings], float]] = {
    "otsu": _threshold_otsu,
    "noise": _threshold_noise,
}


@dataclass(frozen=True)
class Segmentation:
    """A segmented frame.

    Attributes:
        mask: ``uint8`` foreground mask, 255 on blocks.
        diff: ``float32`` distance of each denoised pixel from the background, grey levels.
        level: the threshold applied to ``diff``.
        morph_kernel: the opening/closing kernel side used (0 or 1: none).
    """

    mask: np.ndarray
    diff: np.ndarray
    level: float
    morph_kernel: int


def _clean(mask: np.ndarray, k: int) -> np.ndarray:
    """Open then close with a k x k square: drop specks and hairlines, fill pinholes."""
    if k <= 1:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)


def segment(gray: np.ndarray, settings: SegmentSettings) -> Segmentation:
    """Segment blocks from the table.

    Args:
        gray: ``uint8`` grayscale image ``(H, W)``.
        settings: which steps to use and their parameters.

    Returns:
        The foreground mask, the distance image it came from, and the threshold used.
    """
    denoised = DENOISERS[settings.denoise](gray, settings)
    background = BACKGROUNDS[settings.background](denoised)
    diff = cv2.absdiff(denoised.astype(np.float32), background)
    level = max(settings.min_contrast, THRESHOLDS[settings.threshold](diff, settings))
    # Strictly above the level, so that min_contrast=20 means "more than 20 grey levels".
    mask = _clean((diff > level).view(np.uint8) * np.uint8(255), settings.morph_kernel)
    return Segmentation(mask, diff, level, settings.morph_kernel)


@dataclass(frozen=True)
class Blob:
    """One refined foreground blob.

    Attributes:
        contour: outer contour traced at half the blob's contrast, image coordinates.
        centroid: sub-pixel centre, weighted by each pixel's estimated coverage.
    """

    contour: np.ndarray
    centroid: tuple[float, float]


def refine_blob(contour: np.ndarray, seg: Segmentation, pad: int = 2) -> Blob:
    """Re-trace one blob's outline at half its own contrast, and find its sub-pixel centre.

    The global threshold sits low (near the noise floor) so that faint blocks are found,
    but on a blurred edge a low threshold moves the outline outwards, by more for a strong
    block than for a faint one, and rounds the corners. Half the block's contrast (the
    median distance inside the blob) is where a symmetric blur leaves a step edge, so the
    re-traced outline is unbiased. Only the blob's own pixels are considered, so a
    neighbouring block cannot join it. The centroid weights each pixel of the blob and a
    one-pixel ring around it by distance / contrast, clipped to [0, 1] (an estimate of how
    much of the pixel the block covers), which recovers the centre to about 0.1 px where
    a binary outline is quantised to 0.5 px.

    Args:
        contour: an outer contour found in ``seg.mask``.
        seg: the segmentation it came from.
        pad: pixels of context around the contour's bounding box.
    """
    x, y, w, h = cv2.boundingRect(contour)
    x0, y0 = max(x - pad, 0), max(y - pad, 0)
    x1, y1 = min(x + w + pad, seg.mask.shape[1]), min(y + h + pad, seg.mask.shape[0])
    blob = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    cv2.drawContours(blob, [contour], -1, 255, -1, offset=(-x0, -y0))
    diff = seg.diff[y0:y1, x0:x1]
    contrast = max(float(np.median(diff[blob > 0])), 1e-6)
    ring = cv2.dilate(blob, np.ones((3, 3), np.uint8)) > 0
    weight = np.clip(diff / contrast, 0.0, 1.0) * ring
    m = cv2.moments(weight.astype(np.float32))
    centroid = (x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"])
    refined = (diff > max(seg.level, contrast / 2)) & (blob > 0)
    found, _ = cv2.findContours(
        _clean(refined.view(np.uint8) * np.uint8(255), seg.morph_kernel),
        cv2.RETR_EXTERNAL,
        cv2.CHAIN_APPROX_NONE,
    )
    if not found:
        return Blob(contour, centroid)
    return Blob(max(found, key=cv2.contourArea) + np.array([x0, y0], dtype=np.int32), centroid)
