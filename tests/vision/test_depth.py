"""Depth in vision: a block's top face, its size, a placed block's face among 3-D points,
blocks of two heights told apart, the camera's geometry, and the frame noise estimate."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from assemblyrl.camera import (
    Intrinsics,
    WristMount,
    back_project,
    camera_pose,
    frame_outline,
    view_pose,
)
from assemblyrl.types import BlockSpec, Detection, Pose
from assemblyrl.vision.depth import (
    covered,
    face_points,
    find_top,
    fit_cut_top,
    hidden_share,
    leaning_block,
    lying_spec,
    nearest_spec,
    read_face,
    split_by_height,
    split_by_shape,
    top_face,
)
from assemblyrl.vision.image import noise_level

JENGA, CUBE = BlockSpec(), BlockSpec((0.05, 0.05, 0.05))
K = Intrinsics()


def flat(depth: float = 0.4) -> np.ndarray:
    return np.full((K.height, K.width), depth, np.float32)


def test_a_camera_above_a_point_sees_it_at_the_image_centre():
    mount = WristMount()
    for yaw in (0.0, 0.7, -2.0):
        tool = view_pose((-0.2, 0.1), 0.4, yaw, mount)
        eye, rotation = camera_pose(tool, mount)
        assert eye == pytest.approx([-0.2, 0.1, 0.4])
        assert rotation[:, 2] == pytest.approx([0, 0, -1])  # looking straight down
        points = back_project(flat(0.4), K, eye, rotation)
        centre = points[K.height // 2 - 1 : K.height // 2 + 1, K.width // 2 - 1 : K.width // 2 + 1]
        assert centre.reshape(-1, 3).mean(axis=0) == pytest.approx([-0.2, 0.1, 0.0], abs=1e-6)


def test_back_projection_keeps_metric_distances_on_the_table():
    eye, rotation = camera_pose(view_pose((0.0, 0.0), 0.4, 0.0, WristMount()), WristMount())
    points = back_project(flat(0.4), K, eye, rotation)
    # one pixel on the table from 0.4 m is 0.4 / focal metres
    assert points[100, 201, 0] - points[100, 200, 0] == pytest.approx(0.4 / K.focal_px)
    # image +x is world +x and image +y world -y at yaw 0 (as the calibration plots read)
    assert points[100, 300, 0] > points[100, 200, 0] and points[300, 100, 1] < points[200, 100, 1]


def test_the_top_face_of_a_tall_block_leaves_its_sides_out():
    depth = flat(0.4)
    depth[200:260, 300:360] = 0.35  # a cube's top, 5 cm up
    depth[200:260, 360:372] = 0.37  # a side face seen in perspective, lower
    outline = ((300.0, 200.0), (372.0, 200.0), (372.0, 260.0), (300.0, 260.0))
    detection = Detection((336.0, 230.0), outline, 0.0, 72 * 60, (72.0, 60.0))
    face, top = top_face(detection, depth)
    assert top == pytest.approx(0.35)
    assert face.center_px == pytest.approx((330.0, 230.0), abs=0.6)
    assert face.size_px == pytest.approx((60.0, 60.0), abs=1.5)


def test_a_face_read_by_a_noisy_sensor_is_found_whole():
    # half a metre up the Gen3's stereo readings of one face spread over 5 mm in 1 mm steps,
    # a few missing: the face is still the whole 88 x 30 px rectangle, at its median depth
    rng = np.random.default_rng(0)
    depth = flat(0.55)
    noisy = 0.535 + np.round(rng.normal(0.0, 0.0013, (30, 88)), 3)
    noisy[rng.random((30, 88)) < 0.05] = np.nan
    depth[200:230, 300:388] = noisy
    outline = ((300.0, 200.0), (388.0, 200.0), (388.0, 230.0), (300.0, 230.0))
    detection = Detection((344.0, 215.0), outline, 0.0, 88 * 30, (88.0, 30.0))
    face, top = top_face(detection, depth)
    assert top == pytest.approx(0.535, abs=0.0005)
    assert face.size_px == pytest.approx((88.0, 30.0), abs=2.5)
    assert face.center_px == pytest.approx((344.0, 215.0), abs=1.0)


def test_sizes_are_matched_by_footprint_and_height():
    assert nearest_spec((0.075, 0.025, 0.015), [JENGA, CUBE], 0.008) == JENGA
    assert nearest_spec((0.051, 0.049, 0.05), [JENGA, CUBE], 0.008) == CUBE
    # a Jenga block lying on another is still one (its face is higher than its height)
    assert nearest_spec((0.075, 0.025, 0.03), [JENGA, CUBE], 0.008) == JENGA
    # a block on its side (75 x 15 face) matches nothing; nor does a face below a block's height
    assert nearest_spec((0.075, 0.015, 0.025), [JENGA, CUBE], 0.008) is None
    assert nearest_spec((0.05, 0.05, 0.02), [CUBE], 0.008) is None


def box_points(poses_and_specs, size=0.3, step=0.001) -> np.ndarray:
    """A height map seen from above: the table, and boxes on it (tilted ones included)."""
    xs = np.arange(-size / 2, size / 2, step)
    x, y = np.meshgrid(xs, xs)
    z = np.zeros_like(x)
    for pose, spec, tilt in poses_and_specs:
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        along, across = c * (x - pose.x) + s * (y - pose.y), -s * (x - pose.x) + c * (y - pose.y)
        inside = (np.abs(along) <= spec.size[0] / 2) & (np.abs(across) <= spec.size[1] / 2)
        top = pose.z + spec.size[2] / 2 + math.tan(tilt) * along
        z = np.where(inside, np.maximum(z, top), z)
    return np.stack([x, y, z], axis=-1)


def test_find_top_measures_a_placed_block():
    target = Pose(0.0, 0.0, 0.0075, 0.0)
    placed = Pose(0.012, -0.004, 0.0075, math.radians(15))
    seen = find_top(box_points([(placed, JENGA, 0.0)]), target, JENGA, 0.035)
    assert seen.pose.x == pytest.approx(0.012, abs=1e-3)
    assert seen.pose.y == pytest.approx(-0.004, abs=1e-3)
    assert seen.pose.z == pytest.approx(0.0075, abs=1e-3)
    assert math.degrees(seen.pose.yaw) % 180 == pytest.approx(15, abs=1.5)
    assert seen.footprint == pytest.approx((0.075, 0.025), abs=0.002)
    assert seen.tilt == pytest.approx(0.0, abs=0.01)


def test_find_top_sees_a_tilt_and_leaves_known_neighbours_out():
    target = Pose(0.0, 0.0, 0.0075, 0.0)
    tilted = find_top(box_points([(target, JENGA, math.radians(8))]), target, JENGA, 0.035)
    assert math.degrees(tilted.tilt) == pytest.approx(8, abs=1)
    # a neighbour touching the slot's block, end to end, is not taken for part of it
    neighbour = Pose(0.076, 0.0, 0.0075, 0.0)
    points = box_points([(target, JENGA, 0.0), (neighbour, JENGA, 0.0)])
    alone = find_top(points, target, JENGA, 0.035, beside=[(neighbour, JENGA)])
    # (the neighbour's face is left out with a 1.5 mm margin, which trims this one's end)
    assert alone.footprint == pytest.approx((0.075, 0.025), abs=0.003)
    assert alone.pose.x == pytest.approx(0.0, abs=0.002)
    # nothing at the slot's height: no face
    assert find_top(box_points([]), target, JENGA, 0.035) is None


def test_a_block_resting_on_the_slots_block_hides_part_of_it_a_known_one_does_not():
    target = Pose(0.0, 0.0, 0.0075, 0.0)

    def hidden(points, beside=()):
        face = face_points(points, target, JENGA, 0.035, beside)
        return hidden_share(points, target, JENGA, beside, None if face is None else face[0])

    assert hidden(box_points([(target, JENGA, 0.0)])) == 0.0
    # one fallen across it, turned 90 degrees: its 25 mm width over the 75 mm length
    fallen = Pose(0.0, 0.0, 0.0225, math.pi / 2)
    points = box_points([(target, JENGA, 0.0), (fallen, JENGA, 0.0)])
    assert hidden(points) == pytest.approx(1 / 3, abs=0.03)
    # ... unless it is known (a placed block, or a loose one seen)
    assert hidden(points, beside=[(fallen, JENGA)]) == 0.0
    # the slot's own block, tilted 9 degrees with its low end where its top should be and its
    # far end propped 12 mm higher, does not hide itself
    tilt = math.radians(9)
    propped = Pose(0.0, 0.0, 0.0075 + 0.0375 * math.tan(tilt), 0.0)
    assert hidden(box_points([(propped, JENGA, tilt)])) == 0.0
    # with no face seen, what stands over the slot's top hides it
    gone = box_points([(Pose(0.0, 0.0, 0.0225, 0.0), JENGA, 0.0)])  # one a course up
    assert hidden_share(gone, target, JENGA) == pytest.approx(1.0)


def test_blocks_of_two_heights_touching_are_told_apart_by_depth():
    depth = flat(0.4)
    depth[200:230, 200:350] = 0.4 - 0.015  # a plank, 15 mm high
    depth[160:200, 260:300] = 0.4 - 0.04  # a cube 40 mm high, touching it
    outline = ((200, 160), (350, 160), (350, 230), (200, 230))
    found = split_by_height(outline, depth, 0.4, [0.015, 0.04], 100)
    sizes = sorted(d.size_px for d in found)
    assert len(sizes) == 2
    assert sizes[0] == pytest.approx((40, 40), abs=1.5)
    assert sizes[1] == pytest.approx((150, 30), abs=1.5)


def _along(x, y, angle_deg, ahead, aside):
    a = math.radians(angle_deg)
    return (
        x + ahead * math.cos(a) - aside * math.sin(a),
        y + ahead * math.sin(a) + aside * math.cos(a),
    )


def _face(depth, centre, angle_deg, length_px, width_px, top=0.4 - 0.015):
    corners = cv2.boxPoints((centre, (length_px, width_px), angle_deg))
    mask = np.zeros(depth.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(corners).astype(np.int32), 1)
    depth[mask.astype(bool)] = top
    return corners


def test_blocks_of_one_height_that_touch_are_told_apart_by_their_shape():
    # from 0.4 m a Jenga face (75 x 25 mm) 15 mm up is 75 / 385 * focal pixels long
    scale = K.focal_px / (0.4 - 0.015)
    length, width = 0.075 * scale, 0.025 * scale
    faces = [(0.075, 0.025, 0.015)]
    for placement in (
        [((300, 200), 0), ((300, 200 + width), 0)],  # side by side
        [((300, 200), 0), ((300 + length / 2 + width / 2, 200 + length / 2 - width / 2), 90)],
        # end to end, turned 20 degrees, half a width aside
        [((250, 220), 20), (_along(250, 220, 20, length, width / 2), 20)],
    ):
        depth = flat()
        corners = [_face(depth, c, a, length, width) for c, a in placement]
        blob = (depth < 0.39).astype(np.uint8)
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        assert len(contours) == 1  # one blob
        found = split_by_shape(contours[0].reshape(-1, 2), depth, 0.4, faces, K.focal_px)
        assert len(found) == 2
        centres = sorted(tuple(d.center_px) for d in found)
        truth = sorted(tuple(c.mean(axis=0)) for c in corners)
        assert np.asarray(centres) == pytest.approx(np.asarray(truth), abs=2.0)


def test_five_blocks_of_one_height_touching_are_all_told_apart():
    # a heap of knocked blocks lying flat: as many rectangles as the blob's area holds
    scale = K.focal_px / (0.4 - 0.015)
    length, width = 0.075 * scale, 0.025 * scale
    depth = flat()
    placement = [((250 + i * length, 200), 0) for i in range(3)]  # three end to end
    placement += [((250 + length / 2, 200 + width), 0), ((250 + 3 * length / 2, 200 + width), 0)]
    corners = [_face(depth, c, a, length, width) for c, a in placement]
    blob = (depth < 0.39).astype(np.uint8)
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    assert len(contours) == 1
    outline = contours[0].reshape(-1, 2)
    found = split_by_shape(outline, depth, 0.4, [(0.075, 0.025, 0.015)], K.focal_px)
    assert len(found) == 5
    centres = sorted(tuple(d.center_px) for d in found)
    truth = sorted(tuple(c.mean(axis=0)) for c in corners)
    assert np.asarray(centres) == pytest.approx(np.asarray(truth), abs=2.0)
    # split by height (all at one height), the one face that is no rectangle is split by shape
    faces = [(0.075, 0.025, 0.015)]
    by_height = split_by_height(outline, depth, 0.4, [0.015, 0.03], 100, faces, K.focal_px)
    split = sorted(tuple(d.center_px) for d in by_height)
    assert np.asarray(split) == pytest.approx(np.asarray(centres), abs=0.5)


def test_blocks_touching_are_told_apart_where_a_stereo_sensor_reads_nothing_along_their_edges():
    # three end to end, the middle one a third of a width aside: the sensor reads nothing
    # on a band of pixels along every edge, the shared ones too (seed 30707's wall)
    scale = K.focal_px / (0.4 - 0.015)
    length, width = 0.075 * scale, 0.025 * scale
    depth = flat()
    placement = [
        ((200, 200), 0),
        ((200 + length, 200 + width / 3), 0),
        ((200 + 2 * length, 200), 0),
    ]
    corners = [_face(depth, c, a, length, width) for c, a in placement]
    blob = (depth < 0.39).astype(np.uint8)
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    (outline,) = [c.reshape(-1, 2) for c in contours]
    for c in corners:  # two pixels unread along each block's outline
        cv2.polylines(depth, [np.round(c).astype(np.int32)], True, float("nan"), 2)
    found = split_by_shape(outline, depth, 0.4, [(0.075, 0.025, 0.015)], K.focal_px)
    centres = sorted(tuple(d.center_px) for d in found)
    truth = sorted(tuple(c.mean(axis=0)) for c in corners)
    # each within 3 px (2 mm) of its block's centre, where the unread ends leave some play
    assert len(found) == 3 and np.asarray(centres) == pytest.approx(np.asarray(truth), abs=3.0)


def test_a_rectangle_the_depth_read_a_third_of_is_no_block():
    # the colour outline of a block the depth sensor read only a third of (a shadow over the
    # rest): the rectangle that third allows is mostly guesswork, not a block found
    scale = K.focal_px / (0.4 - 0.015)
    length, width = 0.075 * scale, 0.025 * scale
    depth = flat()
    corners = _face(depth, (200, 200), 0, length, width)
    depth[:, round(200 - length / 2 + length / 3) :] = float("nan")
    faces = [(0.075, 0.025, 0.015)]
    assert split_by_shape(corners.tolist(), depth, 0.4, faces, K.focal_px, whole=False) == []


def test_a_face_of_one_blocks_size_with_a_bite_out_of_it_is_that_block():
    # a block on its side (75 x 15 mm face, 25 mm up) whose face a painted-out neighbour bit
    scale = K.focal_px / (0.4 - 0.025)
    depth = flat()
    corners = _face(depth, (300, 200), 0, 0.075 * scale, 0.015 * scale, top=0.4 - 0.025)
    depth[196:211, 275:310] = 0.4  # the bite, from its edge: a quarter of the face
    outline = corners.tolist()
    side = [(0.075, 0.015, 0.025)]
    (found,) = split_by_height(outline, depth, 0.4, [0.015, 0.025], 100, side, K.focal_px)
    assert found.center_px == pytest.approx((300, 200), abs=1.0)
    assert sorted(found.size_px) == pytest.approx(sorted((0.075 * scale, 0.015 * scale)), abs=2)
    # without the block sizes it is not a rectangle: not taken for one
    assert split_by_height(outline, depth, 0.4, [0.015, 0.025], 100) == []


def test_a_sliver_of_a_taller_neighbour_is_not_taken_for_the_top_face():
    depth = flat()
    corners = _face(depth, (300, 200), 0, 120, 40)  # the block, 15 mm up
    depth[178:181, 270:330] = 0.4 - 0.03  # a taller block's edge, inside the grown outline
    detection = Detection((300, 200), tuple(map(tuple, corners)), 0.0, 4800, (120, 40))
    face, face_depth = top_face(detection, depth)
    assert face_depth == pytest.approx(0.4 - 0.015)
    assert sorted(face.size_px) == pytest.approx([40, 120], abs=2)


def test_a_blob_no_set_of_block_faces_explains_is_not_split():
    scale = K.focal_px / (0.4 - 0.015)
    depth = flat()
    cv2.circle(depth, (300, 240), int(0.05 * scale), 0.4 - 0.015, -1)  # a disc
    blob = (depth < 0.39).astype(np.uint8)
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = contours[0].reshape(-1, 2)
    assert split_by_shape(outline, depth, 0.4, [(0.075, 0.025, 0.015)], K.focal_px) == []


def test_a_block_against_something_no_face_explains_is_picked_out_of_the_blob_alone():
    # a loose block lying against a thin strip of the same height (what the painting out of
    # a placed block left of it): no set of faces explains the blob, but one block is whole
    scale = K.focal_px / (0.4 - 0.015)
    length, width = 0.075 * scale, 0.025 * scale
    depth = flat()
    corners = _face(depth, (250, 220), 0, length, width)
    _face(depth, (250 + length / 2 + 0.03 * scale, 220 + width / 2 - 0.003 * scale), 0,
          0.06 * scale, 0.006 * scale)  # fmt: skip
    blob = (depth < 0.39).astype(np.uint8)
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    assert len(contours) == 1
    outline = contours[0].reshape(-1, 2)
    faces = [(0.075, 0.025, 0.015)]
    assert split_by_shape(outline, depth, 0.4, faces, K.focal_px) == []
    (found,) = split_by_shape(outline, depth, 0.4, faces, K.focal_px, whole=False)
    assert found.center_px == pytest.approx(tuple(corners.mean(axis=0)), abs=2.0)
    # and a disc holds no block whole
    depth = flat()
    cv2.circle(depth, (300, 240), int(0.03 * scale), 0.4 - 0.015, -1)
    contours, _ = cv2.findContours((depth < 0.39).astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)  # fmt: skip
    disc = contours[0].reshape(-1, 2)
    assert split_by_shape(disc, depth, 0.4, faces, K.focal_px, whole=False) == []


def test_noise_level_tells_a_clean_frame_from_a_noisy_one():
    rng = np.random.default_rng(0)
    clean = np.full((120, 160), 180, np.uint8)
    clean[40:80, 50:110] = 120
    noisy = np.clip(clean + rng.normal(0, 12, clean.shape), 0, 255).astype(np.uint8)
    assert noise_level(clean) < 1.0
    assert noise_level(noisy) == pytest.approx(12, rel=0.2)


def block_top(centre, yaw: float, tilt: float, spec: BlockSpec, step: float = 0.001):
    """Points every `step` m on the top face of a block centred at `centre`, its long axis at
    `yaw`, leaning by `tilt` (its long axis rising)."""
    length, width, height = spec.size
    along = np.array(
        [math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), math.sin(tilt)]
    )
    across = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    up = np.cross(along, across)
    top = np.asarray(centre) + up * height / 2
    a = np.arange(-length / 2, length / 2 + 1e-9, step)
    b = np.arange(-width / 2, width / 2 + 1e-9, step)
    return np.array([top + s * along + t * across for s in a for t in b])


@pytest.mark.parametrize("yaw", [0.3, 1.9, -2.5])
@pytest.mark.parametrize("tilt_deg", [12, 30, 45])
def test_a_leaning_blocks_centre_yaw_and_tilt_come_from_its_tilted_top(yaw, tilt_deg):
    tilt = math.radians(tilt_deg)
    centre = (-0.15, 0.12, 0.03)
    points = block_top(centre, yaw, tilt, JENGA)
    table = np.array([(x, y, 0.0) for x in np.arange(-0.2, -0.1, 0.002) for y in (0.05, 0.2)])
    rng = np.random.default_rng(1)
    noisy = points + rng.normal(0, 0.0003, points.shape)  # a depth sensor's sub-mm noise
    seen = leaning_block(np.vstack([noisy, table]), [JENGA], 0.008)
    assert seen is not None and seen.spec == JENGA
    assert seen.pose.position == pytest.approx(centre, abs=0.003)
    assert math.degrees(seen.tilt) == pytest.approx(tilt_deg, abs=2)
    # the long axis, either way along it
    off = abs(math.remainder(seen.pose.yaw - yaw, math.pi))
    assert math.degrees(off) < 3


def test_a_leaning_block_touching_a_flat_one_is_found_past_the_flat_face():
    flat_block = block_top((-0.2, 0.1, 0.0075), 0.0, 0.0, JENGA)
    leaning = block_top((-0.15, 0.1, 0.02), 1.0, math.radians(25), JENGA)
    seen = leaning_block(
        np.vstack([flat_block, flat_block + np.array([0.0, 0.03, 0.0]), leaning]), [JENGA], 0.008
    )
    assert seen is not None
    assert seen.pose.position == pytest.approx((-0.15, 0.1, 0.02), abs=0.003)


def test_no_leaning_block_where_the_face_is_flat_too_steep_or_of_no_block_size():
    assert leaning_block(block_top((-0.2, 0.1, 0.0075), 0.4, 0.0, JENGA), [JENGA], 0.008) is None
    steep = block_top((-0.2, 0.1, 0.03), 0.4, math.radians(70), JENGA)
    assert leaning_block(steep, [JENGA], 0.008) is None
    plank = block_top((-0.2, 0.1, 0.03), 0.4, math.radians(20), BlockSpec((0.15, 0.05, 0.015)))
    assert leaning_block(plank, [JENGA], 0.008) is None


def cut_frame(points: np.ndarray, up_to_x: float, step: float = 0.001):
    """The part of a height map (`box_points`) a frame ending at x = `up_to_x` shows, and the
    frame's outline on the table (x, y)."""
    keep = points[0, :, 0] < up_to_x
    shown = points[:, keep]
    low, high = shown[..., :2].reshape(-1, 2).min(axis=0), shown[..., :2].reshape(-1, 2).max(axis=0)
    low, high = low - step / 2, high + step / 2
    outline = np.array([[low[0], low[1]], [high[0], low[1]], [high[0], high[1]], [low[0], high[1]]])
    return shown, outline


