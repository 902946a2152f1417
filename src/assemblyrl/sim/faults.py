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
  and depth), as if the detector had not seen it; it changes nothing (it is not effective)
  where an earlier frame of the same search (the looks since the last pick began) showed
  that block whole.
- ``noise``: a camera frame is rendered under another light and gets Gaussian sensor noise.

And what a person in the cell does, as the recovery literature tests it (objects removed,
added, displaced; occlusion), from the person's own random stream:

- ``remove``: as the arm leaves a slot, a loose or placed block is taken out of the cell
  (what rested on it falls);
- ``add``: ... an extra block of one of the structure's sizes is dropped from 5 cm into the
  pick area (a spare: nothing wrong) or onto a placed block;
- ``displace``: ... a placed block, a covered one too, is moved 10-40 mm or turned 10-45
  degrees (what rests on it comes along or falls);
- ``occlude``: a hand covers a fifth to two fifths of one frame from a side, at 30-60 % of
  the scene's distance from the camera, in colour and depth.

Drops are physics (the fingers open); slips, nudges, displacements, removals and additions move
blocks directly, as disturbances from outside the robot (the physics takes it from there);
misses, noise and a hand change only the frame.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
import pybullet as p

from assemblyrl.backends.sim import SimManipulator
from assemblyrl.camera import Frame
from assemblyrl.errors import ConfigError
from assemblyrl.faults import FAULT_KINDS, SYMPTOMS  # noqa: F401  (the kinds: API)
from assemblyrl.perception import LOOK_AT_BUILD
from assemblyrl.sim.camera import Lighting, project
from assemblyrl.sim.world import Cell, sample_layout
from assemblyrl.skills import RELEASE, RETREAT, Motion, Waypoint
from assemblyrl.structures.geometry import overlap_area, rectangle
from assemblyrl.types import ActionResult, BlockSpec, Pose

#: a grip that gives way opens this much wider than the block (m) ...
DROP_OPENING = 0.01
#: ... and closes again this long after (s), the block gone
REGRIP_SECONDS = 0.15
NOISE_SIGMA = 12.0  # grey levels
PAD_HALF_WIDTH = 0.012  # m
HAND_COLOUR = (205, 150, 120)
#: a block dropped onto the build is seen where it came to rest this long after (s) ...
LANDING_SECONDS = 0.5
#: ... on the table if its lowest point is this low (m)
ON_TABLE = 0.004
OTHER_LIGHT = Lighting(direction=(-0.6, 0.4, 0.7), color=(1.0, 0.9, 0.8), ambient=0.45, diffuse=0.5)


@dataclass(frozen=True)
class Injected:
    """A fault that happened, its ground truth: its kind, the cell's timestep, what was done,
    and the block (the simulator's id) and slot it concerns, where it concerns one (a carried
    block's is the slot it is carried to; a frame's faults concern no slot)."""

    kind: str
    at_timestep: int
    detail: str
    #: whether it can change anything (noise on a frame only its depth is used from cannot)
    effective: bool = True
    block: str | None = None
    slot: str | None = None
    #: the other slots it concerns: an added block resting across the blocks of two
    slots: tuple[str, ...] = ()

    @property
    def concerns(self) -> tuple[str | None, ...]:
        """Every slot it concerns (`slot` first)."""
        return (self.slot, *self.slots)


#: the slot a move is for, as the skills name it ("carry block B1 above slot L1-a", "lower
#: block B1 into slot L1-a", "retreat from slot L1-a"): a fault's slot is the one the robot was
#: carrying its block to, or had just placed it in
SLOT_IN_LABEL = re.compile(r"slot (\S+)$")
#: how every pick begins ("open for block B1")
OPEN_FOR = "open for block"


