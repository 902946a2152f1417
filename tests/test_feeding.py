"""Room for the blocks: batches of loose blocks, the pick area's checks, the views that tile it."""

import math

import numpy as np
import pytest

from assemblyrl.camera import Intrinsics, WristMount, camera_pose
from assemblyrl.errors import ConfigError
from assemblyrl.feeding import FEED_DENSITY, MAX_PICK_DENSITY, feed_batches, footprint
from assemblyrl.structures import get_builtin
from assemblyrl.types import BlockSpec, Reach
from assemblyrl.viewpoints import TILE_OVERLAP, look_views, pick_tiles
from assemblyrl.workcell import CellLayout, check_pick_area, pick_area

PANDA_REACH = Reach(base=(-0.6, 0.0, 0.0), min_radius=0.25, max_radius=0.7, max_height=0.6)


def area_of(structure, slots, layout):
    return sum(footprint(structure.slot(s).block, layout.clearance) for s in slots)


@pytest.mark.parametrize("name", ["tower", "wall", "wall:2x5", "tower:5"])
def test_blocks_that_fit_the_pick_area_come_in_one_batch(name):
    structure = get_builtin(name)
    (batch,) = feed_batches(structure, CellLayout())
    assert batch == structure.bottom_up_order()


@pytest.mark.parametrize(
    ("name", "sizes"),
    [("wall:5x4", [9, 9]), ("wall:3x5", [7, 7]), ("tower:10", [7, 6, 7]), ("wall:4x13", None)],
)
def test_more_blocks_come_in_balanced_batches_each_built_from_what_it_brings(name, sizes):
    structure, layout = get_builtin(name), CellLayout()
    batches = feed_batches(structure, layout)
    area = layout.pick_size[0] * layout.pick_size[1]
    assert area_of(structure, structure.ids, layout) > MAX_PICK_DENSITY * area
    if sizes is not None:
        assert [len(b) for b in batches] == sizes
    # each batch fits, none could be merged with the next, and sizes differ by at most two
    assert all(area_of(structure, b, layout) <= FEED_DENSITY * area for b in batches)
    lengths = [len(b) for b in batches]
    assert max(lengths) - min(lengths) <= 2
    assert sum(lengths) * footprint(structure.slots[0].block, 0.025) > (len(batches) - 1) * (
        FEED_DENSITY * area
    )
    # in bottom-up order, and every slot's predecessors come in its batch or before
    assert tuple(s for b in batches for s in b) == structure.bottom_up_order()
    fed: set[str] = set()
    for batch in batches:
        fed |= set(batch)
        assert all(set(structure.predecessors(s)) <= fed for s in batch)


def test_a_block_larger_than_the_pick_area_is_refused():
    tiny = CellLayout(pick_size=(0.09, 0.06))
    with pytest.raises(ConfigError, match=r"does not fit the 0\.09 x 0\.06 m pick area"):
        feed_batches(get_builtin("wall:5x4"), tiny)


def test_the_default_pick_area_passes_its_checks():
    for name in ("tower", "wall", "wall:5x4", "pyramid:3"):
        check_pick_area(CellLayout(), PANDA_REACH, get_builtin(name))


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


def frame_on_table(view):
    """The corners of a view's frame on the table (z = 0), as (min xy, max xy)."""
    eye, axes = camera_pose(view, Eyes.mount)
    camera = Eyes.intrinsics
    corners = []
    for u in (0, camera.width):
        for v in (0, camera.height):
            ray = axes @ np.array([(u - camera.width / 2) / camera.focal_px,
                                   (v - camera.height / 2) / camera.focal_px, 1.0])  # fmt: skip
            corners.append(eye[:2] + ray[:2] * (eye[2] / ray[2]))
    return np.min(corners, axis=0), np.max(corners, axis=0)


def test_one_view_holds_the_default_pick_area():
    layout = CellLayout()
    assert pick_tiles(layout, Eyes()) == (layout.pick_center,)
    lo, hi = frame_on_table(look_views(layout, Eyes())[0])
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    assert np.all(lo <= [cx - sx / 2, cy - sy / 2]) and np.all(hi >= [cx + sx / 2, cy + sy / 2])


def test_views_tile_a_pick_area_too_large_for_one_and_overlap_by_a_block():
    layout = CellLayout(pick_center=(-0.2, -0.25), pick_size=(1.2, 0.6))
    tiles = pick_tiles(layout, Eyes())
    views = look_views(layout, Eyes())[: len(tiles)]
    frames = [frame_on_table(v) for v in views]
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    assert len(tiles) == 6  # 3 along x, 2 along y
    # together they hold the whole area
    lo = np.min([f[0] for f in frames], axis=0)
    hi = np.max([f[1] for f in frames], axis=0)
    assert np.all(lo <= [cx - sx / 2 + 1e-9, cy - sy / 2 + 1e-9])
    assert np.all(hi >= [cx + sx / 2 - 1e-9, cy + sy / 2 - 1e-9])
    # neighbours along a row overlap by at least a block's length; rows go back and forth
    first, second = frames[0], frames[1]
    assert min(first[1][0], second[1][0]) - max(first[0][0], second[0][0]) >= TILE_OVERLAP - 1e-9
    assert tiles[2][0] == pytest.approx(tiles[3][0])
    assert math.dist(tiles[0], tiles[5]) < math.dist(tiles[0], tiles[3])


def test_feeding_counts_each_block_with_its_clearance():
    assert footprint(BlockSpec(size=(0.075, 0.025, 0.015)), 0.025) == pytest.approx(0.1 * 0.05)


def test_the_sequencing_environment_refuses_a_structure_fed_in_batches():
    import gymnasium as gym

    import assemblyrl  # noqa: F401  (registers the environments)

    with pytest.raises(ConfigError, match="come in 2 batches"):
        gym.make("assemblyrl/Sequencing-v0", structure="wall:5x4")
