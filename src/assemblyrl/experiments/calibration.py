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
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from assemblyrl import provenance
from assemblyrl.backends.sim import SimManipulator
from assemblyrl.errors import CalibrationError, warn
from assemblyrl.inputs import show_path
from assemblyrl.outputs import cache_dir
from assemblyrl.perception import view_move
from assemblyrl.sim.camera import Intrinsics
from assemblyrl.sim.world import (
    Cell,
    CellLayout,
    expected_block_area_px,
    observation_height,
    sample_layout,
)
from assemblyrl.types import BlockSpec, Pose
from assemblyrl.viewpoints import frame_half_extents
from assemblyrl.vision import DetectParams, detect, fit_and_evaluate, load_model, save_model
from assemblyrl.vision.calibrate import MODEL_KINDS, CalibrationReport, PixelModel
from assemblyrl.vision.demonstrations import Demonstrations
from assemblyrl.vision.depth import top_face

DEFAULT_SAMPLES = 50  # the paper's 50 demonstrations
#: the block the demonstrations image (the paper's)
CALIBRATION_BLOCK = BlockSpec()


@dataclass(frozen=True)
class CalibrationSetup:
    """Everything a calibration depends on (its cache key, with the code's behaviour
    version)."""

    robot: str = "panda"
    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    method: str = "paper"
    layout: CellLayout = field(default_factory=CellLayout)

    def key(self) -> str:
        """A stable name for this setup's cached models, made by this code: it holds the
        package's behaviour version (`assemblyrl.provenance`), so calibrations cached by
        other code (another camera, cell, detector or way of collecting demonstrations)
        are never read again."""
        version = provenance.behaviour_version()
        text = json.dumps([version, asdict(self)], sort_keys=True)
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
    spec = CALIBRATION_BLOCK
    pixels, displacements = [], []
    with Cell(setup.robot, layout=setup.layout) as cell:
        observe = cell.observation_pose()
        # the same move as an episode's, so the camera ends where it will look from
        moved = SimManipulator(cell).move(view_move(observe))
        if not moved.ok:
            raise CalibrationError(f"calibration: {moved.failure}")
        cell.add_block("demo", spec, Pose(*observe.position))
        areas = area_range([spec], observation_height(cell.mount, setup.layout), cell.camera)
        params = DetectParams(method=setup.method, expected_area_px=areas)
        area = in_view(setup.layout, cell.mount, cell.camera, spec)
        for k in range(setup.samples):
            (pose,) = sample_layout([spec], area, rng)
            cell.place_block("demo", pose)
            frame = cell.capture_frame()
            result = detect(frame.rgb, params, channels="rgb")
            if len(result.detections) != 1:
                reasons = "; ".join(r.reason for r in result.rejected) or "nothing found"
                raise CalibrationError(
                    f"calibration sample {k}: expected one block in view, "
                    f"found {len(result.detections)} ({reasons})"
                )
            pixels.append(demonstration_pixel(result.detections[0], frame.depth))
            displacements.append((pose.x - observe.x, pose.y - observe.y))
            if on_sample is not None:
                on_sample(k)
    return Demonstrations(np.asarray(pixels), np.asarray(displacements))


#: calibration blocks keep this far (m) inside the frame's edge
IN_VIEW_MARGIN = 0.01


def in_view(layout: CellLayout, mount, camera, spec) -> CellLayout:
    """`layout` with its pick area cut to what the observation view shows of a block's top
    (less `IN_VIEW_MARGIN`): a calibration block must lie whole in that one frame. A pick area
    the frame holds is kept as it is."""
    half = frame_half_extents(layout, mount, camera, spec.size[2]) - IN_VIEW_MARGIN
    centre, size = np.asarray(layout.pick_center), np.asarray(layout.pick_size)
    if np.all(size / 2 <= half):
        return layout
    low = np.maximum(centre - size / 2, centre - half)
    high = np.minimum(centre + size / 2, centre + half)
    return replace(
        layout,
        pick_center=tuple(map(float, (low + high) / 2)),
        pick_size=tuple(map(float, high - low)),
    )


