"""Overlays and calibration plots."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from synth import TABLE_BGR, draw_block

from assemblyrl.errors import CalibrationError
from assemblyrl.vision.calibrate import LinearPixelModel
from assemblyrl.vision.detect import DetectionResult, DetectParams, detect
from assemblyrl.vision.draw import DETECTION_BGR, REJECTION_BGR, draw_detections, plot_calibration


@pytest.fixture
def scene():
    image = np.empty((240, 640, 3), dtype=np.uint8)
    image[:] = TABLE_BGR
    draw_block(image, (100, 120), 0.4, (75, 25), (40, 70, 100))
    cv2.circle(image, (440, 120), 25, (40, 70, 100), -1)  # not rectangular
    return image


def _count(image, colour):
    """Pixels within a few grey levels of a colour (anti-aliased lines blend at the edges)."""
    diff = np.abs(image.astype(int) - np.array(colour)).max(axis=2)
    return int((diff <= 30).sum())


def test_overlay_marks_detections_red_and_rejections_orange(scene):
    result = detect(scene, DetectParams(method="fast"))
    assert len(result.detections) == 1 and len(result.rejected) == 1
    before = scene.copy()
    out = draw_detections(scene, result)
    np.testing.assert_array_equal(scene, before)  # input untouched
    assert out.shape == scene.shape and out.dtype == np.uint8
    assert _count(out, DETECTION_BGR) > 100
    assert _count(out[:, 300:], REJECTION_BGR) > 100  # outline and reason text on the disc
    assert _count(out[:, :200], REJECTION_BGR) == 0
    assert _count(out[:, 300:], DETECTION_BGR) == 0


def test_overlay_of_an_empty_result_is_the_image(scene):
    out = draw_detections(scene, DetectionResult((), ()))
    np.testing.assert_array_equal(out, scene)


def test_overlay_accepts_grayscale(scene):
    gray = cv2.cvtColor(scene, cv2.COLOR_BGR2GRAY)
    out = draw_detections(gray, detect(gray, DetectParams(method="fast")))
    assert out.shape == (*gray.shape, 3)
    assert _count(out, DETECTION_BGR) > 100


def test_plot_calibration_writes_two_pngs(tmp_path):
    rng = np.random.default_rng(0)
    px = rng.uniform(0, 640, (30, 2))
    disp = px * 0.0005 - 0.1 + rng.normal(0, 0.002, (30, 2))
    model = LinearPixelModel.fit(px, disp)
    paths = plot_calibration(px, disp, model, tmp_path / "plots")
    assert [p.name for p in paths] == ["calibration_x.png", "calibration_y.png"]
    for path in paths:
        image = cv2.imread(str(path))
        assert image is not None and image.shape[0] > 100
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "calibration_x.png",
        "calibration_y.png",
    ]


def test_plot_calibration_rejects_bad_input(tmp_path):
    model = LinearPixelModel(((0.001, 0.0, 0.0), (0.0, 0.001, 0.0)))
    with pytest.raises(CalibrationError):
        plot_calibration(np.zeros((3, 3)), np.zeros((3, 2)), model, tmp_path)
