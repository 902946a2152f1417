"""Frozen value types shared by every stage.

Units are SI throughout: metres, radians, seconds, kilograms. Pixel coordinates use the image
convention: origin at the top-left corner, x to the right, y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Point2 = tuple[float, float]

#: A Jenga-size wooden block: length, width, height in metres.
DEFAULT_BLOCK_SIZE: Vec3 = (0.075, 0.025, 0.015)
DEFAULT_BLOCK_MASS = 0.05


def wrap_angle(angle: float, period: float = 2 * math.pi) -> float:
    """Wrap an angle into [-period/2, period/2)."""
    return (angle + period / 2) % period - period / 2


@dataclass(frozen=True)
class Pose:
    """A position and a rotation about world z (the only rotation a block on a table has)."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    @property
    def position(self) -> Vec3:
        return (self.x, self.y, self.z)


@dataclass(frozen=True)
class BlockSpec:
    """A rectangular block: size as (length along its x, width along y, height along z)."""

    size: Vec3 = DEFAULT_BLOCK_SIZE
    mass: float = DEFAULT_BLOCK_MASS

    @property
    def yaw_symmetry(self) -> float:
        """Smallest rotation about z that maps the block onto itself (pi, or pi/2 if square)."""
        length, width, _ = self.size
        return math.pi / 2 if math.isclose(length, width, rel_tol=1e-6) else math.pi

    @property
    def size_mm(self) -> str:
        """Its size in words, as reports print it: "75 x 25 x 15 mm"."""
        return " x ".join(f"{side * 1000:.0f}" for side in self.size) + " mm"

    @property
    def half_extents(self) -> Vec3:
        return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)


@dataclass(frozen=True)
class Slot:
    """A target place in a structure: the block centre in the build frame and its yaw."""

    id: str
    position: Vec3
    yaw: float
    block: BlockSpec = BlockSpec()


@dataclass(frozen=True)
class BlockPose:
    """A loose block in the world frame, as read from the simulator or estimated by vision."""

    id: str
    pose: Pose
    spec: BlockSpec = BlockSpec()


@dataclass(frozen=True)
class Reach:
    """Where a robot can put its gripper: a ring around the base, up to a height."""

    base: Vec3
    min_radius: float
    max_radius: float
    max_height: float

    def contains(self, point: Vec3) -> bool:
        radius = math.hypot(point[0] - self.base[0], point[1] - self.base[1])
        return self.min_radius <= radius <= self.max_radius and point[2] <= self.max_height


@dataclass(frozen=True)
class Detection:
    """One block found in an image.

    Attributes:
        center_px: centre (x, y) in pixels.
        corners_px: four corners ordered top-left, top-right, bottom-right, bottom-left.
        yaw: angle of the long axis in the image, from image +x towards image +y, in
            (-pi/2, pi/2].
        area_px: contour area in square pixels.
        size_px: (long side, short side) in pixels.
    """

    center_px: Point2
    corners_px: tuple[Point2, Point2, Point2, Point2]
    yaw: float
    area_px: float
    size_px: Point2


@dataclass(frozen=True)
class Rejection:
    """A contour the detector did not accept, and why."""

    center_px: Point2
    area_px: float
    reason: str


@dataclass(frozen=True)
class ActionResult:
    """What one high-level action (a move, a gripper action, a wait) did on a manipulator.

    Attributes:
        label: the action's name in reports.
        timesteps: control timesteps it took, settling included.
        failure: why it failed, or None.
        position_error: for a move, distance (m) of the tool point from its target at the end.
        angle_error: for a move, orientation error (rad) at the end.
        width: for a gripper action, the final finger opening (m).
    """

    label: str
    timesteps: int
    failure: str | None = None
    position_error: float | None = None
    angle_error: float | None = None
    width: float | None = None

    @property
    def ok(self) -> bool:
        return self.failure is None
