"""Synthetic top-down images of blocks on a table, with exactly known block poses (tests only).

Blocks are filled polygons drawn with `cv2.fillPoly` at sub-pixel corners (1/16 px) on a
canvas `SUPERSAMPLE` times finer, then averaged down (`cv2.INTER_AREA`), so that edge pixels
get partial coverage as in a camera image and the block's area is unbiased. Pixel
coordinates put the pixel centres on integers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

#: Mid-grey table (BGR).
TABLE_BGR = (150, 150, 150)
#: Block colours (BGR) darker and brighter than the table, each at least ~50 grey levels
#: away from it in grayscale: dark wood, light wood, red, blue, yellow, near-white, black.
PALETTE_BGR: tuple[tuple[int, int, int], ...] = (
    (40, 70, 100),
    (170, 215, 235),
    (40, 40, 200),
    (200, 60, 30),
    (40, 220, 240),
    (245, 245, 245),
    (20, 20, 20),
)
_SHIFT = 4  # fillPoly sub-pixel bits
#: Drawing resolution over the image resolution.
SUPERSAMPLE = 4


@dataclass(frozen=True)
class TrueBlock:
    """A block's true pose in the image: centre, long-axis yaw in (-pi/2, pi/2], corners."""

    center: tuple[float, float]
    yaw: float
    size: tuple[float, float]
    corners: tuple[tuple[float, float], ...]


def block_corners(center, yaw: float, size) -> np.ndarray:
    """Corners of a rectangle, in the order TL, TR, BR, BL by the top/left labelling."""
    length, width = size
    u = np.array([math.cos(yaw), math.sin(yaw)]) * length / 2
    v = np.array([-math.sin(yaw), math.cos(yaw)]) * width / 2
    c = np.asarray(center, dtype=float)
    pts = np.array([c - u - v, c + u - v, c + u + v, c - u + v])
    # Independent of the package: left pair = two smallest x; top = smaller y on each side.
    order = np.argsort(pts[:, 0] + 1e-9 * pts[:, 1], kind="stable")
    left, right = pts[order[:2]], pts[order[2:]]
    left = left[np.argsort(left[:, 1], kind="stable")]
    right = right[np.argsort(right[:, 1], kind="stable")]
    return np.array([left[0], right[0], right[1], left[1]])


def wrap_axis(angle: float) -> float:
    """An axis angle wrapped into (-pi/2, pi/2]."""
    a = (angle + math.pi / 2) % math.pi - math.pi / 2
    return math.pi / 2 if a <= -math.pi / 2 + 1e-15 else a


def axis_error(a: float, b: float) -> float:
    """Absolute difference of two axis angles, modulo pi, in [0, pi/2]."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def draw_block(image: np.ndarray, center, yaw: float, size, colour) -> TrueBlock:
    """Draw a filled rotated rectangle (anti-aliased by supersampling) and return its truth."""
    corners = block_corners(center, yaw, size)
    lo = np.floor(corners.min(axis=0)).astype(int) - 2
    hi = np.ceil(corners.max(axis=0)).astype(int) + 3
    lo, hi = np.maximum(lo, 0), np.minimum(hi, (image.shape[1], image.shape[0]))
    patch = image[lo[1] : hi[1], lo[0] : hi[0]]
    k = SUPERSAMPLE
    big = cv2.resize(patch, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
    # Fine pixel j covers coarse coordinate (j - (k - 1) / 2) / k, so coarse x maps to this.
    fine = (corners - lo) * k + (k - 1) / 2
    fixed = np.round(fine * (1 << _SHIFT)).astype(np.int32)
    cv2.fillPoly(big, [fixed], colour, lineType=cv2.LINE_8, shift=_SHIFT)
    patch[:] = cv2.resize(big, (patch.shape[1], patch.shape[0]), interpolation=cv2.INTER_AREA)
    return TrueBlock(
        center=(float(center[0]), float(center[1])),
        yaw=wrap_axis(yaw),
        size=(float(size[0]), float(size[1])),
        corners=tuple((float(x), float(y)) for x, y in corners),
    )


def _place(rng: np.random.Generator, n: int, image_size, block_px, tries: int = 5000):
    width, height = image_size
    radius = math.hypot(*block_px) / 2
    centres: list[np.ndarray] = []
    for _ in range(tries):
        if len(centres) == n:
            break
        c = rng.uniform([radius + 4, radius + 4], [width - radius - 4, height - radius - 4])
        if all(np.hypot(*(c - o)) > 2 * radius + 6 for o in centres):
            centres.append(c)
    if len(centres) < n:
        raise ValueError(f"cannot place {n} blocks of {block_px} px in {image_size}")
    return centres


def make_scene(
    rng: np.random.Generator,
    n_blocks: int,
    image_size: tuple[int, int] = (640, 480),
    block_px: tuple[float, float] = (75.0, 25.0),
    noise_sigma: float = 0.0,
    colours: Sequence[tuple[int, int, int]] = PALETTE_BGR,
    lighting_gradient: float = 0.0,
    table: tuple[int, int, int] = TABLE_BGR,
) -> tuple[np.ndarray, tuple[TrueBlock, ...]]:
    """A BGR image of non-touching blocks at random poses, and their truth.

    Args:
        rng: random generator (placement, yaw, colour, noise).
        n_blocks: number of blocks.
        image_size: (width, height) in pixels.
        block_px: (length, width) of each block in pixels.
        noise_sigma: standard deviation of additive Gaussian noise, grey levels.
        colours: BGR colours drawn from at random.
        lighting_gradient: illumination varies linearly by this fraction across the image
            (0.4: from 80 % at the left edge to 120 % at the right, half that top to bottom).
        table: BGR colour of the table.

    Returns:
        (image, truth) with truth sorted by centre y, then x.
    """
    width, height = image_size
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[:] = table
    truth = []
    for c in _place(rng, n_blocks, image_size, block_px):
        colour = tuple(int(v) for v in colours[rng.integers(len(colours))])
        truth.append(draw_block(image, c, rng.uniform(-math.pi, math.pi), block_px, colour))
    out = image.astype(np.float64)
    if lighting_gradient:
        ys, xs = np.mgrid[0:height, 0:width]
        ramp = (xs / (width - 1) - 0.5) + 0.5 * (ys / (height - 1) - 0.5)
        out *= (1 + lighting_gradient * ramp)[..., None]
    if noise_sigma:
        out += rng.normal(0.0, noise_sigma, out.shape)
    image = np.clip(np.round(out), 0, 255).astype(np.uint8)
    return image, tuple(sorted(truth, key=lambda t: (t.center[1], t.center[0])))


def match(detections, truth, max_dist: float = 10.0):
    """Greedy nearest-centre matching; returns [(detection, true_block)] pairs."""
    pairs = sorted(
        (math.dist(d.center_px, t.center), i, j)
        for i, d in enumerate(detections)
        for j, t in enumerate(truth)
    )
    used_d: set[int] = set()
    used_t: set[int] = set()
    out = []
    for dist, i, j in pairs:
        if dist <= max_dist and i not in used_d and j not in used_t:
            used_d.add(i)
            used_t.add(j)
            out.append((detections[i], truth[j]))
    return out