class FaultyManipulator(SimManipulator):
    """`SimManipulator` that injects faults (see the module docstring)."""

    def __init__(
        self,
        cell: Cell,
        kinds,
        rate: float,
        rng: np.random.Generator,
        most: int | None = None,
        person: np.random.Generator | None = None,
        specs: Sequence[BlockSpec] = (),
        standing: Callable[[], dict[str, str]] | None = None,
    ) -> None:
        super().__init__(cell)
        self.kinds, self.rate, self.rng, self.most = frozenset(kinds), rate, rng, most
        #: a person's doings draw from their own stream (`person`), so that the arm's and the
        #: camera's faults fall where they did before these kinds came
        self.person = person if person is not None else np.random.default_rng(0)
        #: the sizes of block a person may add (the structure's)
        self.specs = tuple(specs) or (BlockSpec(),)
        self.injected: list[Injected] = []
        #: the slot each placed block was released in (the simulator's ids)
        self.in_slot: dict[str, str] = {}
        #: the blocks standing in a slot within tolerance now, with their slots (the scorer's
        #: truth): what a person finds placed; without it, where each block was released
        self.standing = standing or (lambda: dict(self.in_slot))
        self._added = 0
        #: blocks dropped onto the build, not yet seen to rest (their fault's index)
        self._landing: dict[str, int] = {}
        self._held: str | None = None  # the block between the fingers
        self._placed: str | None = None  # the block just released, until the retreat ends
        self._slipped: int | None = None  # the slip of the block held, its slot not yet known
        self._heading: str | None = None  # the slot the held block is carried to
        self._last_move = ""
        #: the blocks whole in a frame of a look for loose blocks since the last pick began
        #: (the frames of one search, as far as this arm can tell): a block an earlier frame
        #: of the search showed whole was seen already, and painting it out changes nothing
        self._in_view: set[str] = set()

    def _chance(self, kind: str, rng: np.random.Generator | None = None) -> bool:
        # every chance draws, whatever the kinds, so a kind's faults fall on the same chances
        # when other kinds are added (a person's from `self.person`)
        hit = bool((rng or self.rng).random() < self.rate) and kind in self.kinds
        return hit and (self.most is None or len(self.injected) < self.most)

    def _note(
        self,
        kind: str,
        detail: str,
        effective: bool = True,
        block: str | None = None,
        slot: str | None = None,
    ) -> None:
        at = self.cell.clock.timesteps
        self.injected.append(Injected(kind, at, detail, effective, block, slot))

    def _body(self, block: str) -> int:
        return self.cell.sim._bodies_idx[f"block:{block}"]

    # -- the arm -----------------------------------------------------------------------------

    def grip(self, width, label, min_hold=None, wait=True) -> ActionResult:
        result = super().grip(width, label, min_hold, wait)
        if label.startswith(OPEN_FOR):  # a new pick: for no slot until a carry names one
            self._heading = None
            self._in_view.clear()  # and the looks after it are another search
        if min_hold is not None and result.ok:
            self._held = self.cell.between_fingers()
            if self._held is not None and self._chance("slip"):
                self._slip(self._held)
        elif min_hold is None:  # the fingers open: a placement if they held a block and wait
            if self._held is not None and wait and label.startswith(RELEASE):
                self._placed = self._held
                if self._heading is not None:
                    self.in_slot[self._held] = self._heading
                else:  # let go elsewhere (set aside): in no slot now
                    self.in_slot.pop(self._held, None)
                if self._slipped is not None:  # the slipped block's slot is where it went
                    slip = self.injected[self._slipped]
                    self.injected[self._slipped] = replace(slip, slot=self._heading)
            self._held = None
            self._slipped = None
        return result

    def move(self, waypoint: Waypoint, following: Waypoint | None = None) -> ActionResult:
        carrying = waypoint.min_hold is not None and waypoint.motion is Motion.TRAVEL
        named = SLOT_IN_LABEL.search(waypoint.label)
        if named:  # a move for a slot (moves that name none, a release made again, keep it)
            self._heading = named.group(1)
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
                self._nudge(placed, self.in_slot.get(placed))
            self._person_acts()
        return result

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
        detail = f"block {block} shifted {shift * 1000:+.0f} mm along the fingers"
        self._note("slip", detail, block=block)
        self._slipped = len(self.injected) - 1

    def _drop_midway(self, block: str, waypoint: Waypoint) -> _Dropper:
        fraction = float(self.rng.uniform(0.25, 0.75))
        start = np.asarray(self.cell.controller.tool_pose()[0])
        goal = np.asarray(waypoint.pose.position)
        dropper = _Dropper(self, block, start, goal, fraction, self._heading)
        self.cell.clock.drivers.append(dropper.step)
        return dropper

    def _nudge(self, block: str, slot: str | None) -> None:
        body, client = self._body(block), self.cell.client
        position, orientation = client.getBasePositionAndOrientation(body)
        spec = self.cell.blocks[block]
        for _ in range(20):
            offset, turn, detail = _push_or_turn(self.rng, (0.010, 0.030), (10, 30), "pushed")
            target = np.asarray(position) + offset
            rotated = _turned(orientation, turn)
            if self._free(block, target, p.getEulerFromQuaternion(rotated)[2], spec):
                client.resetBasePositionAndOrientation(body, target, rotated)
                client.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))
                self._note("nudge", f"block {block} {detail}", block=block, slot=slot)
                return

    # -- a person in the cell ------------------------------------------------------------------

    def _person_acts(self) -> None:
        """As the arm leaves a slot, a person may take a block away, drop one in, or move a
        placed one (each at its own chance, from the person's stream)."""
        if self._chance("remove", self.person):
            self._remove()
        if self._chance("add", self.person):
            self._add()
        if self._chance("displace", self.person):
            self._displace()

    def _placed_blocks(self) -> dict[str, str]:
        """The blocks standing in the build now (not the one held), with their slots."""
        return {
            b: slot
            for b, slot in self.standing().items()
            if b in self.cell.blocks and b != self._held
        }

    def _remove(self) -> None:
        """A loose or a placed block taken out of the cell (what rested on it falls)."""
        blocks = [b for b in self.cell.blocks if b != self._held]
        if not blocks:
            return
        block = blocks[int(self.person.integers(len(blocks)))]
        # a placed block out of place is still one the robot believes placed
        slot = self._placed_blocks().get(block) or self.in_slot.get(block)
        self.in_slot.pop(block, None)
        where = f"from slot {slot}" if slot else "(a loose one)"
        self.cell.remove_block(block)
        self._note("remove", f"block {block} taken away {where}", block=block, slot=slot)

    def _add(self) -> None:
        """An extra block dropped from 5 cm into the pick area, or onto the build."""
        spec = self.specs[int(self.person.integers(len(self.specs)))]
        self._added += 1
        block = f"X{self._added}"
        placed = self._placed_blocks()
        if placed and self.person.random() < 0.5:
            under = list(placed)[int(self.person.integers(len(placed)))]
            pose, _ = self.cell.block_state(under)
            top = pose.z + self.cell.blocks[under].size[2] / 2
            yaw = float(self.person.uniform(-math.pi, math.pi))
            drop = Pose(pose.x, pose.y, top + spec.size[2] / 2 + 0.05, yaw)
            slot = placed[under]
            where = f"over block {under} in slot {slot}"
        else:
            occupied = [(self.cell.block_state(b)[0], s) for b, s in self.cell.blocks.items()]
            try:
                poses = sample_layout([spec], self.cell.layout, self.person, occupied=occupied)
            except ConfigError:  # no room left there for one more: the person keeps it
                self._added -= 1
                return
            drop = replace(poses[0], z=poses[0].z + 0.05)
            slot, where = None, "into the pick area"
        self.cell.add_block(block, spec, drop)
        # one in the pick area puts nothing wrong (a spare); one onto the build, if it stays
        # there (`_landed`, which names the slots of the blocks it came to rest on)
        self._note("add", f"block {block} dropped {where}", slot is not None, block, slot)
        if slot is not None:
            self._landing[block] = len(self.injected) - 1

    def _landed(self) -> None:
        """A block dropped onto the build that has come to rest puts something wrong only if
        it rests there, off the table; one that fell off is a spare (seen at a frame at least
        `LANDING_SECONDS` after the drop). One that stays concerns the slots of the standing
        blocks it rests on (not the one it was dropped over: from over a covered block it
        lands on those above)."""
        for block, index in list(self._landing.items()):
            fault = self.injected[index]
            waited = (self.cell.clock.timesteps - fault.at_timestep) * self.cell.clock.dt
            if waited < LANDING_SECONDS or block not in self.cell.blocks:
                continue
            del self._landing[block]
            lowest = self.cell.client.getAABB(self._body(block))[0][2]
            if lowest < ON_TABLE:
                detail = f"{fault.detail}, and fell off onto the table"
                self.injected[index] = replace(fault, detail=detail, effective=False)
                continue
            under = self._resting_on(block)
            if not under:  # on blocks out of place: the slot it was dropped over, still
                detail = f"{fault.detail}, and came to rest on no standing block"
                self.injected[index] = replace(fault, detail=detail)
                continue
            named = ", ".join(f"block {b} in slot {s}" for b, s in under)
            self.injected[index] = replace(
                fault,
                detail=f"{fault.detail}, resting on {named}",
                slot=under[0][1],
                slots=tuple(s for _, s in under[1:]),
            )

    def _resting_on(self, block: str) -> list[tuple[str, str]]:
        """The standing blocks `block` touches from above, highest first, with their slots."""
        body, client = self._body(block), self.cell.client
        lowest = client.getAABB(body)[0][2]
        under = []
        for other, slot in self._placed_blocks().items():
            if other == block or not client.getContactPoints(body, self._body(other)):
                continue
            top = client.getAABB(self._body(other))[1][2]
            if top <= lowest + 0.005:  # beneath it, not beside it
                under.append((top, other, slot))
        return [(b, s) for _, b, s in sorted(under, reverse=True)]

    def _displace(self) -> None:
        """A placed block (a covered one too) moved 10-40 mm or turned 10-45 degrees by hand
        (what rests on it comes along or falls)."""
        placed = self._placed_blocks()
        if not placed:
            return
        block = list(placed)[int(self.person.integers(len(placed)))]
        body, client = self._body(block), self.cell.client
        position, orientation = client.getBasePositionAndOrientation(body)
        offset, turn, detail = _push_or_turn(self.person, (0.010, 0.040), (10, 45), "moved")
        rotated = _turned(orientation, turn)
        client.resetBasePositionAndOrientation(body, np.asarray(position) + offset, rotated)
        client.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))
        slot = placed[block]
        self._note("displace", f"block {block} in slot {slot} {detail}", block=block, slot=slot)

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
        self._landed()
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
        elif "miss" in self.kinds and not self._of_build():  # (only a miss asks)
            self._in_view.update(block for block, _ in self._whole_in_view())
        if self._chance("occlude", self.person):
            frame = self._hand_over(frame)
        return frame

    def _hand_over(self, frame: Frame) -> Frame:
        """A hand between the camera and the scene, over a fifth to two fifths of the frame
        from one side: skin colour, at 30-60 % of the scene's distance from the camera (a
        depth sensor reads nothing of it nearer than its range)."""
        height, width = frame.depth.shape
        share = float(self.person.uniform(0.2, 0.4))
        side = int(self.person.integers(4))
        rows, cols = np.mgrid[0:height, 0:width]
        reach = {0: cols / width, 1: 1 - cols / width, 2: rows / height, 3: 1 - rows / height}
        # a rounded edge: the hand's outline wavers along the side it comes from
        along = (rows / height if side < 2 else cols / width) * math.pi * 2
        edge = share + 0.04 * np.sin(along * float(self.person.uniform(1, 3)))
        hand = reach[side] < edge
        rgb, depth = frame.rgb.copy(), frame.depth.copy()
        rgb[hand] = HAND_COLOUR
        near = float(self.person.uniform(0.3, 0.6)) * float(np.nanmedian(frame.depth))
        depth[hand] = near + self.person.normal(0.0, 0.002, int(hand.sum()))
        sensor = self.cell.depth_sensor
        if sensor is not None and near < sensor.min_range:
            depth[hand] = np.nan
        sides = ("left", "right", "top", "bottom")
        self._note("occlude", f"a hand over {share:.0%} of the frame from the {sides[side]}")
        return Frame(rgb, depth.astype(np.float32))

    def _of_build(self) -> bool:
        """Whether the frame is a look at the build: from a slot's view, or a glance at the
        block just placed as the retreat from its slot ends."""
        return self._last_move == LOOK_AT_BUILD or self._last_move.startswith(RETREAT)

    def _whole_in_view(self) -> list[tuple[str, np.ndarray]]:
        """The blocks whole in the camera's view now, with their outlines in the image."""
        view, camera = self.cell.wrist_view(), self.cell.camera
        shown = []
        for block, spec in self.cell.blocks.items():
            hull = self._outline(block, spec, view, camera)
            inside = (hull >= 2).all() and (hull[:, 0] < camera.width - 2).all()
            if inside and (hull[:, 1] < camera.height - 2).all():
                shown.append((block, hull))
        return shown

    def _paint_out(self, frame: Frame) -> Frame:
        """The frame with one block in view replaced by the table around it (a miss that
        changes nothing where an earlier frame of the search showed that block whole)."""
        shown = self._whole_in_view()
        if not shown:
            return frame
        block, hull = shown[int(self.rng.integers(len(shown)))]
        mask = np.zeros(frame.depth.shape, np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(hull).astype(np.int32)), 1)
        mask = cv2.dilate(mask, np.ones((9, 9), np.uint8)).astype(bool)
        ring = cv2.dilate(mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool) & ~mask
        rgb, depth = frame.rgb.copy(), frame.depth.copy()
        rgb[mask] = np.median(rgb[ring], axis=0).astype(np.uint8)
        depth[mask] = np.nanmedian(depth[ring])
        seen = block in self._in_view
        self._in_view.update(b for b, _ in shown if b != block)
        self._note("miss", f"block {block} painted out of the frame", not seen, block)
        return Frame(rgb, depth)

    def _outline(self, block: str, spec, view, camera) -> np.ndarray:
        pose, _ = self.cell.block_state(block)
        corners = rectangle((pose.x, pose.y), (spec.size[0] / 2, spec.size[1] / 2), pose.yaw)
        top, bottom = pose.z + spec.size[2] / 2, pose.z - spec.size[2] / 2
        points = [(x, y, z) for x, y in corners for z in (top, bottom)]
        return project(points, view, camera)


