"""`assemblyrl detect` and `assemblyrl calibrate`: reports and files of the vision stage."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.errors import ConfigError
from assemblyrl.outputs import atomic_write_bytes
from assemblyrl.vision import DetectionResult, fit_and_evaluate, save_model
from assemblyrl.vision.draw import draw_detections, plot_calibration


def _round_point(point) -> list[float]:
    return [round(float(v), 3) for v in point]


def detect_report(image_path: Path, result: DetectionResult) -> dict:
    """The JSON of `assemblyrl detect`: detections and rejected contours with reasons."""
    return {
        "image": str(image_path),
        "detections": [
            {
                "center_px": _round_point(d.center_px),
                "corners_px": [_round_point(c) for c in d.corners_px],
                "yaw_deg": round(math.degrees(d.yaw), 3),
                "area_px": round(float(d.area_px), 1),
                "size_px": _round_point(d.size_px),
            }
            for d in result.detections
        ],
        "rejected": [
            {"center_px": _round_point(r.center_px), "area_px": r.area_px, "reason": r.reason}
            for r in result.rejected
        ],
        "specks": result.specks,
    }


def write_overlay(image: np.ndarray, result: DetectionResult, path: Path) -> Path:
    import cv2

    return atomic_write_bytes(path, cv2.imencode(".png", draw_detections(image, result))[1])


@dataclass(frozen=True)
class CalibrateRequest:
    """The options of `assemblyrl calibrate`."""

    samples: int = 50
    seed: int = 0
    robot: str = "panda"
    method: str = "paper"
    demos: Path | None = None
    model: str = "linear"
    out: Path | None = None
    plot: Path | None = None
    save_demos: Path | None = None


def _demonstrations(request: CalibrateRequest):
    from assemblyrl.vision.demonstrations import load_demonstrations_csv

    if request.demos is not None:
        return load_demonstrations_csv(request.demos), str(request.demos)
    from rich.progress import Progress

    from assemblyrl.experiments.calibration import CalibrationSetup, collect_demonstrations

    setup = CalibrationSetup(request.robot, request.samples, request.seed, request.method)
    with Progress(transient=True) as progress:
        task = progress.add_task("demonstrations", total=request.samples)
        demos = collect_demonstrations(setup, lambda _: progress.advance(task))
    return demos, f"simulated, seed {request.seed}, detector {request.method}"


def run_calibration(request: CalibrateRequest) -> dict:
    """Collect (or load) demonstrations, fit both models, write what was asked for."""
    from assemblyrl.sim.robots import ARMS
    from assemblyrl.vision.calibrate import MODEL_KINDS
    from assemblyrl.vision.demonstrations import save_demonstrations_csv

    if request.demos is None and request.samples < 5:
        raise ConfigError(f"--samples must be at least 5, got {request.samples}")
    if request.model not in MODEL_KINDS:
        raise ConfigError(f"unknown --model {request.model!r}; choose: {', '.join(MODEL_KINDS)}")
    if request.demos is None and request.robot not in ARMS:
        raise ConfigError(f"unknown robot {request.robot!r}; choose one of: {', '.join(ARMS)}")
    demos, source = _demonstrations(request)
    models, report = fit_and_evaluate(demos.pixels, demos.displacements, rng=request.seed)
    written = []
    if request.out is not None:
        written.append(save_model(models[request.model], request.out))
    if request.plot is not None:
        written += plot_calibration(
            demos.pixels, demos.displacements, models["linear"], request.plot
        )
    if request.save_demos is not None:
        written.append(save_demonstrations_csv(demos, request.save_demos))
    result = {
        "samples": report.samples,
        "holdout_samples": report.holdout_samples,
        "source": source,
    }
    for kind in MODEL_KINDS:
        score = report.score(kind)
        result[kind] = {
            "r2_x": score.r2_x,
            "r2_y": score.r2_y,
            "holdout_mean_error_mm": score.holdout_mean_error_mm,
            "holdout_max_error_mm": score.holdout_max_error_mm,
        }
    linear = result["linear"]
    result.update({k: linear[k] for k in ("r2_x", "r2_y", "holdout_mean_error_mm")})
    result["saved_model"] = request.model if request.out is not None else None
    result["written"] = [str(p) for p in written]
    return result