@pytest.mark.parametrize(
    "dx, dy, turn_deg", [(0.0, 0.0, 0.0), (0.006, -0.004, 6.0), (-0.01, 0.003, -9.0)]
)
def test_a_block_the_frame_cuts_is_found_from_the_part_it_shows(dx, dy, turn_deg):
    target = Pose(0.0, 0.0, 0.0075, 0.0)
    placed = Pose(dx, dy, 0.0075, math.radians(turn_deg))
    points, outline = cut_frame(box_points([(placed, JENGA, 0.0)]), up_to_x=0.012)
    face, cut, _ = face_points(points, target, JENGA, 0.035)
    assert cut  # the frame's edge runs through the face
    assert find_top(points, target, JENGA, 0.035).footprint[0] < 0.07  # short of a block
    seen = fit_cut_top(face, outline, 0.001**2, target, JENGA)
    assert seen is not None and not seen.cut
    assert seen.pose.x == pytest.approx(dx, abs=0.0008)
    assert seen.pose.y == pytest.approx(dy, abs=0.0008)
    assert math.degrees(seen.pose.yaw) == pytest.approx(turn_deg, abs=0.8)
    assert seen.pose.z == pytest.approx(0.0075, abs=1e-3) and seen.tilt == pytest.approx(0.0)
    assert seen.footprint == pytest.approx((0.075, 0.025))


