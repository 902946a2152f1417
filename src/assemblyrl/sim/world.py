"""The simulated assembly cell on panda-gym's PyBullet wrapper.

A table, an arm, a pick area where loose blocks start at random non-overlapping poses, and a
build area with translucent ghosts of the target slots. DIRECT mode unless a window is asked for.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence

import numpy as np
import pybullet as p
from panda_gym.pybullet import PyBullet

from assemblyrl.camera import observation_pose, register_depth
from assemblyrl.errors import ConfigError
from assemblyrl.feeding import MAX_PICK_DENSITY, footprint
from assemblyrl.sim.camera import (
    Frame,
    Intrinsics,
    Lighting,
    WristMount,
    look_at_view,
    render,
    wrist_view,
)
from assemblyrl.sim.clock import Clock, MotionConfig
from assemblyrl.sim.gripper import Gripper
from assemblyrl.sim.motion import ArmController
from assemblyrl.sim.quiet import c_output_silenced
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.signals import interrupts_deferred
from assemblyrl.sim.stereo import sense
from assemblyrl.structures.geometry import overlap_area, rectangle
from assemblyrl.types import BlockPose, BlockSpec, Pose, Slot, Vec3
from assemblyrl.workcell import CellLayout

#: the frames' depth: the arm's stereo sensor with its errors (`camera.DepthSensor`), or the
#: renderer's exact depth at each colour pixel
DEPTH_MODELS = ("stereo", "ideal")
WOOD = (0.78, 0.58, 0.34, 1.0)
GHOST = (0.2, 0.6, 1.0, 0.25)
BLOCK_FRICTION = 1.0
BLOCK_SPINNING_FRICTION = 0.001


#: how many times more tries a block gets once the usual ones have jammed
DENSE_TRIES = 25


def sample_layout(
    specs: Sequence[BlockSpec],
    layout: CellLayout,
    rng: np.random.Generator,
    restarts: int = 200,
    tries: int = 200,
    occupied: Sequence[tuple[Pose, BlockSpec]] = (),
) -> list[Pose]:
    """Random non-overlapping block poses with random yaw inside the pick area.

    Blocks keep `layout.clearance` between each other (and from the `occupied` ones: blocks
    already lying there, when the area is refilled) for the fingers. Sequential sampling can
    jam, so a layout that does not fit is drawn again from scratch, up to `restarts` times.

    Raises:
        ConfigError: the blocks (with their clearance) cover more than `MAX_PICK_DENSITY` of
            the pick area, or no layout was found.
    """
    sx, sy = layout.pick_size
    need = sum(footprint(s, layout.clearance) for s in (*specs, *(s for _, s in occupied)))
    cover = f"with {layout.clearance * 1000:.0f} mm clearance they cover {need:.4f} m², "
    if occupied:
        cover = f"with the {len(occupied)} block(s) already there and " + cover
    cover += f"{100 * need / (sx * sy):.0f}% of the {sx:.2f} x {sy:.2f} m pick area"
    if need > MAX_PICK_DENSITY * sx * sy:
        raise ConfigError(
            f"{len(specs)} blocks do not fit: {cover} (at most {MAX_PICK_DENSITY:.0%} can be "
            "laid out at random); use fewer blocks or a larger pick area"
        )
    taken = [_outline(pose, spec, layout.clearance) for pose, spec in occupied]
    for _ in range(restarts):
        poses = _try_layout(specs, layout, rng, tries, taken)
        if poses is not None:
            return poses
    # dense layouts jam sequential sampling's few tries: the same draws, with many more tries
    # for each block, find the last free spots (a layout found above stays as it was)
    for _ in range(restarts):
        poses = _try_layout(specs, layout, rng, DENSE_TRIES * tries, taken)
        if poses is not None:
            return poses
    raise ConfigError(
        f"{len(specs)} blocks did not fit in {restarts} random layouts: {cover}; use fewer "
        "blocks, a larger pick area, or another seed"
    )


def _outline(pose: Pose, spec: BlockSpec, clearance: float) -> np.ndarray:
    half = (spec.size[0] / 2 + clearance / 2, spec.size[1] / 2 + clearance / 2)
    return rectangle((pose.x, pose.y), half, pose.yaw)


def _try_layout(specs, layout: CellLayout, rng: np.random.Generator, tries: int, taken):
    placed: list[np.ndarray] = list(taken)
    poses: list[Pose] = []
    (cx, cy), (sx, sy) = layout.pick_center, layout.pick_size
    for spec in specs:
        length, width, height = spec.size
        half = (length / 2 + layout.clearance / 2, width / 2 + layout.clearance / 2)
        for _ in range(tries):
            yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
            c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
            ex, ey = half[0] * c + half[1] * s, half[0] * s + half[1] * c
            if 2 * ex > sx or 2 * ey > sy:
                continue
            x = float(rng.uniform(cx - sx / 2 + ex, cx + sx / 2 - ex))
            y = float(rng.uniform(cy - sy / 2 + ey, cy + sy / 2 - ey))
            corners = rectangle((x, y), half, yaw)
            if all(overlap_area(corners, other) <= 0.0 for other in placed):
                placed.append(corners)
                poses.append(Pose(x, y, height / 2, yaw))
                break
        else:
            return None
    return poses


def observation_height(mount: WristMount, layout: CellLayout) -> float:
    """The camera's height above the table at the observation pose (m)."""
    return layout.camera_height if mount.observe_height is None else mount.observe_height


