"""State sources: where the robot's picture of the blocks comes from.

A state source does two things through the `Manipulator` alone: `look` from a view pose and
report the loose blocks it sees, and `inspect` a slot just filled and report where its
block's top face is. `VisionSource` is the paper's robot and more: from a view pose (the
observation pose first) it takes one frame with the wrist camera, detects the blocks in the
colour image, keeps each one's top face (the nearest surface in the depth image), tells its
size from the face and its height, and maps the face's centre through the grasp-point
regression, corrected for the face's height, to the arm displacement above it. To inspect a
slot it takes a frame from where the arm is (a glance, as the retreat from the slot ends) or
from a view straight down at it, finds the block's top face among the depth image's points
(`vision.depth.face_points`, `measure_top`), and, where the frame's edge cuts the face, fits
the block's known rectangle to the part it shows (`vision.depth.fit_cut_top`).

The simulator's own state source (`truth`) lives with the simulator (`assemblyrl.sim.truth`);
this module never imports it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import cv2
import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.camera import Frame, back_project, camera_pose, frame_outline
from assemblyrl.skills import Action, Motion, Waypoint
from assemblyrl.types import ActionResult, BlockPose, BlockSpec, Detection, Pose, wrap_angle
from assemblyrl.vision import DetectionResult, DetectParams, detect, world_yaw
from assemblyrl.vision.build_check import Unlike, unlike
from assemblyrl.vision.calibrate import PixelModel
from assemblyrl.vision.depth import (
    TopEstimate,
    covered,
    face_points,
    fit_cut_top,
    hidden_share,
    leaning_block,
    measure_top,
    read_face,
    split_by_height,
    split_by_shape,
    top_face,
)
from assemblyrl.vision.detect import detection_id
from assemblyrl.vision.image import noise_level, to_gray

#: the state sources an episode can use (made by `assemblyrl.episode.STATE_SOURCES`)
SOURCE_NAMES = ("truth", "vision")
OBSERVE_SPEED = 0.5
#: the label of the move to a slot's view
LOOK_AT_BUILD = "move to look at the build"
CAPTURE_SECONDS = 1 / 25  # one camera frame at the control rate
#: a frame taken on the move is taken with the tool this fast (m/s)
CAPTURE_SPEED = 0.05
#: grey levels: a rendered frame's noise is ~0; a camera's a few levels; more is a bad frame
NOISY_FRAME = 4.0


@dataclass(frozen=True)
class VisionConfig:
    """The calibrated model and detector settings of the `vision` state source.

    Attributes:
        model: the grasp-point regression (pixels -> displacement from the view pose).
        params: detector settings.
        reference_depth: depth (m) of the top faces the model was calibrated on; a face at
            another depth is mapped as the pixel it would have at this one. None: no
            correction (a camera without depth).
        size_tolerance: a detection whose length, width or height differs from every block
            size of the structure by more than this (m) is reported, not used.
    """

    model: PixelModel
    params: DetectParams = field(default_factory=DetectParams)
    reference_depth: float | None = None
    size_tolerance: float = 0.008


@dataclass(frozen=True)
class Perception:
    """What a look saw.

    Attributes:
        blocks: estimated blocks (world frame); from a look at the build area, the placed
            ones too.
        image: the RGB image the estimate came from (vision only).
        detections: the detector's output (vision only).
        failure: why no usable estimate was made, if so.
        unmatched: detections that match none of the structure's block sizes, described.
        noisy: the frame was noisier than a camera's (`NOISY_FRAME`).
        timesteps: control timesteps the look took (moving there, the frame).
        cut: world (x, y) of things the frame's border cuts (a block half in view), where
            another look, centred there, would see them whole.
        fallen: blocks seen lying on a side (centre, long axis), to push over before they
            can be picked.
        leaning: blocks seen leaning on an end or against something (centre, long axis, and
            the tilt of their top face), to set down flat before they can be picked.
        clutter: things no block's face explains that stand higher than a block lying flat
            (a block on an end, propped up, leaning steeply), to be gripped at their top and
            set down.
    """

    blocks: tuple[BlockPose, ...]
    image: np.ndarray | None = None
    detections: DetectionResult | None = None
    failure: str | None = None
    unmatched: tuple[str, ...] = ()
    noisy: bool = False
    timesteps: int = 0
    cut: tuple[tuple[float, float], ...] = ()
    fallen: tuple[BlockPose, ...] = ()
    leaning: tuple[Leaned, ...] = ()
    clutter: tuple[Clutter, ...] = ()
    #: frames with something passing between the camera and the scene (taken again)
    occluded: int = 0
    #: where the frame and the build believed (`build`, when given) disagree, largest first
    unlike: tuple[Unlike, ...] = ()


@dataclass(frozen=True)
class Clutter:
    """Something seen that no block's face explains, standing higher than a flat block:
    `top` is its top's centre (x, y), height and long axis in plan; `width` its extent across
    that axis there, and `bottom` the height of its lowest point seen (m)."""

    top: Pose
    width: float
    bottom: float


@dataclass(frozen=True)
class Leaned:
    """A block seen leaning: where it is (centre, long axis) and how far its top tilts (rad)."""

    block: BlockPose
    tilt: float


@dataclass(frozen=True)
class Fallen:
    """A detection of a block lying on its side."""

    block: BlockPose


@dataclass(frozen=True)
class Inspection:
    """What the robot saw of a slot it just filled: the top face of its block, if found."""

    estimate: TopEstimate | None
    timesteps: int = 0
    failure: str | None = None
    #: how much of the block's footprint something unknown rests above, hiding its top (0-1)
    hidden: float = 0.0
    #: frames with something passing between the camera and the scene (taken again)
    occluded: int = 0
    #: where the frame and the build believed (`build`, when asked) disagree, largest first
    unlike: tuple[Unlike, ...] = ()


#: the placed blocks believed to stand: slot id -> (pose, size)
Build = Mapping[str, tuple[Pose, BlockSpec]]


class StateSource(Protocol):
    """Where the robot's estimate of the blocks comes from."""

    #: whether a block keeps its id from one look to the next (the simulator's bodies do;
    #: a camera's detections are numbered afresh each look)
    stable_ids: bool

    def look(
        self,
        backend: Manipulator,
        view: Pose,
        specs: Sequence[BlockSpec],
        known: Sequence[tuple[Pose, BlockSpec]] = (),
        build: Build | None = None,
    ) -> Perception:
        """The blocks seen from tool pose `view` (the camera looking straight down), leaving
        out those `known` to stand where they are (pose, size): the placed ones; with the
        `build` believed (slot -> pose and size), also where the frame shows it otherwise."""
        ...

    def inspect(
        self,
        backend: Manipulator,
        view: Pose | None,
        target: Pose,
        spec: BlockSpec,
        beside: Sequence[tuple[Pose, BlockSpec]],
        then: Waypoint | None = None,
        build: Build | None = None,
    ) -> Inspection:
        """The top face of the block that should stand at `target`, seen from `view` (passed
        on the way to `then`, the move that comes next, if given), or, with `view` None,
        from where the arm is, without a move (a glance; the Kortex camera's `read` waits
        for a frame taken after the arm stopped). With `build` (the placed blocks believed,
        the one at `target` among them), also where the frame shows it otherwise
        (`Inspection.unlike`; `beside` are part of what is expected)."""
        ...


