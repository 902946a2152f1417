"""Pinhole cameras rendered with PyBullet's TinyRenderer: a wrist camera and fixed views.

Intrinsics are explicit (`Intrinsics`): image size, vertical field of view, clip planes; the
focal length in pixels and the camera matrix follow, with the principal point at the image
centre. The wrist camera is mounted on the tool frame (`WristMount`): an offset from the tool
point, looking along the tool's z axis (down when the gripper points down), its image "up"
along a tool axis. With the defaults and the gripper pointing down at yaw 0, image +x is world
+x and image +y is world -y, so the paper's per-axis regression plots read naturally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from assemblyrl.types import Vec3


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera's image size, vertical field of view (deg) and clip planes (m)."""

    width: int = 640
    height: int = 480
    fov_y_deg: float = 50.0
    near: float = 0.01
    far: float = 2.0

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (square pixels)."""
        return self.height / (2 * math.tan(math.radians(self.fov_y_deg) / 2))

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K (principal point at the image centre)."""
        f = self.focal_px
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1.0]])

    def projection(self) -> list[float]:
        return p.computeProjectionMatrixFOV(
            self.fov_y_deg, self.width / self.height, self.near, self.far
        )


@dataclass(frozen=True)
class WristMount:
    """Where the wrist camera sits in the tool frame (metres).

    The tool frame has z along the fingers and the fingers close along y; the camera sits
    `offset` from the tool point (9 cm up the wrist and 7 cm to the side, so the open fingers
    stay out of view), looks along tool +z, and the image's "up" is `up_axis` (tool -y).
    """

    offset: Vec3 = (0.07, 0.0, -0.09)
    up_axis: Vec3 = (0.0, -1.0, 0.0)
    #: the tool's yaw at the observation pose (rad), which turns the image on the table
    observe_yaw: float = 0.0
    #: the camera's height above the table there (m); None: the cell layout's
    observe_height: float | None = None


@dataclass(frozen=True)
class Frame:
    """A rendered image: RGB (H, W, 3, uint8) and depth in metres (H, W, float32)."""

    rgb: np.ndarray
    depth: np.ndarray


@dataclass(frozen=True)
class Lighting:
    """TinyRenderer's light: direction (towards the light), colour, and shading weights."""

    direction: Vec3 = (0.3, 0.2, 1.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.35
    specular: float = 0.05


def render(
    client,
    view: list[float],
    intrinsics: Intrinsics,
    shadows: bool = False,
    lighting: Lighting | None = None,
) -> Frame:
    """Render one frame from `view` with TinyRenderer (works without a display)."""
    light = lighting or Lighting()
    _, _, rgba, depth_buffer, _ = client.getCameraImage(
        intrinsics.width,
        intrinsics.height,
        viewMatrix=view,
        projectionMatrix=intrinsics.projection(),
        renderer=p.ER_TINY_RENDERER,
        shadow=int(shadows),
        lightDirection=list(light.direction),
        lightColor=list(light.color),
        lightAmbientCoeff=light.ambient,
        lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(intrinsics.height, intrinsics.width, 4)[..., :3]
    buffer = np.asarray(depth_buffer, dtype=np.float32).reshape(intrinsics.height, intrinsics.width)
    near, far = intrinsics.near, intrinsics.far
    depth = far * near / (far - (far - near) * buffer)
    return Frame(np.ascontiguousarray(rgb), depth)


def wrist_view(tool_position, tool_quaternion, mount: WristMount) -> list[float]:
    """View matrix of a camera mounted on the tool frame."""
    rotation = np.asarray(p.getMatrixFromQuaternion(tool_quaternion)).reshape(3, 3)
    eye = np.asarray(tool_position) + rotation @ np.asarray(mount.offset)
    forward = rotation[:, 2]
    up = rotation @ np.asarray(mount.up_axis)
    return p.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())


def project(points, view: list[float], intrinsics: Intrinsics) -> np.ndarray:
    """Pixel coordinates (x right, y down) of world points, as the renderer draws them."""
    world = np.c_[np.asarray(points, dtype=float), np.ones(len(points))]
    # PyBullet's matrices are column-major (OpenGL): transpose into row-major.
    clip = (
        world @ np.asarray(view).reshape(4, 4) @ np.asarray(intrinsics.projection()).reshape(4, 4)
    )
    ndc = clip[:, :3] / clip[:, 3:4]
    x = (ndc[:, 0] + 1) / 2 * intrinsics.width
    y = (1 - ndc[:, 1]) / 2 * intrinsics.height
    return np.c_[x, y]


def look_at_view(target: Vec3, distance: float, yaw_deg: float, pitch_deg: float) -> list[float]:
    """View matrix of a fixed camera orbiting `target` (for videos and pictures)."""
    return p.computeViewMatrixFromYawPitchRoll(target, distance, yaw_deg, pitch_deg, 0.0, 2)
