"""How well the detector finds blocks whose image poses are known: recall, precision, errors.

Detections are matched to the true blocks greedily by nearest centre (within `max_dist`
pixels), each block and detection used once; a block's angle error is its long axis's,
modulo a half turn.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from assemblyrl.vision.detect import DetectParams, detect


@dataclass(frozen=True)
class TruthScene:
    """An image (BGR or grey) and its true blocks: (centre x, centre y, yaw) in px and rad."""

    image: np.ndarray
    blocks: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Accuracy:
    """One detector configuration over a set of scenes (errors over the matched blocks)."""

    recall: float
    precision: float
    median_centre_error_px: float
    max_centre_error_px: float
    median_angle_error_deg: float
    p95_angle_error_deg: float
    max_angle_error_deg: float

    def rounded(self, digits: int = 4) -> dict[str, float]:
        return {k: round(v, digits) for k, v in asdict(self).items()}


def axis_error_deg(a: float, b: float) -> float:
    """The angle between two long axes (radians in), in degrees, 0 to 90."""
    d = (a - b) % math.pi
    return math.degrees(min(d, math.pi - d))


def match(detections, blocks, max_dist: float) -> list[tuple[float, float]]:
    """Greedy nearest-centre matching; (centre error px, angle error deg) per match."""
    pairs = sorted(
        (math.dist(d.center_px, b[:2]), i, j)
        for i, d in enumerate(detections)
        for j, b in enumerate(blocks)
    )
    used_d, used_b, out = set(), set(), []
    for dist, i, j in pairs:
        if dist <= max_dist and i not in used_d and j not in used_b:
            used_d.add(i)
            used_b.add(j)
            out.append((dist, axis_error_deg(detections[i].yaw, blocks[j][2])))
    return out


def accuracy(
    params: DetectParams, scenes: Sequence[TruthScene], max_dist: float = 10.0
) -> Accuracy:
    """Recall, precision and centre / angle errors of one configuration over the scenes."""
    n_true = n_det = 0
    errors: list[tuple[float, float]] = []
    for scene in scenes:
        result = detect(scene.image, params)
        n_true += len(scene.blocks)
        n_det += len(result.detections)
        errors += match(result.detections, scene.blocks, max_dist)
    centre = [e[0] for e in errors] or [math.nan]
    angle = [e[1] for e in errors] or [math.nan]
    return Accuracy(
        recall=len(errors) / max(n_true, 1),
        precision=len(errors) / max(n_det, 1),
        median_centre_error_px=statistics.median(centre),
        max_centre_error_px=max(centre),
        median_angle_error_deg=statistics.median(angle),
        p95_angle_error_deg=float(np.percentile(angle, 95)),
        max_angle_error_deg=max(angle),
    )