def test_a_cut_face_is_not_trusted_without_a_whole_end_or_where_no_rectangle_explains_it():
    target = Pose(0.0, 0.0, 0.0075, 0.0)
    # both ends out of the frame: where the block lies along its length is not shown
    points = box_points([(target, JENGA, 0.0)])
    middle = points[:, (points[0, :, 0] > -0.02) & (points[0, :, 0] < 0.02)]
    low, high = (
        middle[..., :2].reshape(-1, 2).min(axis=0),
        middle[..., :2].reshape(-1, 2).max(axis=0),
    )
    outline = np.array([[low[0], low[1]], [high[0], low[1]], [high[0], high[1]], [low[0], high[1]]])
    face, cut, _ = face_points(middle, target, JENGA, 0.035)
    assert cut and fit_cut_top(face, outline, 0.001**2, target, JENGA) is None
    # a block pushed further than the glance looks (20 mm): for a full view to find
    pushed = Pose(-0.02, 0.0, 0.0075, 0.0)
    points, outline = cut_frame(box_points([(pushed, JENGA, 0.0)]), up_to_x=0.0)
    face, _, _ = face_points(points, target, JENGA, 0.035)
    assert fit_cut_top(face, outline, 0.001**2, target, JENGA) is None
    # a square block where a Jenga block should be: no Jenga rectangle explains its face
    square = BlockSpec((0.05, 0.05, 0.015))
    points, outline = cut_frame(box_points([(Pose(0.0, 0.0, 0.0075, 0.0), square, 0.0)]), 0.012)
    face, _, _ = face_points(points, Pose(0.0, 0.0, 0.0075, 0.0), JENGA, 0.035)
    assert fit_cut_top(face, outline, 0.001**2, target, JENGA) is None


