"""Room for the blocks: batches of loose blocks, the pick area's checks, the views that tile it."""

import itertools
import math

import numpy as np
import pytest

from assemblyrl.camera import Intrinsics, WristMount, camera_pose
from assemblyrl.errors import ConfigError
from assemblyrl.feeding import FEED_DENSITY, feed_batches, footprint
from assemblyrl.sim.robots import ARMS
from assemblyrl.structures import get_builtin
from assemblyrl.structures.spec import Structure
from assemblyrl.types import BlockSpec, Slot
from assemblyrl.viewpoints import LOOSE_TOP, TILE_OVERLAP, look_views, pick_tiles
from assemblyrl.workcell import CellLayout, check_pick_area, pick_area

PANDA_REACH = ARMS["panda"].model().reach


def area_of(structure, slots, layout):
    return sum(footprint(structure.slot(s).block, layout.clearance) for s in slots)


@pytest.mark.parametrize("name", ["tower", "wall", "wall:2x5", "tower:4"])
def test_blocks_that_fit_the_pick_area_come_in_one_batch(name):
    structure = get_builtin(name)
    (batch,) = feed_batches(structure, CellLayout())
    assert batch == structure.bottom_up_order()


@pytest.mark.parametrize(
    ("name", "sizes"),
    [
        ("wall:5x4", [9, 9]),
        ("wall:3x5", [7, 7]),
        ("tower:10", [7, 7, 6]),
        ("tower:5", [5, 5]),
        ("wall:4x13", None),
    ],
)
def test_more_blocks_come_in_balanced_batches_each_built_from_what_it_brings(name, sizes):
    structure, layout = get_builtin(name), CellLayout()
    batches = feed_batches(structure, layout)
    area = layout.pick_size[0] * layout.pick_size[1]
    assert area_of(structure, structure.ids, layout) > FEED_DENSITY * area
    if sizes is not None:
        assert [len(b) for b in batches] == sizes
    # each batch fits, and fewer batches could not hold the blocks
    assert all(area_of(structure, b, layout) <= FEED_DENSITY * area for b in batches)
    assert area_of(structure, structure.ids, layout) > (len(batches) - 1) * FEED_DENSITY * area
    # in bottom-up order, and every slot's predecessors come in its batch or before
    assert tuple(s for b in batches for s in b) == structure.bottom_up_order()
    fed: set[str] = set()
    for batch in batches:
        fed |= set(batch)
        assert all(set(structure.predecessors(s)) <= fed for s in batch)


def best_split(areas, capacity):
    """By brute force: the fewest runs within `capacity`, and their smallest largest run."""
    n = len(areas)
    for k in range(n):
        largest = []
        for cuts in itertools.combinations(range(1, n), k):
            bounds = [0, *cuts, n]
            runs = [sum(areas[a:b]) for a, b in itertools.pairwise(bounds)]
            if max(runs) <= capacity + 1e-12:
                largest.append(max(runs))
        if largest:
            return k + 1, min(largest)
    raise AssertionError("unreachable")


SIZES = ((0.075, 0.025, 0.015), (0.05, 0.05, 0.05), (0.15, 0.05, 0.015), (0.03, 0.03, 0.03))


@pytest.mark.parametrize("seed", range(40))
def test_mixed_blocks_come_in_the_fewest_batches_with_the_smallest_largest(seed):
    # a row of loose-standing blocks of random sizes (no precedence: the order is the row's)
    rng = np.random.default_rng(seed)
    specs = [BlockSpec(size=SIZES[i]) for i in rng.integers(len(SIZES), size=rng.integers(1, 8))]
    x, slots = 0.0, []
    for i, spec in enumerate(specs):
        slots.append(Slot(f"s{i}", (x + spec.size[0] / 2, 0.0, spec.size[2] / 2), 0.0, spec))
        x += spec.size[0] + 0.01
    structure = Structure("row", tuple(slots))
    layout = CellLayout(pick_size=(0.3, float(rng.uniform(0.07, 0.4))))
    area = layout.pick_size[0] * layout.pick_size[1]
    areas = [footprint(s.block, layout.clearance) for s in slots]
    if max(areas) > FEED_DENSITY * area:
        with pytest.raises(ConfigError, match="does not fit"):
            feed_batches(structure, layout)
        return
    batches = feed_batches(structure, layout)
    assert tuple(s for b in batches for s in b) == structure.bottom_up_order()
    if sum(areas) <= FEED_DENSITY * area:
        assert len(batches) == 1
        return
    count, largest = best_split([areas[int(s[1:])] for s in structure.bottom_up_order()],
                                FEED_DENSITY * area)  # fmt: skip
    assert len(batches) == count
    got = max(sum(areas[int(s[1:])] for s in b) for b in batches)
    assert got == pytest.approx(largest)


def test_a_block_larger_than_the_pick_area_is_refused():
    tiny = CellLayout(pick_size=(0.09, 0.06))
    with pytest.raises(ConfigError, match=r"does not fit the 0\.09 x 0\.06 m pick area"):
        feed_batches(get_builtin("wall:5x4"), tiny)


