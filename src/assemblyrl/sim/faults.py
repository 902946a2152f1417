"""Faults injected into a simulated episode, to measure how the closed loop copes.

`FaultyManipulator` is the simulated arm with a seeded mischief-maker inside: at each chance a
fault kind has, it happens with probability `rate`. The robot is not told; the pipeline must
notice what follows from it.

- ``drop``: halfway through a carry (at a random 25-75 % of the way), the grip gives way:
  the fingers open for a moment, the block falls, and they close again on nothing (one they
  close on again before it falls out was not dropped: that fault has no effect).
- ``slip``: as the fingers close, the block shifts 12-25 mm along them (the fingers keep it),
  so it is placed that far off.
- ``nudge``: after the retreat from a slot, the block just placed there is pushed 10-30 mm or
  turned 10-30 degrees on its support (to a place no other block takes).
- ``miss``: one block in view is painted out of a frame of a look for loose blocks (colour
  and depth), as if the detector had not seen it.
- ``noise``: a camera frame is rendered under another light and gets Gaussian sensor noise.

Drops are physics (the fingers open); slips and nudges move a block to its new pose directly, as a
disturbance from outside the robot; misses and noise change only the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
import pybullet as p

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.camera import Frame
from assemblyrl.faults import FAULT_KINDS, SYMPTOMS  # noqa: F401  (the kinds: API)
from assemblyrl.perception import LOOK_AT_BUILD
from assemblyrl.sim.camera import Lighting, project
from assemblyrl.sim.world import Cell
from assemblyrl.skills import RELEASE, RETREAT, Motion, Waypoint
from assemblyrl.structures.geometry import overlap_area, rectangle
from assemblyrl.types import ActionResult

#: a grip that gives way opens this much wider than the block (m) ...
DROP_OPENING = 0.01
#: ... and closes again this long after (s), the block gone
REGRIP_SECONDS = 0.15
NOISE_SIGMA = 12.0  # grey levels
PAD_HALF_WIDTH = 0.012  # m
OTHER_LIGHT = Lighting(direction=(-0.6, 0.4, 0.7), color=(1.0, 0.9, 0.8), ambient=0.45, diffuse=0.5)


@dataclass(frozen=True)
class Injected:
    """A fault that happened: its kind, the cell's timestep, and what was done."""

    kind: str
    at_timestep: int
    detail: str
    #: whether it can change anything (noise on a frame only its depth is used from cannot)
    effective: bool = True