def test_the_frames_outline_on_a_plane_is_where_its_corner_pixels_look():
    mount = WristMount()
    eye, rotation = camera_pose(view_pose((-0.2, 0.1), 0.4, 0.5, mount), mount)
    outline = frame_outline(K, eye, rotation, 0.015)
    points = back_project(flat(0.4 - 0.015), K, eye, rotation)
    # the corner pixels' centres lie half a pixel inside the outline's corners
    half_pixel = (0.4 - 0.015) / K.focal_px / 2 * math.sqrt(2)
    for corner, pixel in zip(
        outline, (points[0, 0], points[0, -1], points[-1, -1], points[-1, 0]), strict=False
    ):
        assert math.dist(corner, pixel[:2]) == pytest.approx(half_pixel, rel=0.01)


def test_a_block_on_its_side_is_seen_lying_on_the_table_or_on_the_build():
    assert lying_spec((0.075, 0.015, 0.025), [JENGA], 0.008) == JENGA  # on the table
    assert lying_spec((0.075, 0.015, 0.055), [JENGA], 0.008) == JENGA  # on two courses
    assert lying_spec((0.075, 0.015, 0.012), [JENGA], 0.008) is None  # lower than its width


def test_a_face_that_fits_both_readings_is_read_as_the_block_on_the_table():
    # seen a little obliquely, a block on its side shows a 75 x 18 mm face 25 mm up: also a
    # flat block's face lifted 10 mm (wall, drop, seed 30107: picked as flat, built on a side)
    assert read_face((0.075, 0.018, 0.025), [JENGA], 0.008) == (JENGA, True)
    assert read_face((0.075, 0.025, 0.015), [JENGA], 0.008) == (JENGA, False)
    # a flat block on another stays flat; one on its side on a course stays on its side
    assert read_face((0.075, 0.025, 0.03), [JENGA], 0.008) == (JENGA, False)
    assert read_face((0.075, 0.018, 0.028), [JENGA], 0.008) == (JENGA, False)
    assert read_face((0.075, 0.015, 0.04), [JENGA], 0.008) == (JENGA, True)
    assert read_face((0.05, 0.05, 0.02), [CUBE], 0.008) == (None, False)


