"""Vision stage: image -> block detections (pixels) -> grasp displacements (metres).

`detect` finds blocks in a top-down image (the paper's pipeline, or ``method="fast"``);
`LinearPixelModel` (the paper's) and `HomographyModel` map block centres in pixels to the
arm's displacement from the observation pose; `draw` holds overlays and calibration plots.
This package never imports the simulator.
"""

from assemblyrl.vision.calibrate import (
    CalibrationReport,
    HomographyModel,
    LinearPixelModel,
    fit_and_evaluate,
    load_model,
    save_model,
    world_yaw,
)
from assemblyrl.vision.detect import DetectionResult, DetectParams, detect
from assemblyrl.vision.image import load_image

__all__ = [
    "CalibrationReport",
    "DetectParams",
    "DetectionResult",
    "HomographyModel",
    "LinearPixelModel",
    "detect",
    "fit_and_evaluate",
    "load_image",
    "load_model",
    "save_model",
    "world_yaw",
]
