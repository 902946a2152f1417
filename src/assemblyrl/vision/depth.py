"""What a depth image adds to detection: each block's top face, its size, and its tilt.

A camera looking down sees a tall block's side faces as well as its top, so the outline the
colour image gives is larger than the block and its centre leans away from the image centre.
The top face is the nearest surface inside the outline: `top_face` keeps the pixels within a
few millimetres of the nearest depth there, and measures the rectangle they make.

`find_top` is the check of a placed block: among the world points of a depth image (see
`assemblyrl.camera.back_project`), those at the height where the block's top face should be,
near its slot and outside the faces of blocks known to stand beside it, make the face
(`face_points`); a rectangle fitted to it gives the block's centre and yaw, and a plane fitted
to it its tilt (`measure_top`). Where the frame's edge cuts the face (a glance from beside the
slot), `fit_cut_top` finds the block's known rectangle that best explains the part shown.
Pure numpy and OpenCV; this package never imports the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from assemblyrl.types import BlockSpec, Detection, Pose
from assemblyrl.vision.corners import CORNER_RULES

#: the top face is the shallowest band this deep (m) that holds `TOP_SHARE` of an outline's
#: pixels, then the pixels within this depth of that band's median
FACE_DEPTH = 0.004
#: the outline is grown by this many pixels before looking for the face (its edge pixels mix
#: the block and the table)
OUTLINE_GROWTH_PX = 2
#: the top face holds at least this share of the pixels inside the grown outline
TOP_SHARE = 0.2


def top_face(detection: Detection, depth: np.ndarray) -> tuple[Detection, float] | None:
    """The top face of a detected block, and its depth (m); None if too few pixels show it.

    Args:
        detection: a block the colour image showed.
        depth: the frame's depth image (m along the optical axis).
    """
    mask = np.zeros(depth.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(np.asarray(detection.corners_px)).astype(np.int32), 1)
    kernel = np.ones((2 * OUTLINE_GROWTH_PX + 1,) * 2, np.uint8)
    # a pixel without a reading (NaN) is no face's
    inside = cv2.dilate(mask, kernel).astype(bool) & np.isfinite(depth)
    if inside.sum() < 10:
        return None
    # the shallowest band `FACE_DEPTH` deep that holds `TOP_SHARE` of the pixels: a sliver of
    # a taller neighbour inside the grown outline is not the face, nor is a stray pixel
    values = np.sort(depth[inside])
    share = np.searchsorted(values, values + FACE_DEPTH, side="right") - np.arange(values.size)
    enough = share >= TOP_SHARE * values.size
    # none (a tilted face spreads over depths): the densest band
    first = int(np.argmax(enough)) if enough.any() else int(np.argmax(share))
    top = float(values[first])
    band = inside & (depth >= top) & (depth <= top + FACE_DEPTH)
    # a stereo sensor's readings of one face scatter over a few millimetres (the Gen3's, half
    # a metre up: 530-540 mm in 1 mm steps), so a band from the shallowest reading holds half
    # the face's pixels, strewn: the face is what lies within `FACE_DEPTH` of that band's
    # median, its holes (a pixel read deeper, or not at all) closed
    level = float(np.median(depth[band]))
    with np.errstate(invalid="ignore"):
        near = inside & (np.abs(depth - level) <= FACE_DEPTH)
    # (closed, it may reach past the block's edge: kept within a pixel of the outline)
    square = np.ones((3, 3), np.uint8)
    face = cv2.morphologyEx(near.astype(np.uint8), cv2.MORPH_CLOSE, square) & cv2.dilate(
        mask, square
    )
    contours, _ = cv2.findContours(face, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    contour = max(contours, key=cv2.contourArea)
    area = float(cv2.contourArea(contour))
    if area < 10:
        return None
    polygon = cv2.approxPolyDP(contour, 0.04 * cv2.arcLength(contour, True), True)
    moments = cv2.moments(face, binaryImage=True)
    centroid = (moments["m10"] / moments["m00"] + 0.5, moments["m01"] / moments["m00"] + 0.5)
    geom = CORNER_RULES["min_area_rect"](contour, polygon, centroid)
    face_detection = Detection(geom.center, geom.corners, geom.yaw, area, geom.size)
    return face_detection, float(np.median(depth[near]))


def nearest_spec(
    measured: tuple[float, float, float], specs: Sequence[BlockSpec], tolerance: float
) -> BlockSpec | None:
    """The block size a measured top face belongs to, or None if it fits none.

    Args:
        measured: the face's (long side, short side) and its height above the table (m).
        specs: the block sizes that may be seen.
        tolerance: how far (m) each side may be off.

    A size fits if both sides are within `tolerance` and the face is at least the block's
    height up (it may rest on something). Of the sizes that fit, one whose height is the
    face's (a block on the table) wins, then the closest footprint.
    """
    long_side, short_side, top = measured
    best, rank = None, (math.inf, math.inf)
    for spec in dict.fromkeys(specs):
        length, width = sorted(spec.size[:2], reverse=True)
        gap = max(abs(long_side - length), abs(short_side - width))
        if gap > tolerance or top < spec.size[2] - tolerance:
            continue
        candidate = (0.0 if abs(top - spec.size[2]) <= tolerance else 1.0, gap)
        if candidate < rank:
            best, rank = spec, candidate
    return best


def lying_spec(
    measured: tuple[float, float, float], specs: Sequence[BlockSpec], tolerance: float
) -> BlockSpec | None:
    """The block size a face belongs to if the block lies on its side (its long side and its
    height seen from above, its width standing up), on the table or on something (a block
    fallen onto the build), or None."""
    long_side, short_side, top = measured
    for spec in dict.fromkeys(specs):
        length, width, height = spec.size
        if length == width or width <= height:
            continue  # a cube, or a block whose side is no narrower than its face
        fits = abs(long_side - length) <= tolerance and abs(short_side - height) <= tolerance
        if fits and top >= width - tolerance:
            return spec
    return None


def read_face(
    measured: tuple[float, float, float], specs: Sequence[BlockSpec], tolerance: float
) -> tuple[BlockSpec | None, bool]:
    """The block size a top face belongs to and whether the block lies on its side.

    A face may fit both readings: a 75 x 25 x 15 mm block on its side, seen a little
    obliquely, shows a 75 x 18 mm face 25 mm up, which is also a flat block's face lifted
    10 mm by something under it. A flat block on the table wins; then one on its side on
    the table, unless the face is nearer the height of a flat block lying on another block
    (a face 28 mm up is a 15 mm block's on a 15 mm block, not a 25 mm wide one's on its
    side); then the flat reading (`nearest_spec`), then the one on its side (`lying_spec`).
    """
    flat = nearest_spec(measured, specs, tolerance)
    lying = lying_spec(measured, specs, tolerance)
    top = measured[2]
    if flat is not None and abs(top - flat.size[2]) <= tolerance:
        return flat, False
    if lying is not None and abs(top - lying.size[1]) <= tolerance:
        stacked = [flat.size[2] + s.size[2] for s in specs] if flat is not None else []
        if all(abs(top - lying.size[1]) < abs(top - h) for h in stacked):
            return lying, True
    if flat is not None:
        return flat, False
    return lying, lying is not None


@dataclass(frozen=True)
class TopEstimate:
    """A block's top face as the depth image shows it.

    Attributes:
        pose: the block's centre (the face's centre, half the block's height down) and yaw.
        tilt: the face's angle from the horizontal (rad), from a plane fitted to it.
        footprint: the face's (long, short) sides (m); shorter than the block's where part
            of the face is tilted out of the height band or hidden.
        points: how many pixels made the face.
        cut: whether the face reaches the frame's edge (more of it may lie beyond: its centre
            and sides are not to be trusted).
    """

    pose: Pose
    tilt: float
    footprint: tuple[float, float]
    points: int
    cut: bool = False


#: a face this close (px) to the frame's edge may go on beyond it
EDGE_PX = 2


class FaceFound(NamedTuple):
    """A face `face_points` found: its world points (N, 3), whether the frame's edge cuts
    it, and how many pixels it spans (its readings and the sensor's holes among them)."""

    points: np.ndarray
    cut: bool
    extent: int


def find_top(
    points: np.ndarray,
    target: Pose,
    spec: BlockSpec,
    search_margin: float,
    beside: Sequence[tuple[Pose, BlockSpec]] = (),
    min_points: int = 30,
) -> TopEstimate | None:
    """The top face of the block that should stand at `target`, in a depth image's points.

    Args:
        points: (H, W, 3) world points of the image's pixels.
        target: where the block's centre should be.
        spec: its size.
        search_margin: how far beyond the target's footprint (m) its face may reach (a
            block pushed by that much, or turned, is still found).
        beside: blocks believed to stand near it (pose, size), whose faces are left out.
        min_points: fewer face pixels than this are no face.
    """
    found = face_points(points, target, spec, search_margin, beside, min_points)
    return None if found is None else measure_top(found.points, found.cut, spec)


def measure_top(face: np.ndarray, cut: bool, spec: BlockSpec) -> TopEstimate:
    """The rectangle and plane of a face's world points (N, 3) (`face_points`)."""
    (cx, cy), (a, b), angle = cv2.minAreaRect((face[:, :2] * 1000).astype(np.float32))
    yaw = math.radians(angle) if a >= b else math.radians(angle + 90.0)
    tilt, z = _plane(face, cx / 1000, cy / 1000)
    centre = Pose(cx / 1000, cy / 1000, z - spec.size[2] / 2 * math.cos(tilt), yaw)
    return TopEstimate(centre, tilt, (max(a, b) / 1000, min(a, b) / 1000), len(face), cut)


def face_points(
    points: np.ndarray,
    target: Pose,
    spec: BlockSpec,
    search_margin: float,
    beside: Sequence[tuple[Pose, BlockSpec]] = (),
    min_points: int = 30,
) -> FaceFound | None:
    """The face `find_top` measures (see `FaceFound`); None if there is no such face.
    Pixels without a reading (NaN) are no face's, nor their holes' edges."""
    top = target.z + spec.size[2] / 2
    c, s = math.cos(target.yaw), math.sin(target.yaw)
    dx, dy = points[..., 0] - target.x, points[..., 1] - target.y
    near = (np.abs(c * dx + s * dy) <= spec.size[0] / 2 + search_margin) & (
        np.abs(-s * dx + c * dy) <= spec.size[1] / 2 + search_margin
    )
    # the band takes a face tilted by the tolerance and more, and no layer above or below
    band = np.abs(points[..., 2] - top) < 0.45 * spec.size[2]
    mask = near & band
    mask &= ~covered(points, beside, margin=0.0015)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    if count < 2:
        return None
    label = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    own = labels == label
    face = points[own]
    if len(face) < min_points:
        return None
    # the holes a depth sensor leaves in it (a pixel or two wide, no reading) closed
    missing = ~np.isfinite(points[..., 2])
    closed = cv2.morphologyEx(own.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    extent = int((own | (closed.astype(bool) & missing)).sum())
    left, top_px, width, height = stats[label, :4]
    rows, cols = mask.shape
    cut = bool(
        min(left, top_px) <= EDGE_PX
        or left + width >= cols - EDGE_PX
        or top_px + height >= rows - EDGE_PX
    )
    return FaceFound(face, cut, extent)


def hidden_share(
    points: np.ndarray,
    target: Pose,
    spec: BlockSpec,
    beside: Sequence[tuple[Pose, BlockSpec]] = (),
    face: np.ndarray | None = None,
) -> float:
    """How much of the footprint of a block at `target` the camera sees something resting
    above its top on (a block that fell onto it), not on any of the `beside` blocks: 0 to 1.

    Above its top is more than `HIDDEN_ABOVE` over the plane fitted to its `face` points
    (`face_points`), so a block that tilts, its far end propped up, does not hide itself; with
    no face, over the level of the slot's top.
    """
    top = target.z + spec.size[2] / 2
    c, s = math.cos(target.yaw), math.sin(target.yaw)
    dx, dy = points[..., 0] - target.x, points[..., 1] - target.y
    # every point over the footprint, whatever its height
    over = (np.abs(c * dx + s * dy) <= spec.size[0] / 2) & (
        np.abs(-s * dx + c * dy) <= spec.size[1] / 2
    )
    if face is not None and len(face) >= 3:
        design = np.c_[face[:, 0], face[:, 1], np.ones(len(face))]
        (a, b, z0), *_ = np.linalg.lstsq(design, face[:, 2], rcond=None)
        level = a * points[..., 0] + b * points[..., 1] + z0
    else:
        level = np.full(points.shape[:-1], top)
    above = over & (points[..., 2] - level > HIDDEN_ABOVE)
    above &= ~covered(points, beside, margin=0.0015)
    total = int(over.sum())
    return float(above.sum()) / total if total else 0.0


#: a point more than this (m) over a placed block's own top is on something resting on it
#: (a block lying on it is a block height, 15 mm or more, over it)
HIDDEN_ABOVE = 0.008


def _plane(face: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """The tilt (rad) of the plane fitted to `face`, and its height at (x, y)."""
    design = np.c_[face[:, 0] - x, face[:, 1] - y, np.ones(len(face))]
    (slope_x, slope_y, z), *_ = np.linalg.lstsq(design, face[:, 2], rcond=None)
    return math.atan(math.hypot(slope_x, slope_y)), float(z)


#: `fit_cut_top` looks for the block's centre this far (m) from its slot and its yaw this far
#: (rad) from the slot's: one further off is for a full view to find
CUT_SEARCH = 0.016
CUT_TURN = math.radians(14.0)
#: ... and trusts its rectangle where it explains the face this well (intersection over union
#: of the seen face and the rectangle's part in the frame) ...
CUT_IOU = 0.97
#: ... and a whole short side lies this far (m) inside the frame (it fixes the block along
#: its length)
CUT_END_INSIDE = 0.003
#: the face's points within this (m) of its median height are its level top
CUT_BAND = 0.002
#: at most this many of the face's points are scored (taken at random, seeded)
CUT_POINTS = 1500
#: the fit is refined from this many of the best coarse rectangles, its window moved on at
#: most this many times while the best lies on its edge
CUT_STARTS = 3
CUT_MOVES = 4


def fit_cut_top(
    face: np.ndarray,
    frame: np.ndarray,
    pixel_area: float,
    target: Pose,
    spec: BlockSpec,
    extent: int | None = None,
) -> TopEstimate | None:
    """The pose of a block whose top face the frame's edge cuts, from the part it shows.

    The block's face is a known rectangle: of those near `target` (within `CUT_SEARCH` and
    `CUT_TURN`), the one whose part inside the frame best matches the face seen is the
    block. It is trusted only where it explains the face (`CUT_IOU`) and one of its short
    sides lies whole inside the frame, which fixes where it is along its length.

    Args:
        face: world points (N, 3) of the face seen (`face_points`).
        frame: the frame's outline on the face's plane (4, 2: world x, y, in order).
        pixel_area: how much of that plane one pixel shows (m^2).
        target: where the block should be.
        spec: its size.
        extent: the pixels the face spans, its readings and the holes between them
            (`FaceFound.extent`); None: one reading a pixel.
    """
    # the level face alone: the band `face_points` keeps holds the top of the side facing the
    # camera too, which would count as face
    everything = len(face)
    face = face[np.abs(face[:, 2] - np.median(face[:, 2])) < CUT_BAND]
    if len(face) < 30:
        return None
    # an even sample at random (a stride through the rows would take whole columns only)
    rng = np.random.default_rng(0)
    taken = face[rng.choice(len(face), min(len(face), CUT_POINTS), replace=False)]
    xy = taken[:, :2]
    # a level plane's pixels are all the same size; the readings a depth sensor missed
    # inside the face (`extent`) are face all the same
    visible_area = len(face) * pixel_area * (1.0 if extent is None else extent / everything)
    half = np.array([max(spec.size[:2]), min(spec.size[:2])]) / 2
    frame32 = frame.astype(np.float32)

    def score(candidates: np.ndarray) -> np.ndarray:
        """Intersection over union of the face and each (x, y, yaw) rectangle's part in the
        frame."""
        x, y, yaw = candidates.T
        c, s = np.cos(yaw), np.sin(yaw)
        dx = xy[:, 0][:, None] - x[None, :]
        dy = xy[:, 1][:, None] - y[None, :]
        inside = (np.abs(c * dx + s * dy) <= half[0]) & (np.abs(-s * dx + c * dy) <= half[1])
        in_frame = np.array(
            [
                cv2.intersectConvexConvex(_corners(*k, half).astype(np.float32), frame32)[0]
                for k in candidates
            ]
        )
        overlap = np.minimum(inside.mean(axis=0) * visible_area, np.minimum(visible_area, in_frame))
        union = visible_area + in_frame - overlap
        return np.where(union > 0, overlap / np.maximum(union, 1e-12), 0.0)

    def grid(x, y, yaw, step, turn_step, reach, turn_reach) -> np.ndarray:
        offsets = np.arange(-reach, reach + 1e-9, step)
        turns = np.arange(-turn_reach, turn_reach + 1e-9, turn_step)
        return np.array([(x + a, y + b, yaw + t) for a in offsets for b in offsets for t in turns])

    coarse = grid(target.x, target.y, target.yaw, 0.004, math.radians(3.5), CUT_SEARCH, CUT_TURN)
    scores = score(coarse)
    best, best_score = None, -1.0
    # refined from the best few coarse ones, the window moved on while the best lies on its
    # edge (a coarse grid can be the wrong side of a ridge)
    for start in coarse[np.argsort(scores)[::-1][:CUT_STARTS]]:
        here = start
        for _ in range(CUT_MOVES):
            fine = grid(*here, 0.0005, math.radians(0.5), 0.002, math.radians(1.5))
            fine_scores = score(fine)
            i = int(np.argmax(fine_scores))
            on_edge = not (
                np.all(np.abs(fine[i, :2] - here[:2]) < 0.002 - 1e-6)
                and abs(fine[i, 2] - here[2]) < math.radians(1.5) - 1e-6
            )
            here = fine[i]
            if fine_scores[i] > best_score:
                best, best_score = fine[i], float(fine_scores[i])
            if not on_edge:
                break
    x, y, yaw = (float(v) for v in best)
    off = math.hypot(x - target.x, y - target.y)
    turn = abs(math.remainder(yaw - target.yaw, math.pi))
    if best_score < CUT_IOU or off > CUT_SEARCH or turn > CUT_TURN:
        return None
    if not _end_inside(x, y, yaw, half, frame):
        return None
    tilt, z = _plane(face, x, y)
    centre = Pose(x, y, z - spec.size[2] / 2 * math.cos(tilt), yaw)
    return TopEstimate(centre, tilt, (float(2 * half[0]), float(2 * half[1])), len(face))


def _corners(x: float, y: float, yaw: float, half: np.ndarray) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    along, across = np.array([c, s]) * half[0], np.array([-s, c]) * half[1]
    centre = np.array([x, y])
    return np.array(
        [centre + along + across, centre - along + across, centre - along - across,
         centre + along - across]
    )  # fmt: skip


def _end_inside(x: float, y: float, yaw: float, half: np.ndarray, frame: np.ndarray) -> bool:
    """Whether one short side of the rectangle lies whole inside the frame, inset a little."""
    corners = _corners(x, y, yaw, half)
    contour = frame.astype(np.float32).reshape(-1, 1, 2)

    def inside(point) -> bool:
        distance = cv2.pointPolygonTest(contour, (float(point[0]), float(point[1])), True)
        return distance >= CUT_END_INSIDE

    ends = ((corners[0], corners[3]), (corners[1], corners[2]))
    return any(inside(a) and inside(b) for a, b in ends)


def covered(
    points: np.ndarray, blocks: Sequence[tuple[Pose, BlockSpec]], margin: float
) -> np.ndarray:
    """Which points lie on or in any of `blocks` (pose, size), each grown by `margin`."""
    mask = np.zeros(points.shape[:-1], bool)
    for pose, spec in blocks:
        mask |= _inside(points, pose, spec, margin)
    return mask


def _inside(points: np.ndarray, pose: Pose, spec: BlockSpec, margin: float) -> np.ndarray:
    """Which points lie over a block's footprint (grown by `margin`) within its height."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = points[..., 0] - pose.x, points[..., 1] - pose.y
    along, across = c * dx + s * dy, -s * dx + c * dy
    length, width, height = spec.size
    return (
        (np.abs(along) <= length / 2 + margin)
        & (np.abs(across) <= width / 2 + margin)
        & (np.abs(points[..., 2] - pose.z) <= height / 2 + margin)
    )


def split_by_height(
    outline: Sequence[tuple[float, float]],
    depth: np.ndarray,
    camera_z: float,
    heights: Sequence[float],
    min_area_px: float,
    faces: Sequence[tuple[float, float, float]] = (),
    focal_px: float = 0.0,
) -> list[Detection]:
    """Blocks of different heights that the colour image merged into one blob, told apart
    by the depth image: within the blob, the pixels whose height above the table is one
    block height's (within `FACE_DEPTH`) make that block's top face. Where those pixels are
    not one rectangle (blocks of one height touching), they are told apart by the blocks'
    known `faces` as `split_by_shape` does, if given.

    Args:
        outline: the merged blob's outline (pixels).
        depth: the frame's depth (m).
        camera_z: the camera's height above the table (m), looking straight down.
        heights: the block heights that may be there (m).
        min_area_px: smaller faces are left out.
        faces: the block faces that may be there: (length, width, height) in metres.
        focal_px: the camera's focal length in pixels (with `faces`).
    """
    mask = np.zeros(depth.shape, np.uint8)
    cv2.fillPoly(mask, [np.round(np.asarray(outline)).astype(np.int32)], 1)
    height = camera_z - depth
    found = []
    for h in sorted(set(heights)):
        face = (mask.astype(bool) & (np.abs(height - h) < FACE_DEPTH)).astype(np.uint8)
        contours, _ = cv2.findContours(face, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for contour in contours:
            area = float(cv2.contourArea(contour))
            if area < min_area_px:
                continue
            polygon = cv2.approxPolyDP(contour, 0.04 * cv2.arcLength(contour, True), True)
            geom = CORNER_RULES["min_area_rect"](contour, polygon, None)
            _, (side_a, side_b), _ = cv2.minAreaRect(contour)
            if area >= 0.85 * side_a * side_b or (
                area >= PARTIAL_FILL * side_a * side_b
                and _one_face(
                    (side_a, side_b),
                    [f for f in faces if abs(f[2] - h) < FACE_DEPTH] or faces,
                    focal_px / (camera_z - h),
                )
            ):  # a rectangle, or one block's face with a bite out of it (hidden or painted):
                # its minimum-area rectangle is the face
                found.append(Detection(geom.center, geom.corners, geom.yaw, area, geom.size))
                continue
            # not a rectangle: blocks of one height touching, told apart by their shape
            part = np.zeros(face.shape, np.uint8)
            cv2.drawContours(part, [contour], -1, 1, -1)
            part = part.astype(bool) & face.astype(bool)
            scale = focal_px / (camera_z - h) if focal_px > 0 else 0.0
            # the faces of blocks whose top is at h, or any (resting on another)
            level = [f for f in faces if abs(f[2] - h) < FACE_DEPTH] or list(faces)
            for length, width, _ in dict.fromkeys(level):
                half = np.array([length, width]) * scale / 2
                split = _fit_rectangles(part, half, _most(part, half))
                if split:
                    found += split
                    break
    return found


#: a face at one height whose minimum-area rectangle is one block's face (within
#: `FACE_SIZE_TOLERANCE`) is that block where the face fills this much of the rectangle
PARTIAL_FILL = 0.7
FACE_SIZE_TOLERANCE = 0.12


def _one_face(sides_px, faces, scale: float) -> bool:
    """Whether a rectangle of `sides_px` (pixels, at `scale` pixels per metre) is the size of
    one of `faces`' (length, width) within `FACE_SIZE_TOLERANCE`."""
    if scale <= 0:
        return False
    long_side, short_side = sorted(sides_px, reverse=True)
    return any(
        abs(long_side / (length * scale) - 1) <= FACE_SIZE_TOLERANCE
        and abs(short_side / (width * scale) - 1) <= FACE_SIZE_TOLERANCE
        for length, width, _ in faces
    )


def _most(face: np.ndarray, half: np.ndarray) -> int:
    """How many blocks of half sides `half` (pixels) a face's pixels could hold, and one."""
    return int(face.sum() / (4 * half[0] * half[1])) + 1


#: `split_by_shape` accepts a block's rectangle where the blob covers this much of what the
#: depth sensor read of it (a stereo sensor reads nothing on many pixels along the edges
#: where blocks meet: those count neither way), ...
SPLIT_COVERAGE = 0.9
#: ... and it read at least this much of it (a rectangle over a hole in the depth is none)
SPLIT_READ = 0.75
#: ... and gives up where more than this fraction of a block's face is left unexplained
SPLIT_LEFTOVER = 0.25
SPLIT_ANGLE_STEP = 4  # degrees between the angles tried first
SPLIT_ANGLES = np.radians(np.arange(0.0, 180.0, SPLIT_ANGLE_STEP))
SPLIT_GRID_PX = 4  # candidate centres on this grid first
SPLIT_RING_PX = 3  # the band around a rectangle that should hold none of the blob
SPLIT_MOVES = 4  # the fine search moves on this often while its best lies on its edge


def split_by_shape(
    outline: Sequence[tuple[float, float]],
    depth: np.ndarray,
    camera_z: float,
    faces: Sequence[tuple[float, float, float]],
    focal_px: float,
    most: int | None = None,
    whole: bool = True,
) -> list[Detection]:
    """Blocks of one height that touch, merged into one blob in colour and in depth, told
    apart by their known shape: the rectangle of a block's face that the blob's top pixels
    cover best is one block; its pixels are taken away and the rest is split again. Nothing
    is returned unless the rectangles explain the whole blob (what is left is under
    `SPLIT_LEFTOVER` of a face), or, with `whole` False, the blocks it does hold whole (a
    loose block against something no face explains: a sliver of a placed block the painting
    out left, a heap; picked out, the rest is looked at again).

    Args:
        outline: the merged blob's outline (pixels).
        depth: the frame's depth (m along the optical axis, the camera looking straight down).
        camera_z: the camera's height above the table (m).
        faces: the block faces that may be there: (length, width, height) in metres.
        focal_px: the camera's focal length in pixels.
        most: at most this many blocks in one blob (None: as many as its area holds, and one).
    """
    mask = np.zeros(depth.shape, np.uint8)
    cv2.fillPoly(mask, [np.round(np.asarray(outline)).astype(np.int32)], 1)
    height = camera_z - depth
    unread = mask.astype(bool) & np.isnan(depth)
    for length, width, h in dict.fromkeys(faces):
        face = mask.astype(bool) & (np.abs(height - h) < FACE_DEPTH)
        scale = focal_px / (camera_z - h)  # pixels per metre at the face's depth
        half = np.array([length, width]) * scale / 2
        count = _most(face, half) if most is None else most
        found = _fit_rectangles(face, half, count, whole, unread)
        if found:
            return found
    return []


def _fit_rectangles(
    face: np.ndarray,
    half: np.ndarray,
    most: int,
    whole: bool = True,
    unread: np.ndarray | None = None,
) -> list[Detection]:
    """Block rectangles (half sides `half`, pixels) fitted one by one to the `face` pixels,
    best first (see `split_by_shape`); `unread`: the pixels the depth sensor read nothing
    on, which count neither for nor against a rectangle."""
    rect_area = 4 * half[0] * half[1]
    left = face.copy()
    found = []
    ys, xs = np.nonzero(unread) if unread is not None else ((), ())
    blind_points = np.stack([xs, ys], axis=1).astype(float) if len(xs) else np.zeros((0, 2))
    while left.sum() > SPLIT_LEFTOVER * rect_area and len(found) < most:
        ys, xs = np.nonzero(left)
        points = np.stack([xs, ys], axis=1).astype(float)
        inside = cv2.distanceTransform(left.astype(np.uint8), cv2.DIST_L2, 3)
        cy, cx = np.nonzero(inside >= 0.8 * half[1])
        keep = (cx % SPLIT_GRID_PX == 0) & (cy % SPLIT_GRID_PX == 0)
        centres = np.stack([cx[keep], cy[keep]], axis=1).astype(float)
        if len(centres) == 0:
            break
        # coarse (every other pixel, a grid of centres, every few degrees), then fine around
        # the best
        sparse = (xs % 2 == 0) & (ys % 2 == 0)
        _, centre, angle, _ = _best(points[sparse], 4.0, centres, SPLIT_ANGLES, half)
        steps = np.arange(-SPLIT_GRID_PX, SPLIT_GRID_PX + 1, dtype=float)
        turns = np.radians(np.arange(-SPLIT_ANGLE_STEP, SPLIT_ANGLE_STEP + 1))
        for _ in range(SPLIT_MOVES):  # moved on while the best lies on the window's edge
            near = np.array([(centre[0] + dx, centre[1] + dy) for dx in steps for dy in steps])
            _, best, turned, count = _best(points, 1.0, near, angle + turns, half)
            edge = (
                np.max(np.abs(best - centre)) >= SPLIT_GRID_PX
                or abs(turned - angle) >= math.radians(SPLIT_ANGLE_STEP) - 1e-9
            )
            centre, angle = best, turned
            if not edge:
                break
        box = (
            (float(centre[0]), float(centre[1])),
            (2 * half[0], 2 * half[1]),
            math.degrees(angle),
        )
        corners = cv2.boxPoints(box).astype(np.float32)
        # the unread pixels inside it, counted as `_best` counts the read ones
        _, _, _, blind = _best(blind_points, 1.0, np.array([centre]), [angle], half)
        if blind > (1 - SPLIT_READ) * rect_area or count < SPLIT_COVERAGE * (rect_area - blind):
            break
        taken = np.zeros(left.shape, np.uint8)
        cv2.fillConvexPoly(taken, np.round(corners).astype(np.int32), 1)
        contour = corners.reshape(-1, 1, 2)
        geom = CORNER_RULES["min_area_rect"](contour, contour.astype(np.int32), None)
        found.append(Detection(geom.center, geom.corners, geom.yaw, rect_area, geom.size))
        left &= ~cv2.dilate(taken, np.ones((3, 3), np.uint8)).astype(bool)
    if not whole:
        return found
    explained = left.sum() <= SPLIT_LEFTOVER * rect_area
    return found if explained and len(found) >= 2 else []


def _best(points, weight: float, centres, angles, half) -> tuple[float, np.ndarray, float, float]:
    """The rectangle (of half sides `half`) among `centres` x `angles` that best fits
    `points` (each standing for `weight` pixels): (score, centre, angle, pixels inside)."""
    best = (-math.inf, centres[0], 0.0, 0.0)
    for angle in angles:
        axis = np.array([math.cos(angle), math.sin(angle)])
        normal = np.array([-axis[1], axis[0]])
        u = np.abs((points @ axis)[None, :] - (centres @ axis)[:, None])
        v = np.abs((points @ normal)[None, :] - (centres @ normal)[:, None])
        counts = weight * ((u <= half[0]) & (v <= half[1])).sum(axis=1)
        # a block's rectangle ends where the blob does or where another block begins: the
        # blob's pixels just outside it count against it (one straddling two blocks has the
        # blob all around it)
        ring = weight * ((u <= half[0] + SPLIT_RING_PX) & (v <= half[1] + SPLIT_RING_PX)).sum(
            axis=1
        )
        scores = 2 * counts - ring
        i = int(np.argmax(scores))
        if scores[i] > best[0]:
            best = (float(scores[i]), centres[i], float(angle), float(counts[i]))
    return best


#: a plane's points lie within this distance (m) of it
PLANE_BAND = 0.0015
#: a block leaning on something: its top face tilted between these (degrees)
LEANING_TILT = (8.0, 60.0)
#: points this low (m) are the table
ABOVE_TABLE = 0.003


@dataclass(frozen=True)
class Leaning:
    """A block seen leaning (resting on an end or against something): its centre, the yaw of
    its long axis, how far its top face tilts, and its size."""

    pose: Pose
    tilt: float
    spec: BlockSpec


def leaning_block(
    points: np.ndarray,
    specs: Sequence[BlockSpec],
    tolerance: float,
    rng: np.random.Generator | None = None,
) -> Leaning | None:
    """The block whose tilted top face is the largest plane among `points`, if one fits.

    A block that leans shows its top face as a tilted plane, so the band of nearest depths
    `top_face` keeps is a sliver of it. Here a plane is fitted to the points above the table
    (RANSAC, then least squares on its inliers), the face measured in that plane (its long and
    short sides, a minimum-area rectangle), and matched to the block sizes whose broad face it
    is, tilted by `LEANING_TILT`.

    Args:
        points: world points (N, 3) inside a detection's outline.
        specs: the block sizes that may be seen.
        tolerance: how far (m) each side may be off.
        rng: for the RANSAC samples (seeded: the same frame gives the same answer).
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    points = points[np.isfinite(points).all(axis=1) & (points[:, 2] > ABOVE_TABLE)]
    # the largest plane, or, past flat faces (blocks it touches), the next largest
    for _ in range(3):
        if len(points) < 30:
            return None
        on_plane, normal = _largest_plane(points, rng)
        if on_plane is None:
            return None
        tilt = math.degrees(math.acos(min(1.0, float(normal[2]))))
        if tilt < LEANING_TILT[0]:
            points = points[~on_plane]
            continue
        if tilt > LEANING_TILT[1]:
            return None
        return _leaning_face(points[on_plane], normal, math.radians(tilt), specs, tolerance)
    return None


def _on_plane(points: np.ndarray, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return np.abs((points - point) @ normal) < PLANE_BAND


def _largest_plane(points: np.ndarray, rng: np.random.Generator):
    """RANSAC's plane with the most points within `PLANE_BAND`, refitted to them by least
    squares: (which points lie on it, its upward normal), or (None, None)."""
    best, best_count = None, 0
    for _ in range(200):
        a, b, c = points[rng.choice(len(points), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = float(np.linalg.norm(normal))
        if norm < 1e-9:
            continue
        normal = normal / norm
        count = int(np.sum(_on_plane(points, a, normal)))
        if count > best_count:
            best, best_count = (a, normal), count
    if best is None or best_count < 30:
        return None, None
    face = points[_on_plane(points, *best)]
    centroid = face.mean(axis=0)
    _, _, axes = np.linalg.svd(face - centroid, full_matrices=False)
    normal = axes[2] if axes[2][2] > 0 else -axes[2]
    return _on_plane(points, centroid, normal), normal


def _leaning_face(face, normal, tilt: float, specs, tolerance: float) -> Leaning | None:
    """The block whose tilted top face `face` is: measured in its own plane, matched."""
    centroid = face.mean(axis=0)
    u = np.cross(normal, [0.0, 0.0, 1.0])  # level, in the plane
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else np.array([1.0, 0.0, 0.0])
    v = np.cross(normal, u)  # up the slope
    flat = np.column_stack([(face - centroid) @ u, (face - centroid) @ v]) * 1000.0  # mm
    (cu, cv), (su, sv), angle = cv2.minAreaRect(flat.astype(np.float32))
    long_side, short_side = max(su, sv) / 1000.0, min(su, sv) / 1000.0
    theta = math.radians(angle) if su >= sv else math.radians(angle + 90.0)
    along = math.cos(theta) * u + math.sin(theta) * v  # the face's long axis, in the world
    centre = centroid + (cu * u + cv * v) / 1000.0
    for spec in dict.fromkeys(specs):
        length, width = max(spec.size[:2]), min(spec.size[:2])
        if abs(long_side - length) <= tolerance and abs(short_side - width) <= tolerance:
            middle = centre - normal * spec.size[2] / 2
            yaw = math.atan2(float(along[1]), float(along[0]))
            return Leaning(Pose(*(float(x) for x in middle), yaw), tilt, spec)
    return None
