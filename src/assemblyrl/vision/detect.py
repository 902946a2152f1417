"""Block detection in a top-down image: the paper's pipeline (section 3.2) and a fast variant.

The paper's pipeline: grayscale, non-local-means denoising, segmentation, contour detection,
an area threshold of 100 pixels, the four corners of each rectangular contour from a polygon
approximation, the corners labelled by the paper's rule, then the centre and the rotation
about z. `DetectParams` selects the paper's steps by default; ``method="fast"`` swaps the
full-frame non-local means (about 100 ms on a 640x480 frame) for a Gaussian filter and the
corners for a minimum-area rectangle, for a video-rate loop.

Segmentation (`assemblyrl.vision.segment`) thresholds the distance of each pixel from a
fitted table background, so blocks darker and brighter than the table are both found; each
blob's outline is then re-traced at half its own contrast and given a sub-pixel centroid.
Two touching blocks that together look like one rectangle are accepted as one block unless
``expected_area_px`` is given; a scene where blocks cover most of the table defeats the
background fit.

Every contour the detector does not accept is reported as a `Rejection` with its reason.
The exception is specks (contours under ``speck_area_px``, 10 px by default), which noise
can produce by the hundred; they are counted in `DetectionResult.specks` instead.

Input images are ``uint8`` arrays in OpenCV's BGR(A) order or grayscale; pass
``channels="rgb"`` for RGB(A) arrays from a renderer. See `assemblyrl.vision.image`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from assemblyrl.errors import ConfigError
from assemblyrl.types import Detection, Point2, Rejection
from assemblyrl.vision.corners import CORNER_RULES
from assemblyrl.vision.image import load_image, to_gray
from assemblyrl.vision.segment import (
    BACKGROUNDS,
    THRESHOLDS,
    Segmentation,
    SegmentSettings,
    refine_blob,
    segment,
)

__all__ = ["METHODS", "DetectParams", "DetectionResult", "detect", "load_image"]


@dataclass(frozen=True)
class MethodSpec:
    """A named pipeline: the denoiser and the corner rule it uses unless told otherwise."""

    denoise: str
    corner_rule: str


#: Detection methods by name.
def detection_id(index: int) -> str:
    """The id of the `index`-th detection (from 0) in overlays and results: D1, D2, ..."""
    return f"D{index + 1}"


METHODS: dict[str, MethodSpec] = {
    "paper": MethodSpec(denoise="nlm", corner_rule="paper"),
    "fast": MethodSpec(denoise="gaussian", corner_rule="min_area_rect"),
}


@dataclass(frozen=True)
class DetectParams:
    """Parameters of `detect`; the defaults follow the paper.

    Attributes:
        method: ``"paper"`` (non-local means) or ``"fast"`` (Gaussian filter).
        corner_rule: ``"paper"`` or ``"min_area_rect"``; None takes the method's own
            (``"paper"`` for the paper method, ``"min_area_rect"`` for the fast one).
        min_area_px: contours with a smaller area are rejected as too small (paper: 100).
        speck_area_px: contours with a smaller area are only counted, not listed.
        expected_area_px: optional (min, max) block area; a larger contour is rejected as
            merged blocks, a smaller one as too small.
        min_fill_ratio: a contour is rectangular if its polygon approximation has four
            vertices and its area is at least this fraction of its minimum-area rectangle.
        approx_epsilon: polygon approximation tolerance, as a fraction of the perimeter.
        border_margin_px: contours with a pixel this close to the image edge (1: on the
            outermost pixel row or column) are rejected; 0 disables the check.
        background: ``"poly"`` (robust quadratic surface; follows lighting gradients) or
            ``"median"`` (one grey level).
        threshold: ``"noise"`` (``noise_sigmas`` times the table's noise level) or
            ``"otsu"``, applied to the distance from the background; see
            `assemblyrl.vision.segment` for why the default is not Otsu.
        min_contrast: grey levels; the threshold is never lower, so an empty table gives
            no detections and a block closer than this to the table's grey is not seen.
        noise_sigmas: threshold in table-noise standard deviations for ``"noise"``.
        nlm_h: non-local means strength (OpenCV's usual 10).
        nlm_template_window: non-local means template window, odd (7).
        nlm_search_window: non-local means search window, odd (21).
        gaussian_sigma: fast method's Gaussian filter standard deviation in pixels.
        morph_kernel: side of the square opening-then-closing kernel; 0 or 1 disables it.
        refine_edges: re-trace each blob at half its own contrast (unbiased outline) and
            find its coverage-weighted sub-pixel centroid, which the ``"min_area_rect"``
            rule reports as the centre; see `assemblyrl.vision.segment.refine_blob`.
    """

    method: str = "paper"
    corner_rule: str | None = None
    min_area_px: float = 100.0
    speck_area_px: float = 10.0
    expected_area_px: tuple[float, float] | None = None
    min_fill_ratio: float = 0.85
    approx_epsilon: float = 0.04
    border_margin_px: int = 1
    background: str = "poly"
    threshold: str = "noise"
    min_contrast: float = 20.0
    noise_sigmas: float = 5.0
    nlm_h: float = 10.0
    nlm_template_window: int = 7
    nlm_search_window: int = 21
    gaussian_sigma: float = 1.0
    morph_kernel: int = 3
    refine_edges: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"DetectParams.method={self.method!r}; use one of {sorted(METHODS)}")
        for field, value, allowed in (
            ("corner_rule", self.rule, CORNER_RULES),
            ("background", self.background, BACKGROUNDS),
            ("threshold", self.threshold, THRESHOLDS),
        ):
            if value not in allowed:
                raise ConfigError(f"DetectParams.{field}={value!r}; use one of {sorted(allowed)}")
        for name in ("nlm_template_window", "nlm_search_window"):
            value = getattr(self, name)
            if value < 1 or value % 2 == 0:
                raise ConfigError(f"DetectParams.{name}={value}; it must be odd and positive")
        if not 0 < self.min_fill_ratio <= 1:
            raise ConfigError(f"DetectParams.min_fill_ratio={self.min_fill_ratio}; use (0, 1]")
        if self.approx_epsilon <= 0 or self.min_area_px < 0 or self.border_margin_px < 0:
            raise ConfigError(
                "DetectParams: approx_epsilon > 0, min_area_px >= 0 and "
                "border_margin_px >= 0 are required"
            )
        if self.expected_area_px is not None:
            low, high = self.expected_area_px
            if not 0 <= low < high:
                raise ConfigError(
                    f"DetectParams.expected_area_px={self.expected_area_px}; use (min, max) "
                    "with 0 <= min < max"
                )

    @property
    def rule(self) -> str:
        """The corner rule in effect (the method's own when `corner_rule` is None)."""
        return self.corner_rule or METHODS[self.method].corner_rule

    def segment_settings(self) -> SegmentSettings:
        """The segmentation settings these parameters select."""
        return SegmentSettings(
            denoise=METHODS[self.method].denoise,
            background=self.background,
            threshold=self.threshold,
            min_contrast=self.min_contrast,
            noise_sigmas=self.noise_sigmas,
            nlm_h=self.nlm_h,
            nlm_template_window=self.nlm_template_window,
            nlm_search_window=self.nlm_search_window,
            gaussian_sigma=self.gaussian_sigma,
            morph_kernel=self.morph_kernel,
        )


@dataclass(frozen=True)
class DetectionResult:
    """What `detect` found.

    Attributes:
        detections: accepted blocks, sorted by centre y, then x.
        rejected: contours not accepted, with reasons, in the same order.
        rejected_outlines: for each rejection, its simplified outline in pixels (to draw).
        specks: number of contours under ``speck_area_px``, not listed individually.
        threshold: the segmentation threshold used, grey levels of distance from the table.
    """

    detections: tuple[Detection, ...]
    rejected: tuple[Rejection, ...]
    rejected_outlines: tuple[tuple[Point2, ...], ...] = ()
    specks: int = 0
    threshold: float = float("nan")


def _touches_border(contour: np.ndarray, shape: tuple[int, int], margin: int) -> bool:
    if margin <= 0:
        return False
    x, y, w, h = cv2.boundingRect(contour)
    height, width = shape
    return x < margin or y < margin or x + w > width - margin or y + h > height - margin


def _rejection_reason(
    contour: np.ndarray, area: float, shape: tuple[int, int], params: DetectParams
) -> tuple[str | None, np.ndarray]:
    """Why a contour is not a block (None if it is one), and its polygon approximation."""
    low, high = params.expected_area_px or (0.0, float("inf"))
    min_area = max(params.min_area_px, low)
    polygon = cv2.approxPolyDP(contour, params.approx_epsilon * cv2.arcLength(contour, True), True)
    if area < min_area:
        return f"too small (area {area:.0f} px < {min_area:g})", polygon
    if _touches_border(contour, shape, params.border_margin_px):
        return "touches the image border", polygon
    if area > high:
        return f"merged blocks (area {area:.0f} px > expected max {high:g})", polygon
    _, (w, h), _ = cv2.minAreaRect(contour)
    fill = area / (w * h) if w * h > 0 else 0.0
    if len(polygon) != 4 or fill < params.min_fill_ratio:
        return f"not rectangular ({len(polygon)} vertices / fill ratio {fill:.2f})", polygon
    return None, polygon


def _as_detection(
    contour: np.ndarray, polygon: np.ndarray, centroid: Point2 | None, area: float, rule: str
) -> Detection:
    geom = CORNER_RULES[rule](contour, polygon, centroid)
    return Detection(
        center_px=geom.center,
        corners_px=geom.corners,
        yaw=geom.yaw,
        area_px=area,
        size_px=geom.size,
    )


def _as_rejection(contour: np.ndarray, area: float, reason: str) -> tuple[Rejection, tuple]:
    (cx, cy), _, _ = cv2.minAreaRect(contour)
    outline = cv2.approxPolyDP(contour, 1.0, True).reshape(-1, 2)
    points = tuple((float(x), float(y)) for x, y in outline)
    return Rejection(center_px=(float(cx), float(cy)), area_px=area, reason=reason), points


def detect(
    image: np.ndarray, params: DetectParams | None = None, *, channels: str = "bgr"
) -> DetectionResult:
    """Find rectangular blocks in a top-down image of a table.

    Args:
        image: ``uint8`` image, grayscale ``(H, W)`` or colour ``(H, W, 3|4)``.
        params: detector parameters; None uses the paper's defaults.
        channels: channel order of a colour image, ``"bgr"`` (OpenCV) or ``"rgb"``.

    Returns:
        The accepted blocks and the rejected contours with their reasons. An image with no
        blocks gives empty tuples; it is not an error.

    Raises:
        ImageError: the array is not a usable image.
    """
    params = params or DetectParams()
    gray = to_gray(image, channels)
    seg = segment(gray, params.segment_settings())
    contours, _ = cv2.findContours(seg.mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return _classify(contours, seg, params)


def _classify(contours, seg: Segmentation, params: DetectParams) -> DetectionResult:
    """Accept or reject every contour, and sort both lists by centre y, then x."""
    detections: list[Detection] = []
    rejected: list[tuple[Rejection, tuple]] = []
    specks = 0
    for raw in contours:
        if cv2.contourArea(raw) < params.speck_area_px:
            specks += 1
            continue
        blob = refine_blob(raw, seg) if params.refine_edges else None
        contour = raw if blob is None else blob.contour
        area = float(cv2.contourArea(contour))
        reason, polygon = _rejection_reason(contour, area, seg.mask.shape, params)
        if reason is None:
            centroid = None if blob is None else blob.centroid
            detections.append(_as_detection(contour, polygon, centroid, area, params.rule))
        else:
            rejected.append(_as_rejection(contour, area, reason))
    detections.sort(key=lambda d: (d.center_px[1], d.center_px[0]))
    rejected.sort(key=lambda r: (r[0].center_px[1], r[0].center_px[0]))
    return DetectionResult(
        detections=tuple(detections),
        rejected=tuple(r for r, _ in rejected),
        rejected_outlines=tuple(o for _, o in rejected),
        specks=specks,
        threshold=seg.level,
    )
