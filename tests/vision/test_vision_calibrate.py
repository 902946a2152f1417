"""Grasp-point regression: exact synthetic maps, JSON round trips, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from assemblyrl.errors import CalibrationError
from assemblyrl.vision.calibrate import (
    HomographyModel,
    LinearPixelModel,
    fit_and_evaluate,
    load_model,
    model_from_json,
    r2_per_axis,
    save_model,
    world_yaw,
)

# A top-down camera: 0.5 mm per pixel, image y opposite to robot y, small rotation.
A_TRUE = np.array([[0.0005, 0.00002], [0.00001, -0.0005]])
B_TRUE = np.array([-0.16, 0.12])
# A tilted camera: a proper projective map from pixels to metres.
H_TRUE = np.array([[0.0005, 0.00003, -0.16], [0.00002, -0.00048, 0.12], [0.0002, 0.0001, 1.0]])


def pixels(n: int = 50, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform([20, 20], [620, 460], size=(n, 2))


def linear_map(px: np.ndarray) -> np.ndarray:
    return px @ A_TRUE.T + B_TRUE


def projective_map(px: np.ndarray) -> np.ndarray:
    m = np.column_stack([px, np.ones(len(px))]) @ H_TRUE.T
    return m[:, :2] / m[:, 2:]


def test_linear_fit_on_exact_data_is_exact():
    px = pixels()
    model = LinearPixelModel.fit(px, linear_map(px))
    np.testing.assert_allclose(np.asarray(model.coefficients)[:, :2], A_TRUE, atol=1e-12)
    np.testing.assert_allclose(np.asarray(model.coefficients)[:, 2], B_TRUE, atol=1e-10)
    r2_x, r2_y = r2_per_axis(model, px, linear_map(px))
    assert abs(r2_x - 1.0) < 1e-9 and abs(r2_y - 1.0) < 1e-9
    new = pixels(10, seed=1)
    np.testing.assert_allclose(model.predict(new), linear_map(new), atol=1e-12)


def test_predict_accepts_a_single_point():
    px = pixels()
    model = LinearPixelModel.fit(px, linear_map(px))
    single = model.predict(np.array([100.0, 200.0]))
    assert single.shape == (2,)
    np.testing.assert_allclose(single, linear_map(np.array([[100.0, 200.0]]))[0], atol=1e-12)


def test_homography_fit_on_projective_data_is_exact_and_beats_linear():
    px = pixels()
    disp = projective_map(px)
    homography = HomographyModel.fit(px, disp)
    new = pixels(20, seed=2)
    np.testing.assert_allclose(homography.predict(new), projective_map(new), atol=1e-8)
    assert min(r2_per_axis(homography, px, disp)) > 1 - 1e-9
    linear = LinearPixelModel.fit(px, disp)
    linear_err = np.abs(linear.predict(new) - projective_map(new)).max()
    assert linear_err > 1e-3  # a millimetre: the linear model cannot follow the tilt


def test_homography_reproduces_an_affine_map_too():
    px = pixels()
    model = HomographyModel.fit(px, linear_map(px))
    np.testing.assert_allclose(model.predict(px), linear_map(px), atol=1e-8)


def test_r2_on_noisy_data_is_below_one_and_nan_on_a_constant_axis():
    px = pixels()
    rng = np.random.default_rng(3)
    disp = linear_map(px) + rng.normal(0, 0.005, size=(len(px), 2))
    r2_x, r2_y = r2_per_axis(LinearPixelModel.fit(px, disp), px, disp)
    assert 0.5 < r2_x < 1.0 and 0.5 < r2_y < 1.0
    flat = linear_map(px)
    flat[:, 1] = 0.1
    r2_x, r2_y = r2_per_axis(LinearPixelModel.fit(px, flat), px, flat)
    assert r2_x == pytest.approx(1.0) and math.isnan(r2_y)


@pytest.mark.parametrize(
    ("cls", "n"), [(LinearPixelModel, 2), (HomographyModel, 3)], ids=["linear", "homography"]
)
def test_too_few_samples(cls, n):
    px = pixels(n)
    with pytest.raises(CalibrationError, match=f"at least {cls.min_samples} samples"):
        cls.fit(px, linear_map(px))


def test_collinear_pixels_are_rejected():
    px = np.column_stack([np.linspace(0, 100, 10), np.linspace(0, 50, 10)])
    with pytest.raises(CalibrationError, match="one line"):
        LinearPixelModel.fit(px, linear_map(px))


@pytest.mark.parametrize(
    "bad",
    [np.zeros((5, 3)), np.full((5, 2), np.nan), [["a", "b"]] * 5],
    ids=["shape", "nan", "strings"],
)
def test_bad_arrays(bad):
    with pytest.raises(CalibrationError):
        LinearPixelModel.fit(bad, np.zeros((5, 2)))


def test_mismatched_rows():
    with pytest.raises(CalibrationError, match="pair up"):
        LinearPixelModel.fit(pixels(5), np.zeros((4, 2)))


@pytest.mark.parametrize("data_map", [linear_map, projective_map], ids=["linear", "projective"])
@pytest.mark.parametrize("cls", [LinearPixelModel, HomographyModel], ids=["lin", "hom"])
def test_json_round_trip_in_memory_and_on_disk(tmp_path, cls, data_map):
    px = pixels()
    model = cls.fit(px, data_map(px))
    data = json.loads(json.dumps(model.to_json()))
    assert data["kind"] == cls.kind
    assert model_from_json(data) == model
    path = save_model(model, tmp_path / "sub" / "model.json")
    assert load_model(path) == model
    assert json.loads(path.read_text())["kind"] == cls.kind
    assert [p.name for p in path.parent.iterdir()] == ["model.json"]  # no temp files left


def test_load_model_errors_name_the_file(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(CalibrationError, match="not found") as info:
        load_model(missing)
    assert str(missing) in str(info.value)
    cases = {
        "garbage.json": "{not json",
        "list.json": "[1, 2]",
        "unknown.json": '{"kind": "neural"}',
        "nofield.json": '{"kind": "linear"}',
        "badshape.json": '{"kind": "homography", "matrix": [[1, 2], [3, 4]]}',
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(CalibrationError) as info:
            load_model(path)
        assert str(path) in str(info.value), name


def test_world_yaw_through_a_mirrored_linear_model():
    px = pixels()
    model = LinearPixelModel.fit(px, px @ np.diag([0.001, -0.001]).T)
    assert world_yaw(model, (320, 240), math.radians(30)) == pytest.approx(math.radians(-30))
    assert world_yaw(model, (320, 240), math.pi / 2) == pytest.approx(math.pi / 2)
    # A 90-degree camera rotation: image x is robot y, image y is robot -x.
    rot = LinearPixelModel.fit(px, px @ np.array([[0.0, -0.001], [0.001, 0.0]]).T)
    assert world_yaw(rot, (320, 240), 0.0) == pytest.approx(math.pi / 2)
    assert world_yaw(rot, (320, 240), math.radians(10)) == pytest.approx(math.radians(-80))


def test_world_yaw_of_a_homography_uses_its_local_jacobian():
    px = pixels()
    model = HomographyModel.fit(px, projective_map(px))
    c = np.array([400.0, 300.0])
    yaw = math.radians(25)
    d = np.array([math.cos(yaw), math.sin(yaw)]) * 1e-3
    v = projective_map(np.array([c + d]))[0] - projective_map(np.array([c - d]))[0]
    expected = math.atan2(v[1], v[0])
    expected = (expected + math.pi / 2) % math.pi - math.pi / 2
    assert world_yaw(model, tuple(c), yaw) == pytest.approx(expected, abs=1e-6)


def test_fit_and_evaluate_is_seeded_and_reports_each_model():
    px = pixels()
    disp = projective_map(px)
    models, report = fit_and_evaluate(px, disp, holdout_fraction=0.2, rng=7)
    _, again = fit_and_evaluate(px, disp, holdout_fraction=0.2, rng=7)
    _, other = fit_and_evaluate(px, disp, holdout_fraction=0.2, rng=8)
    assert report == again and report != other
    assert (report.samples, report.holdout_samples) == (50, 10)
    assert set(models) == {"linear", "homography"}
    hom = report.score("homography")
    lin = report.score("linear")
    assert hom.holdout_max_error_mm < 1e-3
    assert lin.holdout_mean_error_mm > hom.holdout_mean_error_mm
    assert lin.r2_x < 1.0 and hom.r2_x > 1 - 1e-9
    assert "linear" in report.summary() and "homography" in report.summary()


def test_fit_and_evaluate_without_holdout_and_with_a_generator():
    px = pixels(10)
    models, report = fit_and_evaluate(px, linear_map(px), 0.0, np.random.default_rng(0))
    assert report.holdout_samples == 0
    assert math.isnan(report.score("linear").holdout_mean_error_mm)
    np.testing.assert_allclose(models["linear"].predict(px), linear_map(px), atol=1e-12)


def test_fit_and_evaluate_errors():
    px = pixels(5)
    with pytest.raises(CalibrationError, match="homography model needs at least 4 training"):
        fit_and_evaluate(px, linear_map(px), holdout_fraction=0.4)
    with pytest.raises(CalibrationError, match="holdout_fraction"):
        fit_and_evaluate(px, linear_map(px), holdout_fraction=1.0)
    with pytest.raises(CalibrationError, match="unknown model kinds"):
        fit_and_evaluate(px, linear_map(px), kinds=("spline",))
    models, _ = fit_and_evaluate(px, linear_map(px), holdout_fraction=0.4, kinds=("linear",))
    assert set(models) == {"linear"}
