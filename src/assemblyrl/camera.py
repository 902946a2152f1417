"""Wrist cameras as plain values: intrinsics, the mount on the tool, frames, and their geometry.

A frame is what a wrist camera with a depth sensor gives (the Gen3's vision module has one;
PyBullet renders one): colour, and each pixel's depth along the optical axis. With the tool's
pose and the mount, a pixel and its depth give a point in the world (`back_project`); the
inverse, the tool pose that puts the camera above a point (`view_pose`), is how the robot
chooses where to look from. Pure numpy: the pipeline uses it without the simulator.

Camera axes are OpenCV's: x to the image's right, y down it, z along the view. With the
gripper pointing down at yaw 0 and the default mount, image +x is world +x and image +y is
world -y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assemblyrl.types import Pose, Vec3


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


def down_rotation(yaw: float) -> np.ndarray:
    """The tool frame (columns x, y, z in the world) of a gripper pointing down, turned by
    `yaw` about world z: z points down, x along the yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def camera_pose(tool: Pose, mount: WristMount) -> tuple[np.ndarray, np.ndarray]:
    """Where a wrist camera is, and its axes (OpenCV's, as columns), for a tool pointing down.

    Returns:
        (eye, rotation): the optical centre (3,) and the world-from-camera rotation (3, 3).
    """
    tool_frame = down_rotation(tool.yaw)
    eye = np.asarray(tool.position) + tool_frame @ np.asarray(mount.offset)
    forward = tool_frame[:, 2]
    up = tool_frame @ np.asarray(mount.up_axis)
    right = np.cross(forward, up)
    return eye, np.column_stack([right, -up, forward])


def view_pose(point: tuple[float, float], camera_z: float, yaw: float, mount: WristMount) -> Pose:
    """The tool pose, pointing down and turned by `yaw`, that puts the camera's optical
    centre straight above `point` (x, y) at height `camera_z`."""
    offset = down_rotation(yaw) @ np.asarray(mount.offset)
    return Pose(point[0] - offset[0], point[1] - offset[1], camera_z - offset[2], yaw)


def observation_pose(pick_center: tuple[float, float], height: float, mount: WristMount) -> Pose:
    """The tool pose from which the camera looks straight down at the pick area's centre
    from `height`, the tool turned by the mount's `observe_yaw`."""
    return view_pose(pick_center, height, mount.observe_yaw, mount)


def frame_outline(
    intrinsics: Intrinsics, eye: np.ndarray, rotation: np.ndarray, z: float
) -> np.ndarray:
    """Where the image's four corners fall on the level plane at height `z`: (4, 2) world
    x, y, in order round the frame (the camera looking down at it)."""
    f = intrinsics.focal_px
    half = np.array([intrinsics.width, intrinsics.height]) / (2 * f)
    corners = []
    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        ray = rotation @ np.array([sx * half[0], sy * half[1], 1.0])
        corners.append((np.asarray(eye) + ray * (z - eye[2]) / ray[2])[:2])
    return np.array(corners)


def back_project(
    depth: np.ndarray, intrinsics: Intrinsics, eye: np.ndarray, rotation: np.ndarray
) -> np.ndarray:
    """World points (H, W, 3) of every pixel of a depth image (pixel centres).

    Args:
        depth: (H, W) distance along the optical axis (m), as `Frame.depth`.
        intrinsics: the camera's.
        eye, rotation: its pose (`camera_pose`).
    """
    height, width = depth.shape
    f = intrinsics.focal_px
    u = (np.arange(width) + 0.5 - width / 2) / f
    v = (np.arange(height) + 0.5 - height / 2) / f
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((height, 1))), axis=-1)
    return eye + (rays * depth[..., None]) @ rotation.T