def view_move(
    view: Pose, label: str = "move to the observation pose", passing: bool = False
) -> Waypoint:
    """The move to a view pose: a free travel that ends at rest for the picture, or, with
    `passing`, one that passes it at `CAPTURE_SPEED` (the frame is taken on the move)."""
    speed = CAPTURE_SPEED if passing else 0.0
    return Waypoint(Action.MOVE, label, view, OBSERVE_SPEED, motion=Motion.TRAVEL, pass_speed=speed)


def move_to_view(
    backend: Manipulator, view: Pose, label: str, then: Waypoint | None = None
) -> tuple[ActionResult, bool]:
    """Move to `view` for a frame: (the move, whether the arm is still moving).

    With `then`, a travel that comes next, the arm passes `view` at `CAPTURE_SPEED` heading
    for it (a frame on the move: at 0.05 m/s a 10 ms exposure smears 0.5 mm); otherwise it
    stops there.
    """
    passing = then is not None and then.motion is Motion.TRAVEL
    moved = backend.move(view_move(view, label, passing), then if passing else None)
    return moved, passing


#: something between the camera and the scene: readings higher than anything in the cell can
#: stand (`OCCLUDER_ABOVE` over the tallest) on this share of the frame, or one patch without
#: a reading (too near for the sensor) this large a share
OCCLUDER_SHARE = 0.02
OCCLUDER_HOLE = 0.05
OCCLUDER_ABOVE = 0.03
#: an occluded frame is taken again this many times at most (a hand passing moves on: a
#: hand over one frame in five is over four in a row 1 time in 625)
OCCLUDED_RETRIES = 3


