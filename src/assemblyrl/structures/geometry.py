"""Geometry of block boxes: footprints as oriented rectangles, convex polygon operations.

Polygons are ``(n, 2)`` float arrays of vertices in counter-clockwise order. An empty
polygon has shape ``(0, 2)``. The tolerances that decide contact, overlap and balance live
here too, so every check uses the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

from assemblyrl.types import Point2, Slot

#: How far apart (m) a block's bottom and another's top (or the table) may be and still touch.
CONTACT_TOLERANCE = 1e-3
#: Smallest footprint intersection (m²) that counts as a contact.
MIN_CONTACT_AREA = 1e-6
#: Interpenetration (m) two blocks may have before they count as overlapping.
OVERLAP_TOLERANCE = 5e-4
#: How far (m) inside its support area a block's centre of mass must be.
BALANCE_MARGIN = 1e-3

#: Tolerance on cross products when deciding on which side of an edge a point lies (m²).
_EPS = 1e-12

EMPTY = np.zeros((0, 2))


def rectangle(center: Point2, half_size: Point2, yaw: float) -> np.ndarray:
    """Corners of a rectangle rotated by ``yaw`` about its centre.

    Args:
        center: centre (x, y) in metres.
        half_size: half the side lengths along the rectangle's own x and y axes.
        yaw: rotation about z in radians, from world +x towards world +y.

    Returns:
        A ``(4, 2)`` array of corners, counter-clockwise.
    """
    hx, hy = half_size
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s], [s, c]])
    return local @ rotation.T + np.asarray(center, dtype=float)


def polygon_area(polygon: np.ndarray) -> float:
    """Area of a simple polygon by the shoelace formula (positive if counter-clockwise)."""
    if len(polygon) < 3:
        return 0.0
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """z component of (a - o) x (b - o): positive if o -> a -> b turns left."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _clip_by_edge(points: list[np.ndarray], a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Keep the part of a polygon on the left of the directed line a -> b."""
    kept: list[np.ndarray] = []
    for i, current in enumerate(points):
        previous = points[i - 1]
        side_current = _cross(a, b, current)
        side_previous = _cross(a, b, previous)
        if side_current >= -_EPS:
            if side_previous < -_EPS:
                kept.append(_line_intersection(previous, current, side_previous, side_current))
            kept.append(current)
        elif side_previous >= -_EPS:
            kept.append(_line_intersection(previous, current, side_previous, side_current))
    return kept


def _line_intersection(p: np.ndarray, q: np.ndarray, side_p: float, side_q: float) -> np.ndarray:
    """Point where segment p -> q crosses the clipping line, from the signed sides."""
    t = side_p / (side_p - side_q)
    return p + t * (q - p)


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Intersection of two convex polygons (Sutherland–Hodgman).

    Args:
        subject: the polygon to clip, counter-clockwise.
        clip: the convex clipping polygon, counter-clockwise.

    Returns:
        The intersection polygon, counter-clockwise; ``(0, 2)`` if they do not meet.
    """
    points = list(np.asarray(subject, dtype=float))
    clip = np.asarray(clip, dtype=float)
    for i in range(len(clip)):
        if not points:
            break
        points = _clip_by_edge(points, clip[i - 1], clip[i])
    return np.array(points) if points else EMPTY.copy()


def overlap_area(a: np.ndarray, b: np.ndarray) -> float:
    """The area (m²) two convex polygons (n x 2 corners, counter-clockwise) share; 0 if they
    do not overlap (touching along an edge or at a corner shares no area).

    The one overlap test of the package: structure validation, the robot's clearance checks
    and the simulator's random layouts all ask it.
    """
    shared = clip_convex(a, b)
    return polygon_area(shared) if len(shared) >= 3 else 0.0


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull by Andrew's monotone chain.

    Args:
        points: ``(n, 2)`` array of points, in any order, duplicates allowed.

    Returns:
        Hull vertices counter-clockwise, without collinear points; fewer than three rows
        if the points are collinear or fewer than three distinct.
    """
    unique = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(unique) < 3:
        return unique
    lower = _half_hull(unique)
    upper = _half_hull(unique[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _half_hull(points: np.ndarray) -> list[np.ndarray]:
    """One chain of the monotone-chain hull, for points sorted along x (then y)."""
    chain: list[np.ndarray] = []
    for point in points:
        while len(chain) >= 2 and _cross(chain[-2], chain[-1], point) <= _EPS:
            chain.pop()
        chain.append(point)
    return chain


def contains_point(polygon: np.ndarray, point: Point2, margin: float = 0.0) -> bool:
    """Whether a point lies inside a convex polygon, at least ``margin`` from every edge.

    Args:
        polygon: convex polygon, counter-clockwise, with at least three vertices.
        point: the (x, y) point.
        margin: the distance in metres the point must keep from every edge.

    Returns:
        False for a polygon with fewer than three vertices (it has no inside).
    """
    if len(polygon) < 3:
        return False
    p = np.asarray(point, dtype=float)
    for i in range(len(polygon)):
        a, b = polygon[i - 1], polygon[i]
        length = float(np.hypot(*(b - a)))
        if length == 0.0:
            continue
        if _cross(a, b, p) / length < margin:
            return False
    return True


def footprint(slot: Slot, shrink: float = 0.0) -> np.ndarray:
    """The outline of a slot's block on the xy plane, counter-clockwise.

    Args:
        slot: the slot.
        shrink: distance in metres to move every side inwards.
    """
    length, width, _ = slot.block.size
    half = (length / 2 - shrink, width / 2 - shrink)
    return rectangle(slot.position[:2], half, slot.yaw)


def bottom_z(slot: Slot) -> float:
    """Height of the bottom face of a slot's block above the table (m)."""
    return slot.position[2] - slot.block.size[2] / 2


def top_z(slot: Slot) -> float:
    """Height of the top face of a slot's block above the table (m)."""
    return slot.position[2] + slot.block.size[2] / 2