def expected_block_area_px(camera: Intrinsics, height: float, spec: BlockSpec) -> float:
    """Image area of a block's top face seen from `height` above the table (pinhole model)."""
    scale = camera.focal_px / (height - spec.size[2])
    return spec.size[0] * spec.size[1] * scale**2


def require_display() -> None:
    """Refuse a GUI where there is no display: PyBullet would exit the process from C, mute."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise ConfigError("--gui needs a display (DISPLAY is not set); run without --gui")


def pose_and_tilt(position, quaternion, size=None) -> tuple[Pose, float]:
    """A block's pose (centre and yaw) and its tilt (rad, 0 to pi/2) from PyBullet's pose.

    The tilt is the angle between the block's z axis and the vertical, either way up: a box
    turned upside down lies on a face as broad and stands as well (a finger landing on its
    edge can flip it). The yaw is its x axis's heading, the same either way up modulo the
    box's half-turn symmetry. Given the block's `size`, any axis as long as its z axis counts
    as its z axis (a cube stands on any face), with an axis as long as its x axis for x.
    """
    rotation = np.asarray(p.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    up, along = 2, 0
    if size is not None:
        same = [k for k in range(3) if abs(size[k] - size[2]) < SAME_SIDE]
        up = max(same, key=lambda k: abs(rotation[2, k]))
        along = next(k for k in range(3) if k != up and abs(size[k] - size[0]) < SAME_SIDE)
    yaw = math.atan2(rotation[1, along], rotation[0, along])
    tilt = math.acos(min(1.0, abs(rotation[2, up])))
    return Pose(*position, yaw), tilt


#: two sides of a block this close (m) in length are the same side for `pose_and_tilt`
SAME_SIDE = 0.001


class Cell:
    """One simulated cell: physics client, table, arm (with controller and gripper), blocks."""

    def __init__(
        self,
        robot: str = "panda",
        gui: bool = False,
        layout: CellLayout | None = None,
        camera: Intrinsics | None = None,
        mount: WristMount | None = None,
        motion: MotionConfig | None = None,
        depth: str = "ideal",
        depth_seed=0,
    ):
        if robot not in ARMS:
            raise ConfigError(f"unknown robot {robot!r}; choose one of: {', '.join(sorted(ARMS))}")
        if gui:
            require_display()
        self.layout = layout or CellLayout()
        model = ARMS[robot].model()
        self.camera = camera or model.camera
        self.mount = mount or model.wrist_mount
        if depth not in DEPTH_MODELS:
            raise ConfigError(f"unknown depth {depth!r}; choose one of: {', '.join(DEPTH_MODELS)}")
        #: the depth sensor whose errors the frames' depth has (None: the renderer's exact
        #: depth at the colour camera's pixels), and its noise's own stream
        self.depth_sensor = model.depth_sensor if depth == "stereo" else None
        self._depth_rng = np.random.default_rng(depth_seed)
        with c_output_silenced(), interrupts_deferred():
            self.sim = PyBullet(render_mode="human" if gui else "rgb_array", renderer="Tiny")
        self.sim.create_plane(z_offset=-0.4)
        self.sim.create_table(length=1.1, width=1.0, height=0.4, x_offset=-0.3)
        self.arm = ARMS[robot].load(self.sim)
        self.motion = motion or MotionConfig()
        self.limits = self.arm.model.limits(self.motion.speed_scale)
        self.clock = Clock(self.sim)
        self.controller = ArmController(
            self.sim, self.arm, self.clock, self.limits, self.motion.profile
        )
        self.gripper = Gripper(self.sim, self.arm, self.clock, self.limits.finger_speed)
        # what the controllers were doing in each saved state (PyBullet saves bodies only)
        self._saved: dict[int, object] = {}
        self.controller.reset(np.asarray(self.arm.model.home))
        self.gripper.reset(self.arm.model.max_opening)
        self.blocks: dict[str, BlockSpec] = {}

    @property
    def client(self):
        return self.sim.physics_client

    def close(self) -> None:
        self.controller.close()
        self.sim.close()

    def __enter__(self) -> Cell:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def add_block(self, block_id: str, spec: BlockSpec, pose: Pose, rgba=WOOD) -> None:
        """Create a dynamic block resting at `pose`."""
        name = f"block:{block_id}"
        self.sim.create_box(
            body_name=name,
            half_extents=np.asarray(spec.half_extents),
            mass=spec.mass,
            position=np.asarray(pose.position),
            rgba_color=np.asarray(rgba),
            lateral_friction=BLOCK_FRICTION,
            spinning_friction=BLOCK_SPINNING_FRICTION,
        )
        self.sim.set_base_pose(name, np.asarray(pose.position), np.array([0.0, 0.0, pose.yaw]))
        self.blocks[block_id] = spec

    def remove_block(self, block_id: str) -> None:
        """Take a block out of the cell, with the contacts PyBullet caches for it.

        A block teleported to a new episode's pose keeps its cached contact impulses, which
        warm-start the solver differently after every episode; a block created anew does not.
        """
        body = self.sim._bodies_idx.pop(f"block:{block_id}")
        self.client.removeBody(body)
        del self.blocks[block_id]

    def add_ghost(self, slot: Slot) -> None:
        """A translucent, collision-free box showing where a slot's block goes."""
        pose = self.layout.slot_pose(slot)
        name = f"ghost:{slot.id}"
        self.sim.create_box(
            body_name=name,
            half_extents=np.asarray(slot.block.half_extents) * 0.999,
            mass=0.0,
            position=np.asarray(pose.position),
            rgba_color=np.asarray(GHOST),
            ghost=True,
        )
        self.sim.set_base_pose(name, np.asarray(pose.position), np.array([0.0, 0.0, pose.yaw]))

    def save(self) -> int:
        """Save the simulator state (for measurements that start from the same state)."""
        state = self.client.saveState()
        self._saved[state] = (self.controller.snapshot(), self.gripper.snapshot())
        return state

    def restore(self, state: int) -> None:
        """Go back to a saved state, with the controllers' commands matching it.

        PyBullet restores bodies, not the motor targets or what the controllers remember: the
        arm's controller gets back the motion it had (moving, after a blended move), the fingers
        the action they were doing.
        """
        self.client.restoreState(state)
        arm, fingers = self._saved[state]
        self.controller.restore(arm)
        self.gripper.restore(fingers)

    def place_block(self, block_id: str, pose: Pose) -> None:
        """Put a block down at rest at `pose` (calibration fixtures only; never in an episode)."""
        name = f"block:{block_id}"
        self.sim.set_base_pose(name, np.asarray(pose.position), np.array([0.0, 0.0, pose.yaw]))
        self.client.resetBaseVelocity(self.sim._bodies_idx[name], (0, 0, 0), (0, 0, 0))

    def remove_ghost(self, slot_id: str) -> None:
        """Take a slot's ghost away once its block is there (TinyRenderer draws it opaque)."""
        body = self.sim._bodies_idx.pop(f"ghost:{slot_id}", None)
        if body is not None:
            self.client.removeBody(body)

    def block_body(self, block_id: str) -> int:
        """A block's PyBullet body id."""
        return self.sim._bodies_idx[f"block:{block_id}"]

    def block_state(self, block_id: str) -> tuple[Pose, float]:
        """A block's true pose and its tilt (see `pose_and_tilt`)."""
        body = self.block_body(block_id)
        position, orientation = self.client.getBasePositionAndOrientation(body)
        return pose_and_tilt(position, orientation, self.blocks[block_id].size)

    def between_fingers(self) -> str | None:
        """The block both fingers touch (the one held), if any: a block only one finger
        touches, or that the fingertips press on from above, is not held."""
        for block in self.blocks:
            body = self.block_body(block)
            if all(
                self.client.getContactPoints(self.arm.body, body, linkIndexA=finger)
                for finger in self.arm.model.finger_joints
            ):
                return block
        return None

    def true_poses(self) -> list[BlockPose]:
        """Every block's pose as the simulator knows it (the `truth` state source)."""
        return [BlockPose(b, self.block_state(b)[0], spec) for b, spec in self.blocks.items()]

    def observation_pose(self) -> Pose:
        """The fixed tool pose from which the wrist camera looks straight down at the pick area
        (see `camera.observation_pose`), from the mount's observation height or the layout's
        camera height."""
        height = observation_height(self.mount, self.layout)
        return observation_pose(self.layout.pick_center, height, self.mount)

    def wrist_view(self) -> list[float]:
        """The wrist camera's view matrix at the arm's current pose."""
        position, quaternion = self.controller.tool_pose()
        return wrist_view(position, quaternion, self.mount)

    def capture_frame(self, lighting: Lighting | None = None) -> Frame:
        """RGB and depth from the wrist camera at the arm's current pose: the depth the arm's
        stereo sensor reports, from beside the camera and registered to its pixels
        (`sim.stereo.sense`, `camera.register_depth`; NaN: no reading), or with
        `depth="ideal"` the renderer's exact depth at every colour pixel.

        The slots' ghosts are for people's pictures: TinyRenderer draws them opaque, and a
        real camera would not see them, so they are out of the way while the frame renders
        (collision-free bodies without mass: moving them changes nothing else).
        """
        ghosts = [
            (name, body) for name, body in self.sim._bodies_idx.items() if name.startswith("ghost:")
        ]
        poses = [self.client.getBasePositionAndOrientation(body) for _, body in ghosts]
        for _, body in ghosts:
            self.client.resetBasePositionAndOrientation(body, (0.0, 0.0, -10.0), (0, 0, 0, 1))
        try:
            frame = render(self.client, self.wrist_view(), self.camera, lighting=lighting)
            sensor = self.depth_sensor
            if sensor is None:
                return frame
            # the depth sensor's own view, from beside the colour camera, as it reports it
            position, quaternion = self.controller.tool_pose()
            view = wrist_view(position, quaternion, self.mount, sensor.offset)
            own = render(self.client, view, sensor.intrinsics)
            read = sense(own.depth, own.rgb, sensor, self._depth_rng)
            return Frame(frame.rgb, register_depth(read, sensor, self.camera))
        finally:
            for (_, body), (position, orientation) in zip(ghosts, poses, strict=True):
                self.client.resetBasePositionAndOrientation(body, position, orientation)

    def capture(self) -> np.ndarray:
        """RGB image from the wrist camera."""
        return self.capture_frame().rgb

    def snapshot(
        self,
        intrinsics: Intrinsics,
        target: Vec3 | None = None,
        distance: float = 0.7,
        yaw_deg: float = 0.0,
        pitch_deg: float = -50.0,
    ) -> np.ndarray:
        """RGB picture from a fixed viewpoint; by default the whole cell (videos, pictures)."""
        if target is None:
            (cx, cy), (bx, by, _) = self.layout.pick_center, self.layout.build_origin
            target = ((cx + bx) / 2, (cy + by) / 2, 0.05)
        view = look_at_view(target, distance, yaw_deg, pitch_deg)
        return render(self.client, view, intrinsics, shadows=True).rgb

    def build_area_picture(
        self, intrinsics: Intrinsics, slots: Sequence[Slot] = (), margin: float = 1.3
    ) -> np.ndarray:
        """A close view of the build area, framed so every slot in `slots` is in the picture.

        The camera looks at the centre of the slots' bounding box from far enough away that
        the box's half-diagonal, times `margin`, fits in the narrower field of view. The arm
        is drawn at its home pose, out of the way, and put back where it was afterwards (the
        simulator state is restored: a picture changes nothing).
        """
        x, y, z = self.layout.build_origin
        target, distance = (x, y, z + 0.02), 0.32
        if slots:
            xs, ys = [], []
            for s in slots:
                # a block's footprint lies within half its diagonal of its centre, at any yaw
                pose, reach = self.layout.slot_pose(s), math.hypot(*s.block.size[:2]) / 2
                xs += [pose.x - reach, pose.x + reach]
                ys += [pose.y - reach, pose.y + reach]
            top = max(s.position[2] + s.block.size[2] / 2 for s in slots)
            target = ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, z + top / 2)
            radius = math.hypot(max(xs) - min(xs), max(ys) - min(ys), top) / 2
            half_fov = math.radians(intrinsics.fov_y_deg) / 2
            half_fov = min(
                half_fov, math.atan(math.tan(half_fov) * intrinsics.width / intrinsics.height)
            )
            distance = max(distance, margin * radius / math.tan(half_fov))
        state = self.client.saveState()
        try:
            for joint, angle in zip(self.arm.model.arm_joints, self.arm.model.home, strict=True):
                self.client.resetJointState(self.arm.body, joint, angle)
            return self.snapshot(intrinsics, target, distance, yaw_deg=20.0, pitch_deg=-35.0)
        finally:
            self.client.restoreState(state)
            self.client.removeState(state)