def _push_or_turn(rng: np.random.Generator, reach: tuple, turns: tuple, pushed: str):
    """A push `reach` (m, from-to) in a random direction or a turn `turns` (degrees) either
    way, at even odds: (offset, turn in rad, what was done in words)."""
    if rng.random() < 0.5:
        angle = float(rng.uniform(0, 2 * math.pi))
        distance = float(rng.uniform(*reach))
        offset = distance * np.array([math.cos(angle), math.sin(angle), 0.0])
        return offset, 0.0, f"{pushed} {distance * 1000:.0f} mm"
    turn = math.radians(float(rng.uniform(*turns))) * rng.choice([-1, 1])
    return np.zeros(3), turn, f"turned {math.degrees(turn):+.0f}°"


def _turned(orientation, turn: float):
    """`orientation` (a quaternion) turned by `turn` (rad) about the world's z."""
    _, rotated = p.multiplyTransforms(
        (0, 0, 0), p.getQuaternionFromEuler((0, 0, turn)), (0, 0, 0), orientation
    )
    return rotated


class _Dropper:
    """A physics-step driver that opens the fingers once the tool has come `fraction` of the
    way, letting the block fall, and closes them again (on nothing) a moment later, as a
    grip that gives way does."""

    def __init__(
        self, arm: FaultyManipulator, block, start, goal, fraction: float, slot: str | None
    ) -> None:
        self.arm, self.block, self.start, self.goal = arm, block, start, goal
        self.slot = slot  # the slot the block was carried to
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
                detail = f"block {self.block} let go {self.fraction:.0%} of the way"
                self.arm._note("drop", detail, block=self.block, slot=self.slot)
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
        if self.noted is not None and self.arm.cell.between_fingers() == self.block:
            injected = self.arm.injected[self.noted]
            detail = f"{injected.detail}, and caught again as the fingers closed"
            self.arm.injected[self.noted] = replace(injected, detail=detail, effective=False)
