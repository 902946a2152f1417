"""Where the robot looks from: the views for loose blocks and the view of a slot just filled.

Pure geometry on the wrist camera's mount and intrinsics (`assemblyrl.camera`): a view is a
tool pose, pointing down, that puts the camera where it should be.
"""

from __future__ import annotations

import math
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
    """Where the robot looks for loose blocks: the observation pose over the pick area (views
    tiling it, where one does not hold it), then the same view moved halfway to the build
    area and over it (where a dropped or knocked block lands), each only if the ones before
    left blocks unseen."""
    mount = backend.mount
    height = layout.camera_height if mount.observe_height is None else mount.observe_height
    (bx, by, _) = layout.build_origin
    tiles = pick_tiles(layout, backend)
    px, py = layout.pick_center
    centres = (*tiles, ((px + bx) / 2, (py + by) / 2), (bx, by))
    return tuple(observation_pose(c, height, mount) for c in centres)


#: neighbouring views of a pick area too large for one overlap by this much (m): more than a
#: block's length, so a block one view cuts lies whole in the next
TILE_OVERLAP = 0.08
#: views of the pick area are laid out for loose blocks whose tops are up to this high (m: a
#: 5 cm cube), where a frame is smallest
LOOSE_TOP = 0.05


def frame_half_extents(layout: CellLayout, mount, camera, top: float) -> np.ndarray:
    """Half the size (m, along world x and y) of what the observation view's frame shows of
    the plane `top` metres above the table."""
    height = layout.camera_height if mount.observe_height is None else mount.observe_height
    _, axes = camera_pose(observation_pose(layout.pick_center, height, mount), mount)
    half_image = np.array([camera.width, camera.height]) * (height - top) / (2 * camera.focal_px)
    return np.abs(axes[:2, :2]) @ half_image


def pick_tiles(layout: CellLayout, backend: Manipulator) -> tuple[tuple[float, float], ...]:
    """Where the camera looks down from to see the whole pick area: its centre, where one
    frame holds it; else a grid of centres whose frames overlap by `TILE_OVERLAP` (at the
    height of `LOOSE_TOP`), row by row, each row the other way (a short path)."""
    half = frame_half_extents(layout, backend.mount, backend.intrinsics, LOOSE_TOP)
    spans = []
    for centre, size, reach in zip(layout.pick_center, layout.pick_size, half, strict=True):
        if size <= 2 * reach:
            spans.append([centre])
            continue
        count = 1 + math.ceil((size - 2 * reach) / (2 * reach - TILE_OVERLAP))
        spans.append(list(np.linspace(centre - size / 2 + reach, centre + size / 2 - reach, count)))
    rows = [[(float(x), float(y)) for x in spans[0]] for y in spans[1]]
    return tuple(xy for i, row in enumerate(rows) for xy in (row if i % 2 == 0 else row[::-1]))


def clearing_height(structure: Structure, layout: CellLayout, slots: Sequence[str]) -> float:
    """The tool height (m) that clears the tops of the blocks in `slots` by
    `INSPECT_CLEARANCE`: where a slot's view looks from, at the lowest, and where the retreat
    from a slot rises to in the closed loop."""
    return (
        layout.build_origin[2] + max(top_z(structure.slot(s)) for s in slots) + (INSPECT_CLEARANCE)
    )


def inspection_view(
    structure: Structure,
    layout: CellLayout,
    backend: Manipulator,
    slot_id: str,
    filled: Sequence[str],
    yaw: float,
) -> Pose:
    """The tool pose whose camera looks straight down at a slot, the tool turned by `yaw` (the
    yaw it released the block at: the wrist need not turn on the way up), or half a turn
    more where the arm cannot reach that pose.

    The camera is high enough for its frame to hold the slot's block and `SEARCH_MARGIN`
    around it, and for the tool to clear the highest block top that stands by
    `INSPECT_CLEARANCE`.
    """
    camera = backend.intrinsics
    slot = structure.slot(slot_id)
    target = layout.slot_pose(slot)
    tool_to_camera = float(-(down_rotation(yaw) @ np.asarray(backend.mount.offset))[2])
    clear = clearing_height(structure, layout, (*filled, slot_id)) - tool_to_camera
    # the block's length lies along the tool's x axis: which image axis is that?
    _, axes = camera_pose(Pose(0.0, 0.0, 0.0, yaw), backend.mount)
    along_x = abs(float(axes[:, 0] @ down_rotation(yaw)[:, 0])) >= 0.5
    half = np.array(sorted(slot.block.size[:2], reverse=True)) / 2 + SEARCH_MARGIN
    if not along_x:
        half = half[::-1]
    tangents = np.array([camera.width, camera.height]) / (2 * camera.focal_px)
    see = layout.build_origin[2] + top_z(slot) + float(np.max(half / tangents))
    # the camera sits beside the tool: turned half a turn (either way: the wrist may turn only
    # one), the tool is on the slot's other side (near the base the elbow cannot fold far
    # enough to put it on the near one)
    views = [
        view_pose((target.x, target.y), max(clear, see), yaw + turn, backend.mount)
        for turn in (0.0, math.pi, -math.pi)
    ]
    return next((view for view in views if backend.reaches(view)), views[0])


def recentred(view: Pose, centre: tuple[float, float], mount) -> Pose:
    """`view` moved so its camera looks down at `centre` from the same height."""
    eye, _ = camera_pose(view, mount)
    return view_pose(centre, float(eye[2]), view.yaw, mount)