def occluded(frame: Frame, points: np.ndarray, ceiling: float) -> bool:
    """Whether something stands between the camera and the scene: readings above `ceiling`
    (m, world z) on `OCCLUDER_SHARE` of the frame, or a patch without any reading on
    `OCCLUDER_HOLE` of it (the depth sensor reads nothing nearer than its range)."""
    if frame.depth is None:
        return False
    z = points[..., 2]
    high = np.isfinite(z) & (z > ceiling)
    if high.mean() > OCCLUDER_SHARE:
        return True
    blind = (~np.isfinite(frame.depth)).astype(np.uint8)
    count, _, stats, _ = cv2.connectedComponentsWithStats(blind, 4)
    largest = int(stats[1:, cv2.CC_STAT_AREA].max()) if count > 1 else 0
    return largest > OCCLUDER_HOLE * blind.size


def clear_frame(backend: Manipulator, frame: Frame, ceiling: float) -> tuple[Frame, int, int]:
    """`frame`, or one taken again from where the arm is while something stands between the
    camera and the scene (up to `OCCLUDED_RETRIES`): (frame, frames seen occluded that a
    later one showed clear, timesteps). What stays in every frame is no passing hand but part
    of the scene (a block standing on end, something near the camera): the last frame is
    taken as it is, and nothing counts as occluded."""
    again, steps = 0, 0
    while True:
        eye, rotation = camera_pose(backend.tool_pose(), backend.mount)
        points = back_project(frame.depth, backend.intrinsics, eye, rotation)
        if not occluded(frame, points, ceiling):
            return frame, again, steps
        if again == OCCLUDED_RETRIES:
            return frame, 0, steps
        waited = backend.wait(CAPTURE_SECONDS, "capture")
        steps += waited.timesteps
        frame, again = backend.capture(), again + 1


def take_frame(
    backend: Manipulator, view: Pose, label: str, then: Waypoint | None = None
) -> tuple[Frame | None, int, str | None]:
    """Move to `view` and capture a frame there (`move_to_view`; at rest the arm holds still
    for one frame first): (frame, timesteps, failure)."""
    moved, passing = move_to_view(backend, view, label, then)
    if not moved.ok:
        return None, moved.timesteps, moved.failure
    if passing:
        return backend.capture(), moved.timesteps, None
    waited = backend.wait(CAPTURE_SECONDS, "capture")
    return backend.capture(), moved.timesteps + waited.timesteps, waited.failure


