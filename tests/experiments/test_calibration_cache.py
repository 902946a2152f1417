"""The simulator calibration's cache: validated on read, recomputed when bad, keyed by the
code's behaviour version.

`calibrate` (12 s of simulation) is replaced by a fit on synthetic demonstrations.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import assemblyrl.experiments.calibration as calibration
from assemblyrl import provenance
from assemblyrl.errors import AssemblyWarning, CalibrationError
from assemblyrl.experiments.calibration import CalibrationSetup, cache_path, cached_model
from assemblyrl.vision.calibrate import fit_and_evaluate
from assemblyrl.vision.demonstrations import Demonstrations

SETUP = CalibrationSetup(samples=8)


@pytest.fixture
def fake_calibrate(tmp_path, monkeypatch):
    """Count calibrations; each reports its samples to `on_sample` as the real one does."""
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(tmp_path / "cache"))
    calls = []

    def fake(setup, on_sample=None):
        calls.append(setup)
        rng = np.random.default_rng(0)
        pixels = rng.uniform(0, 640, (setup.samples, 2))
        displacements = pixels @ np.array([[0.0005, 0.0], [0.0, -0.0005]]) + [-0.16, 0.12]
        for k in range(setup.samples):
            if on_sample is not None:
                on_sample(k)
        models, report = fit_and_evaluate(pixels, displacements)
        return Demonstrations(pixels, displacements), models, report

    monkeypatch.setattr(calibration, "calibrate", fake)
    return calls


def test_the_first_call_calibrates_with_progress_then_the_cache_answers(fake_calibrate):
    seen = []
    model = cached_model(SETUP, on_sample=seen.append)
    assert seen == list(range(SETUP.samples)) and len(fake_calibrate) == 1
    assert cache_path(SETUP, "linear").exists() and cache_path(SETUP, "homography").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = cached_model(SETUP, on_sample=seen.append)
        homography = cached_model(SETUP, "homography")
    assert len(fake_calibrate) == 1 and len(seen) == SETUP.samples
    assert again == model and homography.kind == "homography"


@pytest.mark.parametrize(
    "content",
    [
        "",
        "{truncated",
        '{"kind": "linear", "coefficients": [[1, 2], [3, 4]]}',  # raised, before
        '{"kind": "linear", "coefficients": [[NaN, 0, 0], [0, 1, 0]]}',
        '{"kind": "homography", "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}',  # another kind
        '{"kind": "neural"}',
    ],
)
def test_a_bad_cached_model_is_recomputed_with_a_warning(fake_calibrate, content):
    path = cache_path(SETUP, "linear")
    path.parent.mkdir(parents=True)
    path.write_text(content)
    with pytest.warns(AssemblyWarning, match="recalibrating") as records:
        model = cached_model(SETUP)
    message = str(records[0].message)
    assert "\n" not in message and str(path) in message and "safe to delete" in message
    assert model.kind == "linear" and len(fake_calibrate) == 1
    assert json.loads(path.read_text())["kind"] == "linear"  # the cache is good again
    assert cached_model(SETUP) == model and len(fake_calibrate) == 1


def test_a_cache_that_cannot_be_written_is_a_warning(fake_calibrate, tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("ASSEMBLYRL_CACHE", str(blocker))
    with pytest.warns(AssemblyWarning, match="used in this run only"):
        assert cached_model(SETUP).kind == "linear"


def test_a_change_in_behaviour_misses_the_cache_and_the_same_code_hits_it(
    fake_calibrate, monkeypatch
):
    monkeypatch.setattr(provenance, "behaviour_version", lambda: "v1")
    model = cached_model(SETUP)
    assert cached_model(SETUP) == model and len(fake_calibrate) == 1
    old = cache_path(SETUP, "linear")
    monkeypatch.setattr(provenance, "behaviour_version", lambda: "v2")  # other code
    assert cache_path(SETUP, "linear") != old and old.exists()
    cached_model(SETUP)  # the old calibration is not read: calibrated again
    assert len(fake_calibrate) == 2 and cache_path(SETUP, "linear").exists()
    cached_model(SETUP)
    assert len(fake_calibrate) == 2


def test_an_unknown_kind_is_an_error(fake_calibrate):
    with pytest.raises(CalibrationError, match="unknown model kind 'neural'"):
        cached_model(SETUP, "neural")
    assert not fake_calibrate
