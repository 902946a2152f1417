"""State sources: where an episode's block poses come from.

`truth` reads them from the simulator. `vision` does what the paper's robot does: move to the
observation pose, take one image with the wrist camera, detect the blocks, and map each centre
(pixels) through the grasp-point regression to the arm displacement that puts the gripper above
it; the block's yaw comes from its long axis in the image, mapped the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.sim.world import Cell
from assemblyrl.skills import Action, Motion, Waypoint
from assemblyrl.types import BlockPose, BlockSpec, Detection, Pose
from assemblyrl.vision import DetectionResult, DetectParams, detect, world_yaw
from assemblyrl.vision.calibrate import PixelModel
from assemblyrl.vision.detect import detection_id

OBSERVE_SPEED = 0.5
CAPTURE_SECONDS = 1 / 25  # one camera frame at the control rate


@dataclass(frozen=True)
class VisionConfig:
    """The calibrated model and detector settings of the `vision` state source."""

    model: PixelModel
    params: DetectParams = field(default_factory=DetectParams)


@dataclass(frozen=True)
class Perception:
    """What a state source saw.

    Attributes:
        blocks: estimated loose blocks (world frame).
        image: the RGB image the estimate came from (vision only).
        detections: the detector's output (vision only).
        failure: why no usable estimate was made, if so.
    """

    blocks: tuple[BlockPose, ...]
    image: np.ndarray | None = None
    detections: DetectionResult | None = None
    failure: str | None = None


def perceive_truth(
    cell: Cell, backend: Manipulator, specs: Sequence[BlockSpec], vision: VisionConfig | None
) -> Perception:
    return Perception(tuple(cell.true_poses()))


def perceive_vision(
    cell: Cell, backend: Manipulator, specs: Sequence[BlockSpec], vision: VisionConfig | None
) -> Perception:
    """Look at the pick area from the observation pose and estimate every block's pose."""
    if vision is None:
        raise ValueError("the vision state source needs a VisionConfig")
    observe = cell.observation_pose()
    moved = backend.move(observation_move(observe))
    if not moved.ok:
        return Perception((), failure=moved.failure)
    backend.wait(CAPTURE_SECONDS, "capture")
    image = backend.capture()
    result = detect(image, vision.params, channels="rgb")
    blocks = tuple(
        _block_pose(detection_id(i), d, observe, vision.model, specs)
        for i, d in enumerate(result.detections)
    )
    return Perception(blocks, image, result)


def observation_move(observe: Pose) -> Waypoint:
    """The move to the observation pose: a free travel that ends at rest for the picture."""
    return Waypoint(
        Action.MOVE, "move to the observation pose", observe, OBSERVE_SPEED, motion=Motion.TRAVEL
    )


def _block_pose(
    block_id: str, d: Detection, observe: Pose, model: PixelModel, specs: Sequence[BlockSpec]
) -> BlockPose:
    dx, dy = model.predict(np.asarray([d.center_px]))[0]
    yaw = world_yaw(model, d.center_px, d.yaw)
    spec = _nearest_spec(d, model, specs)
    return BlockPose(block_id, Pose(observe.x + dx, observe.y + dy, spec.size[2] / 2, yaw), spec)


def _nearest_spec(d: Detection, model: PixelModel, specs: Sequence[BlockSpec]) -> BlockSpec:
    """The structure's block size closest to the detection's footprint, mapped to metres."""
    corners = model.predict(np.asarray(d.corners_px))
    sides = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    footprint = np.array([max(sides[0], sides[1]), min(sides[0], sides[1])])
    unique = list(dict.fromkeys(specs))
    gaps = [np.linalg.norm(footprint - sorted(s.size[:2], reverse=True)) for s in unique]
    return unique[int(np.argmin(gaps))]


StateSource = Callable[[Cell, Manipulator, Sequence[BlockSpec], VisionConfig | None], Perception]

#: state source name -> function(cell, backend, block sizes in the structure, vision config)
STATE_SOURCES: dict[str, StateSource] = {"truth": perceive_truth, "vision": perceive_vision}