class VisionSource:
    """The wrist camera's estimate (see the module docstring)."""

    stable_ids = False

    def __init__(self, config: VisionConfig) -> None:
        self.config = config

    def look(
        self,
        backend: Manipulator,
        view: Pose,
        specs: Sequence[BlockSpec],
        known: Sequence[tuple[Pose, BlockSpec]] = (),
        build: Build | None = None,
    ) -> Perception:
        frame, steps, failure = take_frame(backend, view, "move to look at the blocks")
        if frame is None or failure is not None:
            return Perception((), failure=failure, timesteps=steps)
        # nothing in the cell stands higher than a block on its end on the build's top
        tallest = max((max(s.size) for s in specs), default=0.0)
        tops = [pose.z + spec.size[2] / 2 for pose, spec in known]
        ceiling = max(tops, default=0.0) + tallest + OCCLUDER_ABOVE
        frame, again, waited = clear_frame(backend, frame, ceiling)
        steps += waited
        eye, rotation = camera_pose(backend.tool_pose(), backend.mount)
        rgb, points = frame.rgb, None
        if frame.depth is not None:
            points = back_project(frame.depth, backend.intrinsics, eye, rotation)
        if known and points is not None:
            # the placed blocks are painted out, so a loose block touching them stands alone
            rgb = _painted_out(rgb, points, known)
        result = detect(rgb, self.config.params, channels="rgb")
        detections = list(result.detections)
        leaning: list[Leaned] = []
        clutter: list[Clutter] = []
        faces = [(max(s.size[:2]), min(s.size[:2]), s.size[2]) for s in specs]
        # and those of blocks on a side: as long, as wide as thick, as high as wide
        faces += [(max(s.size[:2]), s.size[2], min(s.size[:2])) for s in specs]
        if frame.depth is not None:  # depth tells apart blocks of two heights touching
            # a block's top is one block height up, or two where it rests on another, ...
            own = {spec.size[2] for spec in specs}
            # ... or its width, where it lies on a side
            sides = {min(spec.size[:2]) for spec in specs}
            # ... or one block height above a placed block's top (dropped onto the build)
            tops = {pose.z + spec.size[2] / 2 for pose, spec in known}
            heights = sorted(
                own | sides | {a + b for a in own for b in own} | {t + h for t in tops for h in own}
            )
            for outline, rejection in zip(result.rejected_outlines, result.rejected, strict=True):
                if rejection.reason.startswith(TOO_SMALL):  # a block on its end shows its end
                    clutter += self._clutter(outline, points, known, specs)
                if rejection.reason.startswith(MERGED):
                    # one leaning on another: the tilted face is that block; the rest is seen
                    # again once it is set down
                    seen = self._leaning(f"L{len(leaning) + 1}", outline, points, known, specs)
                    if seen is not None:
                        leaning.append(seen)
                        continue
                    # blocks of two heights told apart by depth, and blocks of one height
                    # that touch by their shape
                    focal = backend.intrinsics.focal_px
                    split = split_by_height(
                        outline,
                        frame.depth,
                        float(eye[2]),
                        heights,
                        self.config.params.min_area_px,
                        faces,
                        focal,
                    )
                    split = split or split_by_shape(
                        outline, frame.depth, float(eye[2]), faces, focal
                    )
                    detections += split
                    if not split:
                        clutter += self._clutter(outline, points, known, specs)
                        # no set of faces explains it: the blocks it holds whole are picked
                        # out of it first (flat ones: a block on a side is never whole here)
                        flat = faces[: len(specs)]
                        detections += split_by_shape(
                            outline, frame.depth, float(eye[2]), flat, focal, whole=False
                        )
        blocks, unmatched, fallen = [], [], []
        i = 0
        while i < len(detections):
            detection = detections[i]
            i += 1
            block = self._block(
                detection_id(i - 1),
                detection,
                frame,
                float(eye[2]),
                view,
                specs,
                backend.intrinsics.focal_px,
            )
            if isinstance(block, str):
                outline = np.asarray(detection.corners_px)
                seen = self._leaning(detection_id(i - 1), outline, points, known, specs)
                # a face of no block's size may be blocks of one size touching end to end
                parts = (
                    []
                    if seen is not None or frame.depth is None
                    else split_by_shape(
                        outline, frame.depth, float(eye[2]), faces, backend.intrinsics.focal_px
                    )
                )
                if seen is not None:
                    leaning.append(seen)
                elif parts:
                    detections += parts  # judged in turn, after the others
                else:
                    unmatched.append(block)
                    if frame.depth is not None:
                        clutter += self._clutter(outline, points, known, specs)
            elif isinstance(block, Fallen):
                fallen.append(block.block)
            else:
                blocks.append(block)
        noisy = noise_level(to_gray(frame.rgb, "rgb")) > NOISY_FRAME
        cut = tuple(self._cut(result, frame.rgb.shape, view))
        odd = ()
        if build and points is not None:
            # what this look sees loose beside the build is expected there too, on a side
            # as long, as wide as thick, as high as wide
            seen = [(b.pose, b.spec) for b in blocks]
            seen += [(b.pose, _on_side(b.spec)) for b in fallen]
            seen += [(b.block.pose, b.block.spec) for b in leaning]
            focal = backend.intrinsics.focal_px
            odd = unlike(points, build, seen, float(eye[2]), focal, ceiling)
            # from this far a surface higher than believed may be any block lying about the
            # build (knocked ones are, in a search after a knock): only a believed block that
            # is not there is told
            odd = tuple(u for u in odd if not u.higher)
        return Perception(
            tuple(blocks),
            frame.rgb,
            result,
            None,
            tuple(unmatched),
            noisy,
            steps,
            cut,
            tuple(fallen),
            tuple(leaning),
            tuple(clutter),
            again,
            odd,
        )

    def _clutter(self, outline, points, known, specs) -> list[Clutter]:
        """What stands inside `outline` (image points), from the depth's world points there
        less those on `known` blocks, if it is something to grip (`Clutter`): enough points
        above the table and near its top (`CLUTTER_POINTS`), its top higher than a flat
        block's by `CLUTTER_RISE`, and that top narrow enough to grip across."""
        seen = _outline_points(outline, points, known)
        seen = seen[np.isfinite(seen).all(axis=1) & (seen[:, 2] > CLUTTER_ABOVE_TABLE)]
        if len(seen) < CLUTTER_POINTS * self.config.params.min_area_px:
            return []
        top = float(np.percentile(seen[:, 2], 98))
        if top < max(s.size[2] for s in specs) + CLUTTER_RISE:
            return []
        upper = seen[seen[:, 2] > top - CLUTTER_GRIP_DEPTH]
        if len(upper) < CLUTTER_POINTS * self.config.params.min_area_px:
            return []
        (x, y), sides, angle = cv2.minAreaRect(upper[:, :2].astype(np.float32))
        long_side, width = max(sides), min(sides)
        yaw = math.radians(angle) + (0.0 if sides[0] >= sides[1] else math.pi / 2)
        if width > CLUTTER_MAX_WIDTH or long_side <= 0.0:
            return []
        bottom = float(seen[:, 2].min())
        return [
            Clutter(Pose(float(x), float(y), top, wrap_angle(yaw, math.pi)), float(width), bottom)
        ]

    def _leaning(self, block_id, outline, points, known, specs) -> Leaned | None:
        """The block leaning inside `outline` (image points), from the depth's world points
        there less those on `known` blocks; None if none fits (`leaning_block`)."""
        if points is None:
            return None
        seen = leaning_block(
            _outline_points(outline, points, known), specs, self.config.size_tolerance
        )
        if seen is None:
            return None
        return Leaned(BlockPose(block_id, seen.pose, seen.spec), seen.tilt)

    def _cut(self, result: DetectionResult, shape, view: Pose):
        """Where the rejected blobs that touch the frame's border are (world x, y)."""
        height, width = shape[:2]
        for outline in result.rejected_outlines:
            points = np.asarray(outline, dtype=float)
            if len(points) == 0:
                continue
            low, high = points.min(axis=0), points.max(axis=0)
            if (
                low.min() <= BORDER_PX
                or high[0] >= width - 1 - BORDER_PX
                or high[1] >= height - 1 - BORDER_PX
            ):
                dx, dy = self.config.model.predict(points.mean(axis=0, keepdims=True))[0]
                yield (view.x + float(dx), view.y + float(dy))

    def _block(
        self,
        block_id: str,
        d: Detection,
        frame: Frame,
        eye_z: float,
        view: Pose,
        specs: Sequence[BlockSpec],
        focal: float,
    ) -> BlockPose | Fallen | str:
        """A detection's block pose (a fallen one's), or why it matches no block size."""
        model = self.config.model
        face = top_face(d, frame.depth) if frame.depth is not None else None
        if face is None:  # no depth (or no face in it): the paper's estimate, from the outline
            spec = _footprint_spec(d, model, specs)
            return _pose(block_id, d.center_px, d.yaw, spec.size[2] / 2, view, model, spec)
        face_detection, depth = face
        top = eye_z - depth
        long_side, short_side = (s * depth / focal for s in face_detection.size_px)
        measured = (long_side, short_side, top)
        spec, on_side = read_face(measured, specs, self.config.size_tolerance)
        if on_side:  # its centre is half its width below the top
            center = self._at_reference(face_detection.center_px, depth, frame)
            z = top - spec.size[1] / 2
            return Fallen(_pose(block_id, center, face_detection.yaw, z, view, model, spec))
        if spec is None:
            x, y = d.center_px
            return (
                f"{block_id} at pixel ({x:.0f}, {y:.0f}): a {long_side * 1000:.0f} x "
                f"{short_side * 1000:.0f} mm face {top * 1000:.0f} mm up matches no block size "
                "of the structure"
            )
        center = self._at_reference(face_detection.center_px, depth, frame)
        z = top - spec.size[2] / 2
        return _pose(block_id, center, face_detection.yaw, z, view, model, spec)

    def _at_reference(self, center, depth: float, frame: Frame):
        """Where a face's centre would be seen at the calibration's depth (pinhole parallax)."""
        reference = self.config.reference_depth
        if reference is None:
            return center
        principal = np.array(frame.rgb.shape[1::-1]) / 2
        return tuple(principal + (np.asarray(center) - principal) * depth / reference)

    def inspect(
        self,
        backend: Manipulator,
        view: Pose | None,
        target: Pose,
        spec: BlockSpec,
        beside: Sequence[tuple[Pose, BlockSpec]],
        then: Waypoint | None = None,
        build: Build | None = None,
    ) -> Inspection:
        if view is None:  # a glance from where the arm is (passing the end of its retreat)
            frame, steps, failure = backend.capture(), 0, None
        else:
            frame, steps, failure = take_frame(backend, view, LOOK_AT_BUILD, then)
        if frame is None or failure is not None:
            return Inspection(None, steps, failure)
        if frame.depth is None:
            return Inspection(None, steps, "the camera gives no depth; a build cannot be checked")
        # nothing stands higher there than a block lying on the highest top about
        tops = [pose.z + s.size[2] / 2 for pose, s in beside]
        thickest = max(s.size[2] for s in [spec, *(s for _, s in beside)])
        ceiling = max([target.z + spec.size[2] / 2, *tops]) + thickest + OCCLUDER_ABOVE
        frame, again, waited = clear_frame(backend, frame, ceiling)
        steps += waited
        camera = backend.intrinsics
        eye, rotation = camera_pose(backend.tool_pose(), backend.mount)
        points = back_project(frame.depth, camera, eye, rotation)
        found = face_points(points, target, spec, SEARCH_MARGIN, beside)
        estimate = None if found is None else measure_top(found.points, found.cut, spec)
        if found is not None and estimate.cut:
            # the frame shows part of the face: the block's known rectangle that fits it
            top = target.z + spec.size[2] / 2
            outline = frame_outline(camera, eye, rotation, top)
            pixel_area = ((float(eye[2]) - top) / camera.focal_px) ** 2
            estimate = (
                fit_cut_top(found.points, outline, pixel_area, target, spec, found.extent)
                or estimate
            )
        face = None if found is None else found[0]
        hidden = hidden_share(points, target, spec, beside, face)
        odd = ()
        if build:
            known = [b for b in beside if b not in build.values()]
            odd = tuple(unlike(points, build, known, float(eye[2]), camera.focal_px, ceiling))
        return Inspection(estimate, steps, hidden=hidden, occluded=again, unlike=odd)


