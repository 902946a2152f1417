"""`assemblyrl detect` and `assemblyrl calibrate`: reports and files of the vision stage."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assemblyrl.errors import CalibrationError, warn
from assemblyrl.experiments.calibration import DEFAULT_SAMPLES
from assemblyrl.outputs import (
    atomic_write_bytes,
    check_output_dir,
    check_output_file,
    distinct_outputs,
)
from assemblyrl.validation import require_choice, require_int, require_seed
from assemblyrl.vision import DetectionResult, fit_and_evaluate, save_model
from assemblyrl.vision.detect import detection_id
from assemblyrl.vision.draw import draw_detections, plot_calibration


def _round_point(point) -> list[float]:
    return [round(float(v), 3) for v in point]


def detect_report(image_path: Path, result: DetectionResult) -> dict:
    """The JSON of `assemblyrl detect`: detections and rejected contours with reasons."""
    return {
        "image": str(image_path),
        "detections": [
            {
                "id": detection_id(i),  # the ids `run --state vision` gives these blocks
                "center_px": _round_point(d.center_px),
                "corners_px": [_round_point(c) for c in d.corners_px],
                "yaw_deg": round(math.degrees(d.yaw), 3),
                "area_px": round(float(d.area_px), 1),
                "size_px": _round_point(d.size_px),
            }
            for i, d in enumerate(result.detections)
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
class DetectRequest:
    """The options of `assemblyrl detect`, checked when made (the image is read later)."""

    image: Path
    method: str = "paper"
    overlay: Path | None = None

    def __post_init__(self) -> None:
        from assemblyrl.vision.detect import METHODS

        require_choice("detector", self.method, METHODS)
        if self.overlay is not None:
            check_output_file(self.overlay, "--overlay", ".png")
            distinct_outputs((("the image", self.image), ("--overlay", self.overlay)))


def run_detect(request: DetectRequest) -> dict:
    """`assemblyrl detect`: read the image, detect, write the overlay if asked; the report."""
    from assemblyrl.errors import ImageError
    from assemblyrl.inputs import show_path
    from assemblyrl.vision import DetectParams, detect, load_image

    image = load_image(request.image)
    try:
        result = detect(image, DetectParams(method=request.method))
    except ImageError as exc:  # the array's problems (too small, ...) name no file
        raise ImageError(f"{show_path(request.image)}: {exc}") from None
    report = detect_report(request.image, result)
    report["written"] = []
    if request.overlay is not None:
        report["written"].append(str(write_overlay(image, result, request.overlay)))
    return report


MIN_SAMPLES = 5  # fewer cannot both fit the model and hold some out
MAX_SAMPLES = 100_000


@dataclass(frozen=True)
class CalibrateRequest:
    """The options of `assemblyrl calibrate`, checked when made.

    `samples`, `robot` and `method` describe simulated demonstrations; with `demos` (a CSV of
    the user's own) they are not used, and giving them is warned about. None means the default.
    """

    samples: int | None = None
    seed: int = 0
    robot: str = "panda"
    method: str | None = None
    demos: Path | None = None
    model: str = "linear"
    out: Path | None = None
    plot: Path | None = None
    save_demos: Path | None = None

    def __post_init__(self) -> None:
        from assemblyrl.sim.robots import ARMS
        from assemblyrl.vision.calibrate import MODEL_KINDS
        from assemblyrl.vision.detect import METHODS

        require_choice("robot", self.robot, ARMS)
        require_choice("model", self.model, MODEL_KINDS)
        if self.method is not None:
            require_choice("detector", self.method, METHODS)
        if self.samples is not None:
            require_int("--samples", self.samples, MIN_SAMPLES, MAX_SAMPLES)
        require_seed("--seed", self.seed)
        if self.demos is not None:
            for option, value in (("--samples", self.samples), ("--fast", self.method)):
                if value is not None:
                    warn(f"{option} is ignored with --demos (the demonstrations are your file's)")
        files = (("--out", self.out, ".json"), ("--save-demos", self.save_demos, ".csv"))
        for option, path, suffix in files:
            if path is not None:
                check_output_file(path, option, suffix)
        if self.plot is not None:
            check_output_dir(self.plot, "--plot")
        paths = ("--demos", self.demos), ("--out", self.out), ("--save-demos", self.save_demos)
        distinct_outputs((*paths, ("--plot", self.plot)))

    @property
    def n_samples(self) -> int:
        return DEFAULT_SAMPLES if self.samples is None else self.samples


def _demonstrations(request: CalibrateRequest):
    from assemblyrl.vision.demonstrations import load_demonstrations_csv

    if request.demos is not None:
        return load_demonstrations_csv(request.demos), str(request.demos)
    from rich.progress import Progress

    from assemblyrl.experiments.calibration import CalibrationSetup, collect_demonstrations
    from assemblyrl.progress import console as progress_console

    method = request.method or "paper"
    setup = CalibrationSetup(request.robot, request.n_samples, request.seed, method)
    with Progress(console=progress_console(), transient=True) as progress:
        task = progress.add_task("demonstrations", total=setup.samples)
        demos = collect_demonstrations(setup, lambda _: progress.advance(task))
    return demos, f"simulated, seed {request.seed}, detector {method}"


def run_calibration(request: CalibrateRequest, collected=None) -> dict:
    """Collect (or load) demonstrations, fit both models, write what was asked for.

    `collected`: (demonstrations, where they come from) made elsewhere (on the real arm).
    """
    from assemblyrl.vision.calibrate import MODEL_KINDS
    from assemblyrl.vision.demonstrations import save_demonstrations_csv

    demos, source = collected if collected is not None else _demonstrations(request)
    try:
        models, report = fit_and_evaluate(demos.pixels, demos.displacements, rng=request.seed)
    except CalibrationError as exc:  # name the demonstrations the fit could not use
        raise CalibrationError(f"{source}: {exc}") from None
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
        "robot": request.robot,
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