@pytest.mark.parametrize("robot", ["panda", "kinova"])
def test_the_default_pick_area_passes_its_checks(robot):
    for name in ("tower", "wall", "wall:5x4", "pyramid:3", "tower:25", "wall:4x13"):
        check_pick_area(CellLayout(), ARMS[robot].model().reach, get_builtin(name))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("-0.2,-0.24,0.5,0.4", r"out of reach: a block at \(0.02, -0.41\) would be 0.75 m"),
        ("-0.25,-0.25,0.4,0.3", "comes too near the arm"),
        ("-0.2,0.05,0.3,0.2", "overlaps the build area of wall"),
        ("-0.2,-0.2,0.05,0.3", "narrower than a block"),
    ],
)
def test_a_pick_area_the_arm_cannot_serve_is_refused(text, message):
    centre, size = pick_area(text)
    with pytest.raises(ConfigError, match=message):
        check_pick_area(
            CellLayout(pick_center=centre, pick_size=size), PANDA_REACH, get_builtin("wall")
        )


@pytest.mark.parametrize("text", ["1,2", "a,b,c,d", "-0.2,-0.2,0,0.3", "nan,0,0.3,0.3"])
def test_a_malformed_pick_area_is_refused(text):
    with pytest.raises(ConfigError, match="--pick-area"):
        pick_area(text)


class Eyes:
    """What `pick_tiles` asks of an arm: its camera and where it sits."""

    mount = WristMount()
    intrinsics = Intrinsics()


def frame_at(view, top=0.0):
    """What a view's frame shows of the plane `top` above the table, as (min xy, max xy)."""
    eye, axes = camera_pose(view, Eyes.mount)
    camera = Eyes.intrinsics
    corners = []
    for u in (0, camera.width):
        for v in (0, camera.height):
            ray = axes @ np.array([(u - camera.width / 2) / camera.focal_px,
                                   (v - camera.height / 2) / camera.focal_px, 1.0])  # fmt: skip
            corners.append(eye[:2] + ray[:2] * ((eye[2] - top) / ray[2]))
    return np.min(corners, axis=0), np.max(corners, axis=0)


def test_one_view_holds_the_default_pick_area():
    layout = CellLayout()
    assert pick_tiles(layout, Eyes()) == (layout.pick_center,)
    lo, hi = frame_at(look_views(layout, Eyes())[0], LOOSE_TOP)
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    assert np.all(lo <= [cx - sx / 2, cy - sy / 2]) and np.all(hi >= [cx + sx / 2, cy + sy / 2])


def test_views_tile_a_pick_area_too_large_for_one_and_overlap_by_a_block():
    layout = CellLayout(pick_center=(-0.2, -0.25), pick_size=(1.2, 0.6))
    tiles = pick_tiles(layout, Eyes())
    frames = [frame_at(v, LOOSE_TOP) for v in look_views(layout, Eyes())[: len(tiles)]]
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    xs, ys = sorted({x for x, _ in tiles}), sorted({y for _, y in tiles})
    assert len(tiles) == len(xs) * len(ys) and len(xs) > 1 and len(ys) > 1
    # at the top of a 5 cm cube every point of the area is in a frame, and a block lying
    # across a seam (TILE_OVERLAP long) is whole in one of the two frames beside it
    for x in np.linspace(cx - sx / 2, cx + sx / 2, 61):
        for y in np.linspace(cy - sy / 2, cy + sy / 2, 31):
            assert any(np.all(lo - 1e-9 <= (x, y)) and np.all((x, y) <= hi + 1e-9)
                       for lo, hi in frames)  # fmt: skip
    by_tile = dict(zip(tiles, frames, strict=True))
    for a, b in itertools.pairwise(xs):
        overlap = by_tile[(a, ys[0])][1][0] - by_tile[(b, ys[0])][0][0]
        assert overlap >= TILE_OVERLAP - 1e-9
    for a, b in itertools.pairwise(ys):
        overlap = by_tile[(xs[0], a)][1][1] - by_tile[(xs[0], b)][0][1]
        assert overlap >= TILE_OVERLAP - 1e-9
    # row by row, each row the other way: the next view is always a neighbour
    steps = [math.dist(p, q) for p, q in itertools.pairwise(tiles)]
    assert max(steps) <= max(np.diff(xs).max(), np.diff(ys).max()) + 1e-9


def test_feeding_counts_each_block_with_its_clearance():
    assert footprint(BlockSpec(size=(0.075, 0.025, 0.015)), 0.025) == pytest.approx(0.1 * 0.05)


def test_the_sequencing_environment_refuses_a_structure_fed_in_batches():
    import gymnasium as gym

    import assemblyrl  # noqa: F401  (registers the environments)

    with pytest.raises(ConfigError, match="come in 2 batches"):
        gym.make("assemblyrl/Sequencing-v0", structure="wall:5x4")