#: the detector's reasons for blobs that may be blocks run together, or part of one
MERGED = ("merged blocks", "not rectangular")
TOO_SMALL = "too small"
#: a blob this close (px) to the frame's edge is cut by it
BORDER_PX = 2
#: an inspection looks for the block this far (m) beyond its footprint
SEARCH_MARGIN = 0.035


#: the table is where the depth image's points are this close (m) to z = 0
TABLE_BAND = 0.002
#: `Clutter` is made of the points this high (m) above the table, at least this share of the
#: detector's smallest block area in all and within `CLUTTER_GRIP_DEPTH` of its top (a
#: Jenga block's 25 x 15 mm end is a fifth of its broad face), if its top is this much
#: higher than the tallest flat block's (higher than two flat blocks, one on the other, or
#: one on its side: those are told apart and handled as such), gripped
#: across what lies within this depth (m) of its top, and no wider there than this (m)
CLUTTER_ABOVE_TABLE = 0.003
CLUTTER_POINTS = 0.15
CLUTTER_RISE = 0.025
CLUTTER_GRIP_DEPTH = 0.012
CLUTTER_MAX_WIDTH = 0.06


#: what is left beside the placed blocks once they are painted out, thinner than this (px),
#: is painted out too: slivers of their sides and edges, which would run a loose block
#: touching the build into a blob no block's outline fits
SLIVER_PX = 7