class FaultyManipulator(SimManipulator):
    """`SimManipulator` that injects faults (see the module docstring)."""

    def __init__(
        self,
        cell: Cell,
        kinds,
        rate: float,
        rng: np.random.Generator,
        most: int | None = None,
    ) -> None:
        super().__init__(cell)
        self.kinds, self.rate, self.rng, self.most = frozenset(kinds), rate, rng, most
        self.injected: list[Injected] = []
        self._held: str | None = None  # the block between the fingers
        self._placed: str | None = None  # the block just released, until the retreat ends
        self._last_move = ""

    def _chance(self, kind: str) -> bool:
        # every chance draws, whatever the kinds, so a kind's faults fall on the same chances
        # when other kinds are added
        hit = bool(self.rng.random() < self.rate) and kind in self.kinds
        return hit and (self.most is None or len(self.injected) < self.most)

    def _note(self, kind: str, detail: str, effective: bool = True) -> None:
        self.injected.append(Injected(kind, self.cell.clock.timesteps, detail, effective))

    def _body(self, block: str) -> int:
        return self.cell.sim._bodies_idx[f"block:{block}"]

    # -- the arm -----------------------------------------------------------------------------

    def grip(self, width, label, min_hold=None, wait=True) -> ActionResult:
        result = super().grip(width, label, min_hold, wait)
        if min_hold is not None and result.ok:
            self._held = self._between_fingers()
            if self._held is not None and self._chance("slip"):
                self._slip(self._held)
        elif min_hold is None:  # the fingers open: a placement if they held a block and wait
            if self._held is not None and wait and label.startswith(RELEASE):
                self._placed = self._held
            self._held = None
        return result

    def move(self, waypoint: Waypoint, following: Waypoint | None = None) -> ActionResult:
        carrying = waypoint.min_hold is not None and waypoint.motion is Motion.TRAVEL
        dropper = None
        if carrying and self._held is not None and self._chance("drop"):
            dropper = self._drop_midway(self._held, waypoint)
        self._last_move = waypoint.label
        result = super().move(waypoint, following)
        if dropper is not None:
            dropper.finish()
        # the retreat from the slot, not the small lift of a release that caught and is made
        # again (that gave one placement two nudges before any look at it)
        if self._placed is not None and waypoint.label.startswith(RETREAT):
            placed, self._placed = self._placed, None
            if self._chance("nudge"):
                self._nudge(placed)
        return result

    def _between_fingers(self) -> str | None:
        """The block both fingers touch, if any."""
        arm, client = self.cell.arm, self.cell.client
        for block in self.cell.blocks:
            body = self._body(block)
            touching = [
                client.getContactPoints(arm.body, body, linkIndexA=finger)
                for finger in arm.model.finger_joints
            ]
            if all(touching):
                return block
        return None

    def _slip(self, block: str) -> None:
        spec = self.cell.blocks[block]
        # the fingers' pads (about 2 cm wide) stay on the block: no slip where it is too short
        room = max(spec.size[:2]) / 2 - PAD_HALF_WIDTH
        shift = float(self.rng.uniform(0.012, 0.025)) * float(self.rng.choice([-1.0, 1.0]))
        shift = math.copysign(min(abs(shift), room), shift)
        if abs(shift) < 0.012:
            return
        yaw = self.cell.controller.tool_yaw()
        position, orientation = self.cell.client.getBasePositionAndOrientation(self._body(block))
        moved = np.asarray(position) + shift * np.array([math.cos(yaw), math.sin(yaw), 0.0])
        self.cell.client.resetBasePositionAndOrientation(self._body(block), moved, orientation)
        self._note("slip", f"block {block} shifted {shift * 1000:+.0f} mm along the fingers")

    def _drop_midway(self, block: str, waypoint: Waypoint) -> _Dropper:
        fraction = float(self.rng.uniform(0.25, 0.75))
        start = np.asarray(self.cell.controller.tool_pose()[0])
        dropper = _Dropper(self, block, start, np.asarray(waypoint.pose.position), fraction)
        self.cell.clock.drivers.append(dropper.step)
        return dropper

    def _nudge(self, block: str) -> None:
        body, client = self._body(block), self.cell.client
        position, orientation = client.getBasePositionAndOrientation(body)
        spec = self.cell.blocks[block]
        for _ in range(20):
            if self.rng.random() < 0.5:
                angle = float(self.rng.uniform(0, 2 * math.pi))
                distance = float(self.rng.uniform(0.010, 0.030))
                offset, turn = distance * np.array([math.cos(angle), math.sin(angle), 0.0]), 0.0
                detail = f"pushed {distance * 1000:.0f} mm"
            else:
                turn = math.radians(float(self.rng.uniform(10, 30))) * self.rng.choice([-1, 1])
                offset, detail = np.zeros(3), f"turned {math.degrees(turn):+.0f}°"
            target = np.asarray(position) + offset
            _, rotated = p.multiplyTransforms(
                (0, 0, 0), p.getQuaternionFromEuler((0, 0, turn)), (0, 0, 0), orientation
            )
            if self._free(block, target, p.getEulerFromQuaternion(rotated)[2], spec):
                client.resetBasePositionAndOrientation(body, target, rotated)
                client.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))
                self._note("nudge", f"block {block} {detail}")
                return

    def _free(self, block: str, position, yaw: float, spec) -> bool:
        """No other block's footprint at this height overlaps the block's at `position`."""
        half = (spec.size[0] / 2, spec.size[1] / 2)
        mine = rectangle(position[:2], half, yaw)
        for other, other_spec in self.cell.blocks.items():
            if other == block:
                continue
            pose, _ = self.cell.block_state(other)
            if abs(pose.z - position[2]) > (spec.size[2] + other_spec.size[2]) / 2 - 1e-3:
                continue
            theirs = rectangle(
                (pose.x, pose.y), (other_spec.size[0] / 2, other_spec.size[1] / 2), pose.yaw
            )
            if overlap_area(mine, theirs) > 0.0:
                return False
        return True

    # -- the camera --------------------------------------------------------------------------

    def capture(self) -> Frame:
        noisy = self._chance("noise")
        frame = self.cell.capture_frame(OTHER_LIGHT if noisy else None)
        if noisy:
            noise = self.rng.normal(0.0, NOISE_SIGMA, frame.rgb.shape)
            rgb = np.clip(frame.rgb + noise, 0, 255).astype(np.uint8)
            frame = Frame(rgb, frame.depth)
            # a look at the build uses the frame's depth alone, which the noise leaves be
            of_build = self._of_build()
            detail = f"frame under another light, noise sigma {NOISE_SIGMA:.0f}"
            self._note(
                "noise", detail + (" (a look at the build)" if of_build else ""), not of_build
            )
        # a miss is the detector's: it falls on the looks for loose blocks, not on the depth
        # of a look at the build
        if self._chance("miss") and not self._of_build():
            frame = self._paint_out(frame)
        return frame

    def _of_build(self) -> bool:
        """Whether the frame is a look at the build: from a slot's view, or a glance at the
        block just placed as the retreat from its slot ends."""
        return self._last_move == LOOK_AT_BUILD or self._last_move.startswith(RETREAT)

    def _paint_out(self, frame: Frame) -> Frame:
        """The frame with one block in view replaced by the table around it."""
        view, camera = self.cell.wrist_view(), self.cell.camera
        shown = []
        for block, spec in self.cell.blocks.items():
            hull = self._outline(block, spec, view, camera)
            inside = (hull >= 2).all() and (hull[:, 0] < camera.width - 2).all()
            if inside and (hull[:, 1] < camera.height - 2).all():
                shown.append((block, hull))
        if not shown:
            return frame
        block, hull = shown[int(self.rng.integers(len(shown)))]
        mask = np.zeros(frame.depth.shape, np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(hull).astype(np.int32)), 1)
        mask = cv2.dilate(mask, np.ones((9, 9), np.uint8)).astype(bool)
        ring = cv2.dilate(mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool) & ~mask
        rgb, depth = frame.rgb.copy(), frame.depth.copy()
        rgb[mask] = np.median(rgb[ring], axis=0).astype(np.uint8)
        depth[mask] = np.median(depth[ring])
        self._note("miss", f"block {block} painted out of the frame")
        return Frame(rgb, depth)

    def _outline(self, block: str, spec, view, camera) -> np.ndarray:
        pose, _ = self.cell.block_state(block)
        corners = rectangle((pose.x, pose.y), (spec.size[0] / 2, spec.size[1] / 2), pose.yaw)
        top, bottom = pose.z + spec.size[2] / 2, pose.z - spec.size[2] / 2
        points = [(x, y, z) for x, y in corners for z in (top, bottom)]
        return project(points, view, camera)


