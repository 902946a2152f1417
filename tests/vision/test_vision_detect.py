"""Detector tests on synthetic images with exactly known rectangles."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from synth import (
    PALETTE_BGR,
    TABLE_BGR,
    axis_error,
    block_corners,
    draw_block,
    make_scene,
    match,
)

from assemblyrl.errors import ConfigError, ImageError
from assemblyrl.vision.corners import order_corners, wrap_half_turn
from assemblyrl.vision.detect import DetectParams, detect

FAST_MAR = DetectParams(method="fast", corner_rule="min_area_rect")
FAST_PAPER = DetectParams(method="fast", corner_rule="paper")
PAPER = DetectParams()
BLOCK = (75.0, 25.0)
DARK = (40, 70, 100)


def table(width: int = 640, height: int = 480) -> np.ndarray:
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[:] = TABLE_BGR
    return image


def one_block(yaw: float, center=(320.3, 240.6), size=BLOCK, colour=DARK):
    image = table()
    truth = draw_block(image, center, yaw, size, colour)
    return image, truth


def only(result):
    assert len(result.detections) == 1, result
    return result.detections[0]


@pytest.mark.parametrize("yaw_deg", [-80.0, -45.0, -20.0, 0.0, 10.0, 33.0, 60.0, 90.0])
def test_min_area_rect_recovers_centre_yaw_corners_and_size(yaw_deg):
    image, truth = one_block(math.radians(yaw_deg))
    det = only(detect(image, FAST_MAR))
    assert math.dist(det.center_px, truth.center) < 0.5
    assert math.degrees(axis_error(det.yaw, truth.yaw)) < 1.0
    assert -math.pi / 2 < det.yaw <= math.pi / 2
    np.testing.assert_allclose(det.corners_px, truth.corners, atol=1.5)
    np.testing.assert_allclose(det.size_px, BLOCK, atol=1.5)
    assert det.area_px == pytest.approx(BLOCK[0] * BLOCK[1], rel=0.08)


def test_paper_rule_on_axis_aligned_block_gives_contour_corner_pixels():
    image = table()
    cv2.rectangle(image, (100, 100), (174, 124), DARK, -1)  # inclusive: 75 x 25 pixels
    # Unfiltered, so that no corner pixel is blurred below the threshold.
    det = only(detect(image, DetectParams(method="fast", corner_rule="paper", gaussian_sigma=0)))
    assert det.corners_px == ((100.0, 100.0), (174.0, 100.0), (174.0, 124.0), (100.0, 124.0))
    assert det.center_px == (137.0, 112.0)
    assert det.yaw == 0.0
    assert det.size_px == (74.0, 24.0)


@pytest.mark.parametrize("params", [PAPER, FAST_PAPER], ids=["paper", "fast"])
def test_paper_rule_on_rotated_block_orders_corners_and_is_within_a_few_degrees(params):
    image, truth = one_block(math.radians(30.0))
    det = only(detect(image, params))
    np.testing.assert_allclose(det.corners_px, truth.corners, atol=3.0)
    assert math.dist(det.center_px, truth.center) < 1.0
    assert math.degrees(axis_error(det.yaw, truth.yaw)) < 5.0


def test_vertical_block_has_yaw_plus_half_pi_not_minus():
    image = table()
    cv2.rectangle(image, (300, 200), (324, 274), DARK, -1)
    unfiltered_paper = DetectParams(method="fast", corner_rule="paper", gaussian_sigma=0)
    for params in (FAST_MAR, unfiltered_paper):
        det = only(detect(image, params))
        assert det.yaw == pytest.approx(math.pi / 2, abs=1e-12)
        assert det.corners_px[0] == pytest.approx((300.0, 200.0), abs=0.51)


@pytest.mark.parametrize("yaw_deg", [89.0, -89.0, 91.0])
def test_near_vertical_yaw_stays_in_range_and_close_modulo_pi(yaw_deg):
    image, truth = one_block(math.radians(yaw_deg))
    det = only(detect(image, FAST_MAR))
    assert -math.pi / 2 < det.yaw <= math.pi / 2
    assert abs(det.yaw) > math.radians(85.0)
    assert math.degrees(axis_error(det.yaw, truth.yaw)) < 1.0


@pytest.mark.parametrize("yaw_deg", [-2.0, 2.0])
def test_near_zero_yaw_keeps_its_sign(yaw_deg):
    image, _ = one_block(math.radians(yaw_deg))
    det = only(detect(image, FAST_MAR))
    assert math.copysign(1.0, det.yaw) == math.copysign(1.0, yaw_deg)
    assert abs(math.degrees(det.yaw) - yaw_deg) < 1.0


def test_positive_yaw_means_right_end_lower_in_the_image():
    image, _ = one_block(math.radians(30.0))
    det = only(detect(image, FAST_MAR))
    assert math.degrees(det.yaw) == pytest.approx(30.0, abs=1.0)
    tl, tr, br, bl = det.corners_px
    assert tr[1] > tl[1] and br[1] > bl[1]


def _scores(params, scenes):
    n_truth = n_det = n_match = 0
    centre, angle = [], []
    for image, truth in scenes:
        result = detect(image, params)
        pairs = match(result.detections, truth)
        n_truth, n_det, n_match = (
            n_truth + len(truth),
            n_det + len(result.detections),
            (n_match + len(pairs)),
        )
        centre += [math.dist(d.center_px, t.center) for d, t in pairs]
        angle += [math.degrees(axis_error(d.yaw, t.yaw)) for d, t in pairs]
    return n_match / n_truth, n_match / max(n_det, 1), centre, angle


@pytest.mark.parametrize("method", ["paper", "fast"])
def test_noise_sigma_8_gives_full_recall_and_precision(method):
    rng = np.random.default_rng(8)
    scenes = [make_scene(rng, 6, noise_sigma=8.0) for _ in range(3)]
    recall, precision, centre, angle = _scores(DetectParams(method=method), scenes)
    assert recall == 1.0 and precision == 1.0
    if method == "fast":  # min_area_rect corners
        assert max(centre) < 1.0
        assert np.median(angle) < 0.5 and max(angle) < 1.5
    else:  # the paper's corners: polygon vertices
        assert max(centre) < 1.5
        assert np.median(angle) < 2.5 and max(angle) < 6.0


def test_min_area_rect_is_more_accurate_than_paper_rule_in_yaw():
    rng = np.random.default_rng(2)
    scenes = [make_scene(rng, 8, noise_sigma=4.0) for _ in range(3)]
    *_, paper_angle = _scores(FAST_PAPER, scenes)
    *_, mar_angle = _scores(FAST_MAR, scenes)
    assert np.median(mar_angle) < np.median(paper_angle)
    assert max(mar_angle) < max(paper_angle)


def test_lighting_gradient_with_noise_is_handled_by_the_poly_background():
    rng = np.random.default_rng(4)
    scenes = [make_scene(rng, 6, noise_sigma=8.0, lighting_gradient=0.4) for _ in range(3)]
    recall, precision, _, _ = _scores(DetectParams(method="fast"), scenes)
    assert recall == 1.0 and precision == 1.0


@pytest.mark.parametrize("colour", PALETTE_BGR, ids=[str(c) for c in PALETTE_BGR])
def test_each_palette_colour_is_detected(colour):
    rng = np.random.default_rng(1)
    image, truth = make_scene(rng, 4, colours=[colour], noise_sigma=4.0)
    recall, precision, _, _ = _scores(DetectParams(method="fast"), [(image, truth)])
    assert recall == 1.0 and precision == 1.0


def test_darker_and_brighter_blocks_in_one_image():
    image = table()
    dark = draw_block(image, (200, 240), 0.3, BLOCK, (30, 30, 30))
    bright = draw_block(image, (440, 240), -0.7, BLOCK, (250, 250, 250))
    result = detect(image, FAST_MAR)
    assert len(result.detections) == 2
    for truth in (dark, bright):
        assert min(math.dist(d.center_px, truth.center) for d in result.detections) < 0.5


@pytest.mark.parametrize("threshold", ["noise", "otsu"])
@pytest.mark.parametrize("noise", [0.0, 8.0])
@pytest.mark.parametrize("method", ["paper", "fast"])
def test_empty_table_gives_no_detections_and_no_rejections(method, noise, threshold):
    image, truth = make_scene(np.random.default_rng(0), 0, noise_sigma=noise, lighting_gradient=0.3)
    assert truth == ()
    result = detect(image, DetectParams(method=method, threshold=threshold))
    assert result.detections == () and result.rejected == ()
    assert result.threshold >= 20.0


def test_faint_and_strong_blocks_in_one_image_are_both_found():
    rng = np.random.default_rng(3)
    colours = [(115, 115, 115), (10, 10, 10)]  # 35 and 140 grey levels from the table
    for _ in range(3):
        image, truth = make_scene(rng, 6, noise_sigma=8.0, colours=colours)
        recall, precision, _, _ = _scores(DetectParams(method="fast"), [(image, truth)])
        assert recall == 1.0 and precision == 1.0


def test_grayscale_rgb_and_bgra_inputs_give_the_same_detections():
    image, _ = make_scene(np.random.default_rng(5), 5, noise_sigma=4.0)
    expected = detect(image, FAST_MAR).detections
    assert len(expected) == 5
    rgb = np.ascontiguousarray(image[..., ::-1])
    bgra = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    assert detect(rgb, FAST_MAR, channels="rgb").detections == expected
    assert detect(bgra, FAST_MAR).detections == expected
    assert detect(gray, FAST_MAR).detections == expected
    assert detect(gray[..., None], FAST_MAR).detections == expected


def test_rgb_flag_matters_for_coloured_blocks():
    image = table()
    draw_block(image, (320, 240), 0.0, BLOCK, (255, 120, 0))  # azure: grey 100
    rgb = np.ascontiguousarray(image[..., ::-1])
    assert len(detect(rgb, FAST_MAR, channels="rgb").detections) == 1
    # Read as BGR, the same array is an orange block of grey 147: too close to the table.
    assert detect(rgb, FAST_MAR).detections == ()


def _reasons(result):
    return [r.reason for r in result.rejected]


def test_small_contour_is_rejected_with_its_area():
    image = table()
    cv2.rectangle(image, (50, 50), (57, 57), DARK, -1)  # 8 x 8 pixels: contour area 49
    result = detect(image, FAST_MAR)
    assert result.detections == ()
    assert _reasons(result) == ["too small (area 49 px < 100)"]
    assert result.rejected[0].center_px == pytest.approx((53.5, 53.5))


def test_specks_are_counted_not_listed():
    image = table()
    for x in (100, 200, 300):
        cv2.rectangle(image, (x, 100), (x + 2, 102), DARK, -1)  # 3 x 3: contour area 4
    result = detect(image, DetectParams(method="fast", morph_kernel=0))
    assert result.rejected == () and result.specks == 3


@pytest.mark.parametrize(
    "draw",
    [
        lambda im: cv2.circle(im, (320, 240), 30, DARK, -1),
        lambda im: cv2.fillPoly(im, [np.array([[300, 200], [380, 260], [290, 280]])], DARK),
        lambda im: cv2.fillPoly(
            im,
            [np.array([[200, 200], [280, 200], [280, 280], [250, 280], [250, 230], [200, 230]])],
            DARK,
        ),
    ],
    ids=["disc", "triangle", "L"],
)
def test_non_rectangles_are_rejected_with_vertices_and_fill_ratio(draw):
    image = table()
    draw(image)
    result = detect(image, FAST_MAR)
    assert result.detections == ()
    (reason,) = _reasons(result)
    assert reason.startswith("not rectangular (") and "vertices / fill ratio" in reason


def test_block_crossing_the_border_is_rejected():
    image = table()
    draw_block(image, (10, 240), 0.2, BLOCK, DARK)
    draw_block(image, (320, 240), 0.2, BLOCK, DARK)
    result = detect(image, FAST_MAR)
    assert len(result.detections) == 1
    assert _reasons(result) == ["touches the image border"]


def test_touching_blocks_are_rejected_as_merged_given_an_expected_area():
    image = table()
    draw_block(image, (320, 240), 0.0, BLOCK, DARK)
    draw_block(image, (320, 265), 0.0, BLOCK, DARK)  # side by side: one 75 x 50 rectangle
    draw_block(image, (150, 150), 0.5, BLOCK, DARK)
    params = DetectParams(method="fast", expected_area_px=(1200.0, 2600.0))
    result = detect(image, params)
    assert len(result.detections) == 1
    (reason,) = _reasons(result)
    assert reason.startswith("merged blocks (area ") and reason.endswith("> expected max 2600)")
    # Without the expected area, the merged pair is one (wrong) 75 x 50 block: documented.
    assert len(detect(image, FAST_MAR).detections) == 2


def test_expected_min_area_rejects_as_too_small():
    image, _ = one_block(0.4, size=(30.0, 12.0))
    result = detect(image, DetectParams(method="fast", expected_area_px=(1200.0, 2600.0)))
    assert result.detections == ()
    assert _reasons(result)[0].startswith("too small (area ")
    assert _reasons(result)[0].endswith("< 1200)")


def test_detections_are_sorted_by_y_then_x():
    image, _ = make_scene(np.random.default_rng(6), 7)
    centres = [d.center_px for d in detect(image, FAST_MAR).detections]
    assert centres == sorted(centres, key=lambda c: (c[1], c[0]))


def test_order_corners_is_the_paper_rule_for_any_input_order():
    corners = block_corners((50.0, 40.0), math.radians(20.0), (40.0, 10.0))
    rng = np.random.default_rng(0)
    for _ in range(5):
        np.testing.assert_allclose(order_corners(rng.permutation(corners)), corners)


def test_order_corners_of_a_diamond_is_still_a_cycle():
    diamond = np.array([[0.0, 10.0], [10.0, 0.0], [20.0, 10.0], [10.0, 20.0]])
    tl, tr, br, bl = order_corners(diamond[::-1])
    # Consecutive corners share an edge of the diamond: all four sides have equal length.
    sides = [math.dist(a, b) for a, b in ((tl, tr), (tr, br), (br, bl), (bl, tl))]
    np.testing.assert_allclose(sides, sides[0])


def test_wrap_half_turn_range():
    assert wrap_half_turn(-math.pi / 2) == math.pi / 2
    assert wrap_half_turn(math.pi) == pytest.approx(0.0, abs=1e-15)
    assert wrap_half_turn(3 * math.pi / 4) == pytest.approx(-math.pi / 4)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"method": "slow"},
        {"corner_rule": "hough"},
        {"nlm_search_window": 20},
        {"min_fill_ratio": 0.0},
        {"expected_area_px": (3000.0, 1000.0)},
        {"background": "flat"},
    ],
)
def test_invalid_params_raise_config_error(kwargs):
    with pytest.raises(ConfigError, match="DetectParams"):
        DetectParams(**kwargs)


def test_corner_rule_defaults_follow_the_method():
    assert DetectParams().rule == "paper"
    assert DetectParams(method="fast").rule == "min_area_rect"
    assert DetectParams(method="paper", corner_rule="min_area_rect").rule == "min_area_rect"


@pytest.mark.parametrize(
    "array",
    [
        np.zeros((480, 640), dtype=np.float32),
        np.zeros(10, dtype=np.uint8),
        np.zeros((48, 64, 2), dtype=np.uint8),
        np.zeros((2, 2), dtype=np.uint8),
    ],
    ids=["float", "1d", "2-channel", "tiny"],
)
def test_unusable_arrays_raise_image_error(array):
    with pytest.raises(ImageError):
        detect(array)


def test_uint16_image_is_scaled():
    image, _ = one_block(0.3)
    wide = image.astype(np.uint16) * 257
    assert detect(wide, FAST_MAR).detections == detect(image, FAST_MAR).detections


@pytest.mark.parametrize("offset", [(0.3, 0.6), (0.5, 0.5), (0.25, 0.75), (0.0, 0.0)])
def test_centre_is_sub_pixel_for_anti_aliased_edges(offset):
    # An axis-aligned outline is quantised to whole pixels; the coverage-weighted centroid
    # is not.
    image, truth = one_block(0.0, center=(320 + offset[0], 240 + offset[1]))
    det = only(detect(image, FAST_MAR))
    assert math.dist(det.center_px, truth.center) < 0.2
    assert np.mean(det.corners_px, axis=0) == pytest.approx(det.center_px)


def test_without_edge_refinement_the_binary_outline_is_used():
    image, truth = one_block(0.4)
    det = only(detect(image, DetectParams(method="fast", refine_edges=False)))
    assert math.dist(det.center_px, truth.center) < 0.7
    assert math.degrees(axis_error(det.yaw, truth.yaw)) < 1.0
