"""The cell's layout and the motion settings: plain values the pipeline and the simulator share.

Nothing here imports the simulator, so the pipeline can plan in a cell's frame, and name how
its arm moves, without PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assemblyrl.errors import ConfigError
from assemblyrl.structures import geometry
from assemblyrl.structures.spec import Structure
from assemblyrl.types import Pose, Reach, Slot, Vec3

#: the slowest speed scale an arm may be run at (a hundredth of its limits)
MIN_SPEED_SCALE = 0.01


@dataclass(frozen=True)
class CellLayout:
    """Where things are on the table (world frame, metres; the table top is z = 0).

    Attributes:
        pick_center: centre of the area where loose blocks start.
        pick_size: its size along x and y.
        build_origin: origin of the structure's build frame.
        clearance: free space kept around each loose block for the fingers.
        camera_height: height of the wrist camera above the table when the arm looks at the
            pick area (0.40 m shows about 0.50 x 0.37 m at the default intrinsics).
    """

    pick_center: tuple[float, float] = (-0.2, -0.2)
    pick_size: tuple[float, float] = (0.36, 0.27)
    build_origin: Vec3 = (-0.2, 0.15, 0.0)
    clearance: float = 0.025
    camera_height: float = 0.40

    def slot_pose(self, slot: Slot) -> Pose:
        """World pose of a slot's block centre."""
        x, y, z = (a + b for a, b in zip(slot.position, self.build_origin, strict=True))
        return Pose(x, y, z, slot.yaw)


#: motion profile name -> what it does (see `MotionConfig`)
PROFILES = {
    "optimal": "time-optimal, jerk-limited trajectories within the arm's limits, blended",
    "constant": "straight lines at a constant speed, stopping at every waypoint (as before)",
}


@dataclass(frozen=True)
class MotionConfig:
    """How the arm moves.

    Attributes:
        profile: a name in `PROFILES`.
        speed_scale: every limit (joint and Cartesian speeds, accelerations, jerks, the
            fingers' speed) is multiplied by this, from `MIN_SPEED_SCALE` (0.01) to 1, as a
            lab runs a real arm at a fraction of its maximum.
    """

    profile: str = "optimal"
    speed_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ConfigError(
                f"unknown motion profile {self.profile!r}; choose one of: {', '.join(PROFILES)}"
            )
        scale = self.speed_scale
        number = isinstance(scale, int | float) and not isinstance(scale, bool)
        if not number or not MIN_SPEED_SCALE <= scale <= 1:
            raise ConfigError(
                f"the speed scale must be a number from {MIN_SPEED_SCALE} to 1, got {scale!r}"
            )


#: the fingers need this much room (m) between the pick area and the structure's footprint
BUILD_MARGIN = 0.05


def pick_area(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """A pick area written as `CX,CY,SX,SY` (metres: its centre and its size along x and y).

    Raises:
        ConfigError: not four numbers, or a size that is not positive.
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        cx, cy, sx, sy = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(
            f"--pick-area must be CX,CY,SX,SY in metres (e.g. -0.2,-0.2,0.36,0.27), got {text!r}"
        ) from None
    if not all(math.isfinite(v) for v in (cx, cy, sx, sy)) or sx <= 0 or sy <= 0:
        raise ConfigError(f"--pick-area needs finite numbers and a positive size, got {text!r}")
    return (cx, cy), (sx, sy)


def with_pick_area(text: str | None) -> CellLayout:
    """The default layout with the pick area `text` names (`pick_area`; None: its own).

    Raises:
        ConfigError: as `pick_area`.
    """
    if text is None:
        return CellLayout()
    centre, size = pick_area(text)
    return CellLayout(pick_center=centre, pick_size=size)


def check_pick_area(layout: CellLayout, reach: Reach, structure: Structure) -> None:
    """Refuse a pick area the arm cannot serve: every place a block's centre can lie in it
    must be within the arm's reach, and the area must keep `BUILD_MARGIN` from the
    structure's footprint.

    Raises:
        ConfigError: naming the corner out of reach or the overlap.
    """
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    blocks = {s.block for s in structure.slots}
    # a block's centre stays half its width (and half the clearance) inside the area
    inset = min(min(b.size[:2]) for b in blocks) / 2 + layout.clearance / 2
    longest = max(max(b.size[:2]) for b in blocks) + layout.clearance
    area = f"the {sx:.2f} x {sy:.2f} m pick area at ({cx:.2f}, {cy:.2f})"
    if min(sx, sy) < longest:
        raise ConfigError(f"{area} is narrower than a block ({longest * 1000:.0f} mm with room)")
    lo = np.array([cx - sx / 2 + inset, cy - sy / 2 + inset])
    hi = np.array([cx + sx / 2 - inset, cy + sy / 2 - inset])
    base = np.asarray(reach.base[:2])
    nearest = np.clip(base, lo, hi)
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    farthest = corners[np.argmax(np.linalg.norm(corners - base, axis=1))]
    ring = f"the arm reaches {reach.min_radius:.2f} to {reach.max_radius:.2f} m from its base"
    if np.linalg.norm(farthest - base) > reach.max_radius:
        far = np.linalg.norm(farthest - base)
        raise ConfigError(
            f"{area} is out of reach: a block at ({farthest[0]:.2f}, {farthest[1]:.2f}) would "
            f"be {far:.2f} m from the arm's base; {ring}"
        )
    if np.linalg.norm(nearest - base) < reach.min_radius:
        near = np.linalg.norm(nearest - base)
        raise ConfigError(
            f"{area} comes too near the arm: a block at ({nearest[0]:.2f}, {nearest[1]:.2f}) "
            f"would be {near:.2f} m from its base; {ring}"
        )
    corners = np.vstack([geometry.footprint(s) for s in structure.slots])
    build_lo = corners.min(axis=0) + np.asarray(layout.build_origin[:2]) - BUILD_MARGIN
    build_hi = corners.max(axis=0) + np.asarray(layout.build_origin[:2]) + BUILD_MARGIN
    pick_lo, pick_hi = np.array([cx - sx / 2, cy - sy / 2]), np.array([cx + sx / 2, cy + sy / 2])
    if np.all(pick_lo < build_hi) and np.all(build_lo < pick_hi):
        raise ConfigError(
            f"{area} overlaps the build area of {structure.name} (from ({build_lo[0]:.2f}, "
            f"{build_lo[1]:.2f}) to ({build_hi[0]:.2f}, {build_hi[1]:.2f}) m, with "
            f"{BUILD_MARGIN * 1000:.0f} mm for the fingers)"
        )
