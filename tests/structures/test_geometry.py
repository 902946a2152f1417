"""Planar geometry on small exact cases."""

import math

import numpy as np
import pytest

from assemblyrl.structures import geometry
from assemblyrl.types import Slot


def square(x0: float, y0: float, side: float) -> np.ndarray:
    return geometry.rectangle((x0 + side / 2, y0 + side / 2), (side / 2, side / 2), 0.0)


def test_rectangle_corners_counter_clockwise_and_rotated():
    corners = geometry.rectangle((1.0, 2.0), (0.5, 0.25), math.pi / 2)
    # Turned a quarter: the long side now runs along y.
    expected = [[1.25, 1.5], [1.25, 2.5], [0.75, 2.5], [0.75, 1.5]]
    np.testing.assert_allclose(corners, expected, atol=1e-12)
    assert geometry.polygon_area(corners) == pytest.approx(0.5)


def test_polygon_area_sign_follows_orientation():
    unit = square(0.0, 0.0, 1.0)
    assert geometry.polygon_area(unit) == pytest.approx(1.0)
    assert geometry.polygon_area(unit[::-1]) == pytest.approx(-1.0)
    assert geometry.polygon_area(unit[:2]) == 0.0


def test_clip_convex_overlapping_squares():
    inter = geometry.clip_convex(square(0.0, 0.0, 1.0), square(0.5, 0.5, 1.0))
    assert geometry.polygon_area(inter) == pytest.approx(0.25)
    np.testing.assert_allclose(inter.min(axis=0), [0.5, 0.5])
    np.testing.assert_allclose(inter.max(axis=0), [1.0, 1.0])


def test_clip_convex_disjoint_and_contained():
    assert geometry.clip_convex(square(0.0, 0.0, 1.0), square(2.0, 0.0, 1.0)).shape == (0, 2)
    inner = square(0.25, 0.25, 0.5)
    assert geometry.polygon_area(geometry.clip_convex(inner, square(0, 0, 1))) == pytest.approx(
        0.25
    )


def test_clip_convex_rotated_square_gives_octagon():
    diamond = geometry.rectangle((0.0, 0.0), (0.5, 0.5), math.pi / 4)
    inter = geometry.clip_convex(geometry.rectangle((0.0, 0.0), (0.5, 0.5), 0.0), diamond)
    # Square of side 1 and the same square turned 45°: a regular octagon.
    side = 1 / (1 + math.sqrt(2))
    assert len(geometry.convex_hull(inter)) == 8
    assert geometry.polygon_area(inter) == pytest.approx(2 * (1 + math.sqrt(2)) * side**2)


def test_convex_hull_drops_interior_and_collinear_points():
    points = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2], [1, 1], [0.5, 1.5], [0, 0]])
    hull = geometry.convex_hull(points)
    assert {tuple(p) for p in hull} == {(0, 0), (2, 0), (2, 2), (0, 2)}
    assert geometry.polygon_area(hull) == pytest.approx(4.0)
    assert len(geometry.convex_hull(np.array([[0, 0], [1, 1], [2, 2]]))) < 3


def test_contains_point_with_margin():
    unit = square(0.0, 0.0, 1.0)
    assert geometry.contains_point(unit, (0.5, 0.5), margin=0.49)
    assert not geometry.contains_point(unit, (0.5, 0.5), margin=0.51)
    assert geometry.contains_point(unit, (1.0, 0.5))
    assert not geometry.contains_point(unit, (1.01, 0.5))
    assert not geometry.contains_point(unit[:2], (0.5, 0.0))


def test_block_faces_and_footprint():
    slot = Slot("s", (0.1, 0.2, 0.0225), math.pi / 2)
    assert geometry.bottom_z(slot) == pytest.approx(0.015)
    assert geometry.top_z(slot) == pytest.approx(0.03)
    outline = geometry.footprint(slot)
    np.testing.assert_allclose(outline.min(axis=0), [0.0875, 0.1625])
    np.testing.assert_allclose(outline.max(axis=0), [0.1125, 0.2375])
    shrunk = geometry.footprint(slot, shrink=0.001)
    np.testing.assert_allclose(shrunk.max(axis=0), [0.1115, 0.2365])