def test_slivers_beside_painted_out_blocks_go_with_them_and_loose_blocks_stay():
    from assemblyrl.perception import _painted_out

    placed = Pose(0.0, 0.0, 0.0075, 0.0)
    sliver = (Pose(0.0, 0.0145, 0.004, 0.0), BlockSpec((0.075, 0.003, 0.008)), 0.0)
    loose = Pose(0.0, -0.08, 0.0075, 0.0)
    points = box_points([(placed, JENGA, 0.0), sliver, (loose, JENGA, 0.0)])
    rgb = np.where(points[..., 2:] > 0.001, [200, 150, 90], [235, 235, 235]).astype(np.uint8)
    out = _painted_out(rgb, points, [(placed, JENGA)])
    table = np.array([235, 235, 235])
    on = lambda pose, spec: covered(points, [(pose, spec)], margin=0.0)  # noqa: E731
    assert (out[on(placed, JENGA)] == table).all()
    assert (out[on(sliver[0], sliver[1])] == table).all()  # 3 mm beside it: gone too
    assert (out[on(loose, JENGA)] == [200, 150, 90]).all()  # a loose block stays whole


def glance_points(placed: Pose, spec: BlockSpec, tool: Pose, mount: WristMount):
    """What the wrist camera shows from `tool` (a ray cast per pixel onto a block's top face
    or the table; its sides are left out), its eye and rotation."""
    eye, rotation = camera_pose(tool, mount)
    f = K.focal_px
    u = (np.arange(K.width) + 0.5 - K.width / 2) / f
    v = (np.arange(K.height) + 0.5 - K.height / 2) / f
    grid = np.stack([*np.meshgrid(u, v), np.ones((K.height, K.width))], -1)
    rays = np.einsum("ij,hwj->hwi", rotation, grid)
    top = placed.z + spec.size[2] / 2
    on_top = eye + rays * ((top - eye[2]) / rays[..., 2])[..., None]
    on_table = eye + rays * ((0.0 - eye[2]) / rays[..., 2])[..., None]
    c, s_ = math.cos(placed.yaw), math.sin(placed.yaw)
    dx, dy = on_top[..., 0] - placed.x, on_top[..., 1] - placed.y
    inside = (np.abs(c * dx + s_ * dy) <= spec.size[0] / 2) & (
        np.abs(-s_ * dx + c * dy) <= spec.size[1] / 2
    )
    return np.where(inside[..., None], on_top, on_table), eye, rotation