class _Dropper:
    """A physics-step driver that opens the fingers once the tool has come `fraction` of the
    way, letting the block fall, and closes them again (on nothing) a moment later, as a
    grip that gives way does."""

    def __init__(self, arm: FaultyManipulator, block, start, goal, fraction: float) -> None:
        self.arm, self.block, self.start, self.goal = arm, block, start, goal
        self.fraction = fraction
        self.released = False
        self.after = 0  # physics steps since the fingers opened
        self.closed = False
        self.noted: int | None = None  # the drop's place in the injected faults

    def step(self) -> None:
        cell = self.arm.cell
        if not self.released:
            here = np.asarray(cell.controller.tool_pose()[0])
            way = np.linalg.norm(self.goal - self.start)
            if way > 0 and np.linalg.norm(here - self.start) >= self.fraction * way:
                spec = cell.blocks[self.block]
                cell.gripper.command(min(spec.size[:2]) + DROP_OPENING)
                self.released = True
                self.arm._note("drop", f"block {self.block} let go {self.fraction:.0%} of the way")
                self.noted = len(self.arm.injected) - 1
            return
        if self.closed:
            return
        self.after += 1
        if self.after * cell.clock.physics_dt >= REGRIP_SECONDS:
            self._close()

    def _close(self) -> None:
        if self.released and not self.closed:
            self.arm.cell.gripper.command(0.0)
            self.closed = True
            self.arm._held = None

    def finish(self) -> None:
        """Stop driving (after the carry): the fingers are closed again whatever came. A
        block they closed on again before it fell out was not dropped: that fault had no
        effect."""
        drivers = self.arm.cell.clock.drivers
        if self.step in drivers:
            drivers.remove(self.step)
        self._close()
        if self.noted is not None and self.arm._between_fingers() == self.block:
            injected = self.arm.injected[self.noted]
            detail = f"{injected.detail}, and caught again as the fingers closed"
            self.arm.injected[self.noted] = replace(injected, detail=detail, effective=False)
