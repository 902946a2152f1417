"""Corners, centre, yaw and size of a rectangular contour.

Two rules give the four corners of a contour that passed the rectangle test:

* ``"paper"``: the four vertices of the polygon approximation (`cv2.approxPolyDP`), as the
  paper does. The vertices are contour points near the corners, so a corner that the
  segmentation rounded off moves them by a pixel or two, which on a 25-pixel short side is
  several degrees of yaw.
* ``"min_area_rect"``: the minimum-area rectangle around every contour point
  (`cv2.minAreaRect`), which fits all edge pixels at once, centred on the blob's
  sub-pixel centroid when the detector supplies one.

Either way the corners are then labelled as the paper labels them: the two points with the
largest x are the right ones, the others the left ones, and on each side the one with the
smaller y is the top one. For a rectangle the two largest-x corners always share an edge,
so this gives a proper cyclic order top-left, top-right, bottom-right, bottom-left.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from assemblyrl.types import Point2


@dataclass(frozen=True)
class RectGeometry:
    """What the detector reports about one rectangle, in pixels and radians."""

    center: Point2
    corners: tuple[Point2, Point2, Point2, Point2]
    yaw: float
    size: Point2


def wrap_half_turn(angle: float) -> float:
    """Wrap an axis angle (defined modulo pi) into (-pi/2, pi/2]."""
    wrapped = math.remainder(angle, math.pi)  # in [-pi/2, pi/2]
    return math.pi / 2 if wrapped <= -math.pi / 2 else wrapped


def order_corners(points: np.ndarray) -> np.ndarray:
    """Label four points top-left, top-right, bottom-right, bottom-left, as the paper does.

    Args:
        points: ``(4, 2)`` array of (x, y) pixel coordinates.

    Returns:
        ``(4, 2)`` array in the order TL, TR, BR, BL.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(4, 2)
    # Stable sort by x, ties broken by y, so that the labelling is deterministic.
    by_x = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    left, right = by_x[:2], by_x[2:]
    tl, bl = left[np.argsort(left[:, 1], kind="stable")]
    tr, br = right[np.argsort(right[:, 1], kind="stable")]
    return np.array([tl, tr, br, bl])


def geometry_from_corners(corners: np.ndarray) -> RectGeometry:
    """Centre, long-axis yaw and (long, short) size of four ordered corners.

    The long axis is the direction of the longer pair of opposite edges; its direction is
    the mean of those two edges, so that neither edge alone decides the angle.

    Args:
        corners: ``(4, 2)`` array ordered TL, TR, BR, BL.
    """
    tl, tr, br, bl = np.asarray(corners, dtype=np.float64)
    across = (tr - tl) + (br - bl)  # the top and bottom edges, both left to right
    down = (bl - tl) + (br - tr)  # the left and right edges, both top to bottom
    len_across, len_down = np.hypot(*across) / 2, np.hypot(*down) / 2
    axis = across if len_across >= len_down else down
    yaw = wrap_half_turn(math.atan2(axis[1], axis[0]))
    center = corners.mean(axis=0)
    return RectGeometry(
        center=(float(center[0]), float(center[1])),
        corners=tuple((float(x), float(y)) for x, y in corners),  # type: ignore[arg-type]
        yaw=yaw,
        size=(float(max(len_across, len_down)), float(min(len_across, len_down))),
    )


def _rule_paper(contour: np.ndarray, polygon: np.ndarray, centroid: Point2 | None) -> RectGeometry:
    # The paper's centre is the corners' mean; the sub-pixel centroid is not used.
    return geometry_from_corners(order_corners(polygon.reshape(4, 2)))


def _rule_min_area_rect(
    contour: np.ndarray, polygon: np.ndarray, centroid: Point2 | None
) -> RectGeometry:
    rect = cv2.minAreaRect(contour)
    box = cv2.boxPoints(rect).astype(np.float64)
    # The rectangle's centre is quantised with the outline; a sub-pixel centroid, if there
    # is one, is better, and the rectangle is moved onto it.
    center = np.asarray(centroid if centroid is not None else rect[0], dtype=np.float64)
    box += center - np.asarray(rect[0], dtype=np.float64)
    geom = geometry_from_corners(order_corners(box))
    return RectGeometry(
        center=(float(center[0]), float(center[1])),
        corners=geom.corners,
        yaw=geom.yaw,
        size=geom.size,
    )


#: Corner rules by name: (contour, 4-vertex polygon approximation, sub-pixel centroid or
#: None) -> geometry.
CORNER_RULES: dict[str, Callable[[np.ndarray, np.ndarray, Point2 | None], RectGeometry]] = {
    "paper": _rule_paper,
    "min_area_rect": _rule_min_area_rect,
}
