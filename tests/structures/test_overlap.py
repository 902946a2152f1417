"""`geometry.overlap_area`, the one overlap test, against the separating-axis test the
simulator's layouts and fault injector used before (`sim.world._separated`, removed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from assemblyrl import clearance
from assemblyrl.structures import geometry
from assemblyrl.types import BlockSpec, Pose

#: closer than this (m) to touching, the two tests may part by rounding: one says touching
#: (no area), the other says overlapping (the separating-axis test counted touching as that)
TOUCHING = 1e-9


def separated(a: np.ndarray, b: np.ndarray) -> bool:
    """The simulator's old test: true if two convex quadrilaterals do not overlap."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return True
    return False


def separation(a: np.ndarray, b: np.ndarray) -> float:
    """The widest gap (m) between the two along any edge normal: > 0 apart, < 0 overlapping."""
    widest = -math.inf
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]]) / np.hypot(*edge)
            pa, pb = a @ axis, b @ axis
            widest = max(widest, pb.min() - pa.max(), pa.min() - pb.max())
    return widest


coordinate = st.floats(-0.2, 0.2, allow_nan=False)
half = st.floats(0.002, 0.1, allow_nan=False)
yaw = st.floats(-math.pi, math.pi, allow_nan=False)
rectangles = st.builds(
    lambda x, y, hx, hy, t: geometry.rectangle((x, y), (hx, hy), t),
    coordinate,
    coordinate,
    half,
    half,
    yaw,
)


@settings(max_examples=1000, deadline=None, derandomize=True)
@given(rectangles, rectangles)
@example(  # found by a CI run: the two ways round part by rounding
    geometry.rectangle((0.0, 0.0), (0.0625, 0.002), 1.192092896e-07),
    geometry.rectangle((0.0, 0.0), (0.002, 0.002), 0.0),
)
def test_overlap_area_says_what_the_separating_axis_test_said(a, b):
    assume(abs(separation(a, b)) > TOUCHING)
    assert (geometry.overlap_area(a, b) <= 0.0) == separated(a, b)
    # the same area either way round, to rounding: clipping a tiny square by a long, thin
    # rectangle turned 1e-7 rad and the other way round part at 3e-8 of the area
    assert geometry.overlap_area(a, b) == pytest.approx(
        geometry.overlap_area(b, a), rel=1e-6, abs=1e-15
    )


@settings(max_examples=300, deadline=None, derandomize=True)
@given(rectangles, rectangles)
def test_overlap_area_is_the_clipped_polygons_area(a, b):
    # the formula structure validation wrote out before calling it
    assert geometry.overlap_area(a, b) == geometry.polygon_area(geometry.clip_convex(a, b))


def test_touching_shares_no_area_and_the_clearance_name_is_the_same_function():
    spec = BlockSpec((0.04, 0.02, 0.015))
    left, right = Pose(0.0, 0.0, 0.0, 0.0), Pose(0.04, 0.0, 0.0, 0.0)
    a, b = clearance.corners(left, spec), clearance.corners(right, spec)
    assert geometry.overlap_area(a, b) == 0.0
    assert clearance.overlap_area is geometry.overlap_area
    inside = clearance.corners(Pose(0.01, 0.0, 0.0, 0.0), spec)
    assert geometry.overlap_area(a, inside) == pytest.approx(0.03 * 0.02)