def _on_side(spec: BlockSpec) -> BlockSpec:
    """The box a block lying on a side fills: as long, as wide as it is thick, as high as it
    is wide."""
    length, width, height = spec.size
    return BlockSpec((length, height, width), spec.mass)


def _outline_points(outline, points: np.ndarray, known) -> np.ndarray:
    """The depth's world points (N, 3) inside `outline`'s hull (image points), less those on
    the `known` blocks (grown by 2 mm)."""
    mask = np.zeros(points.shape[:2], np.uint8)
    hull = cv2.convexHull(np.round(np.asarray(outline, dtype=float)).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    inside = mask.astype(bool)
    if known:
        inside &= ~covered(points, known, margin=0.002)
    return points[inside]


def _painted_out(rgb: np.ndarray, points: np.ndarray, known) -> np.ndarray:
    """`rgb` with the pixels on `known` blocks (grown by 2 mm), and the slivers left beside
    them, in the table's colour."""
    mask = covered(points, known, margin=0.002)
    if not mask.any():
        return rgb
    table = np.abs(points[..., 2]) < TABLE_BAND
    rest = (~table & ~mask & np.isfinite(points[..., 2])).astype(np.uint8)
    kernel = np.ones((SLIVER_PX, SLIVER_PX), np.uint8)
    thick = cv2.morphologyEx(rest, cv2.MORPH_OPEN, kernel).astype(bool)
    beside = cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)
    mask |= rest.astype(bool) & ~thick & beside
    out = rgb.copy()
    out[mask] = np.median(rgb[table], axis=0) if table.any() else np.median(rgb, axis=(0, 1))
    return out


def _pose(
    block_id: str,
    center_px,
    yaw_px: float,
    z: float,
    view: Pose,
    model: PixelModel,
    spec: BlockSpec,
) -> BlockPose:
    dx, dy = model.predict(np.asarray([center_px], dtype=float))[0]
    yaw = world_yaw(model, center_px, yaw_px)
    return BlockPose(block_id, Pose(view.x + float(dx), view.y + float(dy), z, yaw), spec)


def _footprint_spec(d: Detection, model: PixelModel, specs: Sequence[BlockSpec]) -> BlockSpec:
    """The structure's block size closest to the detection's footprint, mapped to metres."""
    corners = model.predict(np.asarray(d.corners_px))
    sides = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    footprint = np.array([max(sides[0], sides[1]), min(sides[0], sides[1])])
    unique = list(dict.fromkeys(specs))
    gaps = [np.linalg.norm(footprint - sorted(s.size[:2], reverse=True)) for s in unique]
    return unique[int(np.argmin(gaps))]
