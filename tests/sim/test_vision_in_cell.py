"""Vision on rendered scenes, calibration in the simulator, and episodes built from images."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from assemblyrl.episode import run_episode
from assemblyrl.experiments.calibration import CalibrationSetup, cached_model, calibrate
from assemblyrl.experiments.scenes import render_scenes, write_scenes
from assemblyrl.perception import VisionConfig
from assemblyrl.pipeline import RunConfig
from assemblyrl.structures import resolve_structure
from assemblyrl.vision import DetectParams, detect

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def scenes():
    return list(render_scenes(6, seed=1))


def _errors(scene, result):
    """Match detections to truth by nearest centre; centre (px) and axis (deg) errors."""
    centres = np.array([d.center_px for d in result.detections])
    out = []
    for truth, yaw in zip(scene.centers_px, scene.yaws_px, strict=True):
        k = int(np.argmin(np.linalg.norm(centres - truth, axis=1)))
        angle = math.degrees(abs(math.remainder(result.detections[k].yaw - yaw, math.pi)))
        out.append((float(np.linalg.norm(centres[k] - truth)), angle))
    return out


@pytest.mark.parametrize("method", ["paper", "fast"])
def test_rendered_scenes_with_noise_colours_and_light(scenes, method):
    errors = []
    for scene in scenes:
        result = detect(scene.rgb, DetectParams(method=method), channels="rgb")
        assert len(result.detections) == len(scene.centers_px)  # recall and precision 1.0
        matched = _errors(scene, result)
        assert all(centre < 6.0 for centre, _ in matched)  # each detection is a real block
        errors += matched
    assert any(s.noise_sigma > 4 for s in scenes)
    assert np.median([c for c, _ in errors]) <= 3.0
    assert np.median([a for _, a in errors]) <= 3.0


def test_scene_files_round_trip(scenes, tmp_path):
    from assemblyrl.vision import load_image

    write_scenes(scenes[:2], tmp_path)
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert len(truth["scenes"]) == 2
    for scene, entry in zip(scenes[:2], truth["scenes"], strict=True):
        image = load_image(tmp_path / entry["image"])[..., ::-1]  # BGR back to RGB
        assert np.array_equal(image, scene.rgb)
        centres = np.array([b["center_px"] for b in entry["blocks"]])
        assert np.allclose(centres, scene.centers_px)
        assert np.allclose([b["yaw"] for b in entry["blocks"]], scene.yaws_px)


def test_simulated_calibration_beats_the_papers_r2():
    _, models, report = calibrate(CalibrationSetup(samples=20, seed=3))
    linear = report.score("linear")
    assert linear.r2_x >= 0.999 and linear.r2_y >= 0.999
    assert linear.holdout_mean_error_mm < 2.0
    assert report.score("homography").holdout_mean_error_mm < 2.0
    assert set(models) == {"linear", "homography"}


@pytest.fixture(scope="module")
def vision(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ASSEMBLYRL_CACHE", str(cache))
        model = cached_model(CalibrationSetup(samples=30))
        assert {p.name.split("-")[2] for p in cache.glob("calibration-*.json")} == {
            "linear",
            "homography",
        }
        # a second request is answered from the cache, without the simulator
        import assemblyrl.experiments.calibration as calibration

        patch.setattr(calibration, "calibrate", lambda *_: pytest.fail("recalibrated"))
        again = cached_model(CalibrationSetup(samples=30))
    assert np.allclose(model.predict(np.array([[320.0, 240.0]])), again.predict([[320.0, 240.0]]))
    return VisionConfig(model)


def test_tower_built_from_one_image(vision):
    structure = resolve_structure("tower")
    record = run_episode(RunConfig(structure, state="vision", vision=vision), 21)
    assert record.success, record.failure
    assert all(b.ok and b.position_error_m < 0.005 for b in record.blocks)
    assert {b for b, _ in record.order} == {f"D{i}" for i in range(1, 7)}  # detections


def test_vision_counts_the_look(vision):
    structure = resolve_structure("tower:1")
    truth = run_episode(RunConfig(structure, state="truth"), 5)
    seen = run_episode(RunConfig(structure, state="vision", vision=vision), 5)
    # every action is a step of the record, the looks too, and nothing else takes time
    for record in (truth, seen):
        assert record.timesteps == sum(s.timesteps for s in record.steps)
    looks = [s.timesteps for s in seen.steps if s.kind == "look"]
    assert looks[0] >= 10  # the move to the observation pose (~20 steps) and one frame
    assert [s.timesteps for s in truth.steps if s.kind == "look"] == [0]  # truth: no move


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "assemblyrl.cli", *args], capture_output=True, text=True
    )


def test_detect_cli_json_and_overlay(scenes, tmp_path):
    write_scenes(scenes[:1], tmp_path)
    image = tmp_path / "scene-000.png"
    result = cli("detect", str(image), "--json", "--overlay", str(tmp_path / "o.png"))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert len(report["detections"]) == len(scenes[0].centers_px)
    d = report["detections"][0]
    assert len(d["corners_px"]) == 4 and -90 < d["yaw_deg"] <= 90 and d["area_px"] > 100
    assert (tmp_path / "o.png").stat().st_size > 1000


@pytest.mark.parametrize("content", [None, b"not an image", b"\x89PNG\r\n\x1a\n\x00\x00"])
def test_detect_cli_bad_images(tmp_path, content):
    path = tmp_path / "bad.png"
    if content is not None:
        path.write_bytes(content)
    result = cli("detect", str(path))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1


def test_detect_cli_empty_image_is_not_an_error(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "empty.png"), np.full((480, 640, 3), 200, np.uint8))
    result = cli("detect", str(tmp_path / "empty.png"), "--json")
    assert result.returncode == 0
    assert json.loads(result.stdout)["detections"] == []


def test_calibrate_cli(tmp_path):
    out = tmp_path / "calib.json"
    result = cli("calibrate", "--samples", "12", "--seed", "2", "--out", str(out),
                 "--plot", str(tmp_path), "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["samples"] == 12 and report["r2_x"] > 0.999 and report["r2_y"] > 0.999
    assert report["homography"]["holdout_mean_error_mm"] < 2.0
    assert json.loads(out.read_text())["kind"] == "linear"
    assert (tmp_path / "calibration_x.png").exists() and (tmp_path / "calibration_y.png").exists()