def test_a_glance_from_the_retreat_measures_the_block_it_half_shows():
    # the camera 7 cm beside the tool, the tool 13.5 mm over the block's top, as a retreat
    # leaves it: the frame shows half the block; positions and turns up to and past the
    # tolerances are measured to within a millimetre and a degree
    mount = WristMount(offset=(0.07, 0.0, -0.09))
    target = Pose(-0.2, 0.15, 0.0075, 0.0)
    tool = Pose(target.x, target.y, 0.015 + 0.0135, 0.0)
    rng = np.random.default_rng(4)
    for _ in range(8):
        dx, dy = rng.uniform(-0.012, 0.012, 2)
        turn = math.radians(rng.choice([-1, 1]) * rng.uniform(6.0, 12.0))
        placed = Pose(target.x + dx, target.y + dy, target.z, turn)
        points, eye, rotation = glance_points(placed, JENGA, tool, mount)
        face, cut, _ = face_points(points, target, JENGA, 0.035)
        assert cut
        outline = frame_outline(K, eye, rotation, 0.015)
        seen = fit_cut_top(face, outline, ((eye[2] - 0.015) / K.focal_px) ** 2, target, JENGA)
        assert seen is not None
        assert math.dist(seen.pose.position[:2], placed.position[:2]) < 0.001
        assert abs(math.degrees(math.remainder(seen.pose.yaw - turn, math.pi))) < 1.0
