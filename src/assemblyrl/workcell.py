"""The cell's layout and the motion settings: plain values the pipeline and the simulator share.

Nothing here imports the simulator, so the pipeline can plan in a cell's frame, and name how
its arm moves, without PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass

from assemblyrl.errors import ConfigError
from assemblyrl.types import Pose, Slot, Vec3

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
