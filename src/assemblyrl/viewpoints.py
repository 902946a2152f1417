"""Where the robot looks from: the views for loose blocks and the view of a slot just filled.

Pure geometry on the wrist camera's mount and intrinsics (`assemblyrl.camera`): a view is a
tool pose, pointing down, that puts the camera where it should be.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.camera import camera_pose, down_rotation, observation_pose, view_pose
from assemblyrl.perception import SEARCH_MARGIN
from assemblyrl.structures.geometry import top_z
from assemblyrl.structures.spec import Structure
from assemblyrl.types import Pose
from assemblyrl.workcell import CellLayout

#: when it looks at a slot, the tool this far (m) above the highest block top that stands
INSPECT_CLEARANCE = 0.025


def look_views(layout: CellLayout, backend: Manipulator) -> tuple[Pose, ...]:
    """Where the robot looks for loose blocks: the observation pose over the pick area, then
    the same view moved halfway to the build area and over it (where a dropped or knocked
    block lands), each only if the ones before left blocks unseen."""
    mount = backend.mount
    height = layout.camera_height if mount.observe_height is None else mount.observe_height
    (px, py), (bx, by, _) = layout.pick_center, layout.build_origin
    centres = ((px, py), ((px + bx) / 2, (py + by) / 2), (bx, by))
    return tuple(observation_pose(c, height, mount) for c in centres)


def inspection_view(
    structure: Structure,
    layout: CellLayout,
    backend: Manipulator,
    slot_id: str,
    filled: Sequence[str],
    yaw: float,
) -> Pose:
    """The tool pose whose camera looks straight down at a slot, the tool turned by `yaw` (the
    yaw it released the block at: the wrist need not turn on the way up).

    The camera is high enough for its frame to hold the slot's block and `SEARCH_MARGIN`
    around it, and for the tool to clear the highest block top that stands by
    `INSPECT_CLEARANCE`.
    """
    camera = backend.intrinsics
    slot = structure.slot(slot_id)
    target = layout.slot_pose(slot)
    tops = [top_z(structure.slot(s)) for s in (*filled, slot_id)]
    tool_to_camera = float(-(down_rotation(yaw) @ np.asarray(backend.mount.offset))[2])
    clear = layout.build_origin[2] + max(tops) + INSPECT_CLEARANCE - tool_to_camera
    # the block's length lies along the tool's x axis: which image axis is that?
    _, axes = camera_pose(Pose(0.0, 0.0, 0.0, yaw), backend.mount)
    along_x = abs(float(axes[:, 0] @ down_rotation(yaw)[:, 0])) >= 0.5
    half = np.array(sorted(slot.block.size[:2], reverse=True)) / 2 + SEARCH_MARGIN
    if not along_x:
        half = half[::-1]
    tangents = np.array([camera.width, camera.height]) / (2 * camera.focal_px)
    see = layout.build_origin[2] + top_z(slot) + float(np.max(half / tangents))
    return view_pose((target.x, target.y), max(clear, see), yaw, backend.mount)


def recentred(view: Pose, centre: tuple[float, float], mount) -> Pose:
    """`view` moved so its camera looks down at `centre` from the same height."""
    eye, _ = camera_pose(view, mount)
    return view_pose(centre, float(eye[2]), view.yaw, mount)
