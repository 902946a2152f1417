"""Does the build look as the robot believes it stands? A depth image against the model.

The robot believes each placed block stands where it was last seen. From above, that belief
says how high the first surface is at every point of the table around the build: the top of
the highest block believed over it, or the table. `unlike` compares every depth reading near
the build with that height and keeps the patches where the two disagree by more than a
block's half height:

- a surface *higher* than anything believed there: a block pushed or turned out of its place
  (a covered one shows the corners that now stick out from under the blocks on it), or
  something resting on the build;
- a surface *lower* than the blocks believed there: a block that is not where it was (unless
  it lies below every block believed over it: the table under a bridge's span, seen from aside).

Near every believed edge the expected height is taken from `EDGE` around it either way (the
side faces a camera sees obliquely, the sensor's mixed pixels at a step, and the few
millimetres a block may lie off within tolerance), and the patches a block makes count only
if together they cover `MIN_AREA` of the table: stray readings are not a block. Each patch is
put down to the slot whose block it concerns (`Unlike.slot`). Pure numpy and OpenCV; this
package never imports the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from assemblyrl.types import BlockSpec, Pose

#: the expected height at a point is taken from this far (m) around it either way: more than
#: a block may lie off within the 5 mm tolerance less what its last sighting measured
EDGE = 0.004
#: a reading this far (m) above or below the expected height disagrees with it: under half the
#: thinnest block's height (15 mm), well over the sensor's noise at the build (about 1 mm)
STEP = 0.006
#: the patches a slot's block makes count if together they cover this much of the table (m²):
#: 8 x 8 mm, the four corners of a block turned 15 degrees under two others stick out by
#: about 50 mm² each ...
MIN_AREA = 64e-6
#: ... and a patch smaller than this (m², 4 x 4 mm) is no block's
MIN_PATCH = 16e-6
#: readings this far (m) beyond the build's believed footprint are looked at
AROUND = 0.03
#: a surface higher than believed is put down to a block of the level it is at, within this
#: far (m) of the patch (a block pushed 40 mm lies that far from its slot), ...
REACH = 0.05


@dataclass(frozen=True)
class Unlike:
    """A patch where the depth image and the believed build disagree.

    Attributes:
        slot: the slot whose block it concerns.
        higher: the surface is higher than believed (False: lower).
        area: how much of the table it covers (m²; those of one slot cover `MIN_AREA`).
        centre: its centre, world (x, y).
        z: its median height (m).
    """

    slot: str
    higher: bool
    area: float
    centre: tuple[float, float]
    z: float

    def describe(self) -> str:
        what = "higher" if self.higher else "lower"
        x, y = self.centre
        return (
            f"a {self.area * 1e6:.0f} mm² patch {what} than the blocks believed there, "
            f"{self.z * 1000:.0f} mm up at ({x:.3f}, {y:.3f})"
        )


def unlike(
    points: np.ndarray,
    build: Mapping[str, tuple[Pose, BlockSpec]],
    beside: Sequence[tuple[Pose, BlockSpec]] = (),
    eye_z: float = 1.0,
    focal_px: float = 1.0,
    ceiling: float = math.inf,
) -> list[Unlike]:
    """The patches of `points` (world points of a depth image, (H, W, 3), NaN where the
    sensor read nothing) that disagree with the `build` believed (slot -> the pose and size
    of its block), largest first (see the module). `beside` are other blocks believed near
    it (loose ones): part of what is expected, no slot's. A pixel covers ((eye_z - z) /
    focal_px)² of the level at height z; readings above `ceiling` (a hand, the fingers) are
    not the build's."""
    if not build:
        return []
    blocks = [*build.values(), *beside]
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    finite = np.isfinite(z)
    near = finite & _over(x, y, build.values(), AROUND) & (z < ceiling)
    highest = np.zeros(z.shape)  # the expected height at its highest within EDGE ...
    lowest = np.zeros(z.shape)  # ... and at its lowest
    floor = np.full(z.shape, np.inf)  # the lowest bottom of the blocks over a point
    for pose, spec in blocks:
        top, bottom = pose.z + spec.size[2] / 2, pose.z - spec.size[2] / 2
        inside = _over(x, y, [(pose, spec)], -EDGE)
        highest = np.where(_over(x, y, [(pose, spec)], EDGE), np.maximum(highest, top), highest)
        lowest = np.where(inside, np.maximum(lowest, top), lowest)
        floor = np.where(inside, np.minimum(floor, bottom), floor)
    with np.errstate(invalid="ignore"):
        higher = near & (z > highest + STEP)
        # lower, but under every block believed over it: the space under an overhang (a plank
        # across two pillars), seen from aside, not a block that is not there
        lower = near & (z < lowest - STEP) & ~(z < floor - STEP)
    found = []
    for mask, is_higher in ((higher, True), (lower, False)):
        opened = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        count, labels = cv2.connectedComponents(opened, connectivity=8)
        for label in range(1, count):
            patch = points[labels == label]
            pixel = ((eye_z - patch[:, 2]) / focal_px) ** 2
            area = float(pixel.sum())
            if area < MIN_PATCH:
                continue
            centre = (float(np.median(patch[:, 0])), float(np.median(patch[:, 1])))
            level = float(np.median(patch[:, 2]))
            slot = _whose(build, patch, centre, level, is_higher)
            if slot is not None:
                found.append(Unlike(slot, is_higher, area, centre, level))
    total: dict[str, float] = {}
    for u in found:
        total[u.slot] = total.get(u.slot, 0.0) + u.area
    return sorted((u for u in found if total[u.slot] >= MIN_AREA), key=lambda u: -u.area)


def _over(x, y, blocks, margin: float) -> np.ndarray:
    """Which (x, y) lie over any of `blocks`' footprints grown by `margin` (m; < 0 shrinks)."""
    mask = np.zeros(np.shape(x), bool)
    for pose, spec in blocks:
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = x - pose.x, y - pose.y
        with np.errstate(invalid="ignore"):
            mask |= (np.abs(c * dx + s * dy) <= spec.size[0] / 2 + margin) & (
                np.abs(-s * dx + c * dy) <= spec.size[1] / 2 + margin
            )
    return mask


def _whose(
    build: Mapping[str, tuple[Pose, BlockSpec]],
    patch: np.ndarray,
    centre: tuple[float, float],
    level: float,
    higher: bool,
) -> str | None:
    """The slot a patch concerns. Lower than believed: the slot of the highest block believed
    over most of it that reaches down to its level (the one not there; one whose bottom is
    higher overhangs it). Higher: the slot of the nearest block whose top is at the patch's
    level (one pushed or turned out from where it was believed), else the slot of the highest
    block it lies over (something rests on it)."""
    px, py = patch[:, 0], patch[:, 1]
    # the highest block believed over most of the patch (for a lower patch, of those that
    # reach down to it)
    under = [
        (pose.z, slot)
        for slot, (pose, spec) in build.items()
        if float(_over(px, py, [(pose, spec)], EDGE).mean()) > 0.5
        and (higher or pose.z - spec.size[2] / 2 <= level + STEP)
    ]
    highest = max(under)[1] if under else None
    if not higher:
        return highest
    level_with = [
        (math.dist(centre, pose.position[:2]), slot)
        for slot, (pose, spec) in build.items()
        if abs(pose.z + spec.size[2] / 2 - level) < spec.size[2] / 2
        and math.dist(centre, pose.position[:2]) < max(spec.size[:2]) / 2 + REACH
    ]
    return min(level_with)[1] if level_with else highest