def demonstration_pixel(detection, depth) -> tuple[float, float]:
    """Where a demonstration's block is in the image: its top face's centre, as an episode's
    estimate takes it (see `perception`), or the detection's without depth."""
    face = top_face(detection, depth) if depth is not None else None
    return (face[0] if face is not None else detection).center_px


def vision_config(model: PixelModel, specs, mount, camera: Intrinsics, layout, method: str):
    """The vision state source's settings for a camera: the calibrated model, the block areas
    a detection may have (`area_range`) from the observation height, and the depth of the
    calibration blocks' top faces there."""
    from assemblyrl.perception import VisionConfig

    height = observation_height(mount, layout)
    areas = area_range(specs, height, camera)
    # the calibration images default blocks: their top faces are this far from the camera
    reference = height - CALIBRATION_BLOCK.size[2]
    return VisionConfig(model, DetectParams(method=method, expected_area_px=areas), reference)


def area_range(specs, height: float, camera: Intrinsics):
    """Plausible image areas (px) of single blocks seen from `height`, for telling merged
    blocks apart."""
    areas = [expected_block_area_px(camera, height, s) for s in specs]
    return (0.5 * min(areas), 1.6 * max(areas))


def calibrate(
    setup: CalibrationSetup, on_sample: Callable[[int], None] | None = None
) -> tuple[Demonstrations, dict[str, PixelModel], CalibrationReport]:
    """Collect demonstrations, then fit and score the linear and homography models."""
    demos = collect_demonstrations(setup, on_sample)
    models, report = fit_and_evaluate(demos.pixels, demos.displacements, rng=setup.seed)
    return demos, models, report


def cache_path(setup: CalibrationSetup, kind: str) -> Path:
    """Where the `kind` model of `setup` is cached."""
    return cache_dir() / f"calibration-{setup.robot}-{kind}-{setup.key()}.json"


def cached_model(
    setup: CalibrationSetup,
    kind: str = "linear",
    on_sample: Callable[[int], None] | None = None,
) -> PixelModel:
    """The `kind` model for `setup`, fitted once and then loaded from the cache.

    A cached model that cannot be read or is not a valid `kind` model is fitted again, with a
    one-line `AssemblyWarning` naming the file; a cache that cannot be written is warned
    about and the fitted model is used all the same.

    Args:
        setup: what the calibration depends on (its cache key).
        kind: the model kind, from `MODEL_KINDS`.
        on_sample: called with each demonstration's index as it is collected (progress),
            only when the cache has no valid model.

    Raises:
        CalibrationError: `kind` is unknown, or the calibration itself fails.
    """
    if kind not in MODEL_KINDS:
        raise CalibrationError(f"unknown model kind {kind!r}; known: {', '.join(MODEL_KINDS)}")
    path = cache_path(setup, kind)
    if path.exists() or path.is_symlink():
        model = _read_cached(path, kind)
        if model is not None:
            return model
    _, models, _ = calibrate(setup, on_sample)
    keep_models(setup, models)
    return models[kind]


def keep_models(setup: CalibrationSetup, models: dict[str, PixelModel]) -> None:
    """Cache the models fitted for `setup`; a cache that cannot be written is warned about
    (the models are used in this run only)."""
    for name, model in models.items():
        try:
            save_model(model, cache_path(setup, name))
        except CalibrationError as exc:
            warn(f"{exc}; the calibration is used in this run only")
            return


def _read_cached(path: Path, kind: str) -> PixelModel | None:
    """The model cached at `path`; None, with a warning, if it is unusable."""
    try:
        model = load_model(path)
        problem = None if model.kind == kind else f"it holds a {model.kind} model, not {kind}"
    except CalibrationError as exc:
        problem = str(exc).removeprefix(f"{show_path(path)}: ")
    if problem is None:
        return model
    warn(
        f"{show_path(path)}: recalibrating: the cached calibration was unusable ({problem}); "
        "it is only a cache, safe to delete"
    )
    return None
