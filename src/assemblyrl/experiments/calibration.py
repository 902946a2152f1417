"""Grasp-point calibration in the simulator: demonstrations, fitted models, a cache.

A demonstration is what the paper's lab recorded by hand: a block lies at a known pose, the
arm at the observation pose images it, and the displacement from the observation pose to the
point above the block is noted. Here the simulator places the block (calibration is a fixture,
not an episode, so the block is put down directly) and the displacement is exact.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from assemblyrl.errors import CalibrationError
from assemblyrl.outputs import cache_dir
from assemblyrl.sim.camera import Intrinsics
from assemblyrl.sim.world import Cell, CellLayout, expected_block_area_px, sample_layout
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.vision import DetectParams, detect, fit_and_evaluate, load_model, save_model
from assemblyrl.vision.calibrate import CalibrationReport, PixelModel
from assemblyrl.vision.demonstrations import Demonstrations

DEFAULT_SAMPLES = 50  # the paper's 50 demonstrations


@dataclass(frozen=True)
class CalibrationSetup:
    """Everything a calibration depends on (its cache key)."""

    robot: str = "panda"
    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    method: str = "paper"
    layout: CellLayout = field(default_factory=CellLayout)

    def key(self) -> str:
        text = json.dumps(asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def collect_demonstrations(
    setup: CalibrationSetup, on_sample: Callable[[int], None] | None = None
) -> Demonstrations:
    """Image one block at `setup.samples` random poses from the observation pose.

    Returns:
        Block centres in pixels and the displacements (m) from the observation pose's tool
        position to the block centre.

    Raises:
        CalibrationError: the arm cannot reach the observation pose, or a sample's image
            does not show exactly one block.
    """
    rng = np.random.default_rng(setup.seed)
    spec = BlockSpec()
    pixels, displacements = [], []
    with Cell(setup.robot, layout=setup.layout) as cell:
        observe = cell.observation_pose()
        moved = cell.controller.move_linear(observe, 0.5, "move to the observation pose")
        if not moved.ok:
            raise CalibrationError(f"calibration: {moved.failure}")
        cell.add_block("demo", spec, Pose(*observe.position))
        areas = area_range([spec], setup.layout)
        params = DetectParams(method=setup.method, expected_area_px=areas)
        for k in range(setup.samples):
            (pose,) = sample_layout([spec], setup.layout, rng)
            cell.place_block("demo", pose)
            result = detect(cell.capture(), params, channels="rgb")
            if len(result.detections) != 1:
                reasons = "; ".join(r.reason for r in result.rejected) or "nothing found"
                raise CalibrationError(
                    f"calibration sample {k}: expected one block in view, "
                    f"found {len(result.detections)} ({reasons})"
                )
            pixels.append(result.detections[0].center_px)
            displacements.append((pose.x - observe.x, pose.y - observe.y))
            if on_sample is not None:
                on_sample(k)
    return Demonstrations(np.asarray(pixels), np.asarray(displacements))


def area_range(specs, layout: CellLayout, camera: Intrinsics | None = None):
    """Plausible image areas (px) of single blocks, for telling merged blocks apart."""
    areas = [expected_block_area_px(camera or Intrinsics(), layout, s) for s in specs]
    return (0.5 * min(areas), 1.6 * max(areas))


def calibrate(
    setup: CalibrationSetup, on_sample: Callable[[int], None] | None = None
) -> tuple[Demonstrations, dict[str, PixelModel], CalibrationReport]:
    """Collect demonstrations, then fit and score the linear and homography models."""
    demos = collect_demonstrations(setup, on_sample)
    models, report = fit_and_evaluate(demos.pixels, demos.displacements, rng=setup.seed)
    return demos, models, report


def cached_model(setup: CalibrationSetup, kind: str = "linear") -> PixelModel:
    """The `kind` model for `setup`, fitted once and then loaded from the cache."""
    path = cache_dir() / f"calibration-{setup.robot}-{kind}-{setup.key()}.json"
    if path.exists():
        return load_model(path)
    _, models, _ = calibrate(setup)
    for name, model in models.items():
        save_model(model, cache_dir() / f"calibration-{setup.robot}-{name}-{setup.key()}.json")
    return models[kind]
