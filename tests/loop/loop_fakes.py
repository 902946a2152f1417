"""A fake arm, fake eyes and a fake feeder for the loop's tests: no simulator, every move one
timestep, every failure scripted."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from assemblyrl.camera import Intrinsics, WristMount
from assemblyrl.loop import LoopSettings, Observers, RunConfig, assemble  # noqa: F401
from assemblyrl.perception import Inspection, Perception
from assemblyrl.structures import resolve_structure
from assemblyrl.structures.spec import Hand
from assemblyrl.types import ActionResult, BlockPose, Pose
from assemblyrl.vision.depth import TopEstimate
from assemblyrl.workcell import CellLayout


@dataclass
class FakeArm:
    """A `Manipulator` that moves instantly (one timestep a move) and can miss grasps."""

    empty_grasps: int = 0  # the first N grasps close on nothing
    empty_at: tuple = ()  # ... or these grasps (counted from 0)
    grasps: int = 0
    drops: tuple = ()  # the carries (counted from 0) that lose their block
    caught: int = 0  # the first N releases stop at 29 mm, a finger caught on the block
    caught_letting_go: int = 0  # ... and the first N blocks set aside, let go low
    caught_at: float = 0.029  # where caught fingers stop (m)
    blocked: int = 0  # the first N descents to a block stop 14 mm short, on something beside it
    blocked_descents: tuple = ()  # ... or these descents (counted from 0)
    descents: int = 0
    min_reach: float = 0.0  # poses nearer the base than this (m, horizontally) are out of reach
    held_wide: int = 0  # the first N grasps hold their block across 76 mm (along its length)
    stuck: float | None = None  # something is between the fingers this wide (m): they cannot
    # come in past it until they open wider than it
    stops: list = field(default_factory=list)  # the next move labelled each of these stops short
    carries: int = 0
    dt: float = 0.04
    base_position: tuple = (-0.6, 0.0, 0.0)
    intrinsics: Intrinsics = field(default_factory=Intrinsics)
    mount: WristMount = field(default_factory=WristMount)
    fingertip_depth: float = 0.0083
    # the Panda's fingers
    hand: Hand = field(default_factory=lambda: Hand(0.08, 0.3, 0.0083, 0.0011, 0.0162, 0.32, 0.022))
    pose: Pose = field(default_factory=lambda: Pose(-0.3, 0.0, 0.3, 0.0))
    width: float = 0.035
    log: list = field(default_factory=list)
    moved: list = field(default_factory=list)  # (label, pose) of every move

    def connect(self): ...

    def close(self): ...

    def __enter__(self):
        return self

    def __exit__(self, *exc): ...

    def move(self, waypoint, following=None) -> ActionResult:
        self.log.append(waypoint.label)
        self.moved.append((waypoint.label, waypoint.pose))
        descent = waypoint.label.startswith("descend to block")
        chosen = descent and self.descents in self.blocked_descents
        self.descents += descent
        if descent and (self.blocked or chosen):
            self.blocked -= not chosen
            self.pose = Pose(
                *waypoint.pose.position[:2], waypoint.pose.z + 0.014, waypoint.pose.yaw
            )
            failure = f"{waypoint.label}: the arm stopped 14.0 mm and 0.0 deg from its target"
            return ActionResult(waypoint.label, 1, failure, 0.014)
        if waypoint.label in self.stops:  # a push that meets something
            self.stops.remove(waypoint.label)
            self.pose = Pose(
                waypoint.pose.x - 0.003, *waypoint.pose.position[1:], waypoint.pose.yaw
            )
            failure = f"{waypoint.label}: the arm stopped 3.0 mm and 0.0 deg from its target"
            return ActionResult(waypoint.label, 1, failure, 0.003)
        self.pose = waypoint.pose
        if waypoint.min_hold is not None and waypoint.label.startswith("carry"):
            if self.carries in self.drops:
                self.width = 0.0
            self.carries += 1
        return ActionResult(waypoint.label, 1)

    def grip(self, width, label, min_hold=None, wait=True) -> ActionResult:
        self.log.append(label)
        if min_hold is not None:
            if self.grasps in self.empty_at:
                self.grasps += 1
                self.width = 0.0
                return ActionResult(label, 1, f"{label}: nothing was held", width=0.0)
            self.grasps += 1
            self.width = 0.0 if self.empty_grasps else (0.076 if self.held_wide else 0.025)
            self.stuck = 0.076 if self.held_wide and not self.empty_grasps else None
            self.held_wide -= bool(self.held_wide and not self.empty_grasps)
            if self.empty_grasps:
                self.empty_grasps -= 1
                return ActionResult(label, 1, f"{label}: nothing was held", width=0.0)
            return ActionResult(label, 1, width=self.width)
        caught = label.startswith("release") and self.caught
        caught_aside = label.startswith("let go") and self.caught_letting_go
        if caught or caught_aside:  # a finger pad catches on the block
            self.caught -= bool(caught)
            self.caught_letting_go -= bool(caught_aside)
            self.width = self.caught_at
            failure = (
                f"{label}: the fingers stopped at {self.caught_at * 1000:.1f} mm of "
                f"{width * 1000:.1f} mm asked for"
            )
            return ActionResult(label, 1, failure, width=self.width)
        if self.stuck is not None and width < self.stuck:  # they close in on it, and stop
            self.width = self.stuck
            failure = (
                f"{label}: the fingers stopped at {self.stuck * 1000:.1f} mm of "
                f"{width * 1000:.1f} mm asked for"
            )
            return ActionResult(label, 1, failure, width=self.width)
        self.width, self.stuck = width, None
        return ActionResult(label, 1, width=width)

    def gripper_width(self) -> float:
        return self.width

    def wait(self, seconds, label) -> ActionResult:
        return ActionResult(label, 1)

    def capture(self):
        raise AssertionError("the fake eyes never ask the camera")

    def tool_pose(self) -> Pose:
        return self.pose

    def joint_state(self) -> np.ndarray:
        return np.zeros(7)

    def reaches(self, pose) -> bool:
        return math.dist(pose.position[:2], self.base_position[:2]) >= self.min_reach


@dataclass
class FakeEyes:
    """A `StateSource` that sees what it is told: each look the next list of blocks (the last
    one again when they run out), each inspection the block where its slot is, or displaced."""

    looks: list
    misplaced: int = 0  # the first N inspections see the block 20 mm off
    noisy_looks: int = 0
    offsets: list = field(default_factory=list)  # then each inspection sees the block this far off
    fallen: list = field(default_factory=list)  # each look the next list of blocks on a side
    leaning: list = field(default_factory=list)  # each look the next list of leaning blocks
    clutter: list = field(default_factory=list)  # each look the next list of `Clutter`
    stable_ids = False
    seen: list = field(default_factory=list)
    then: list = field(default_factory=list)  # the move each view was told comes next
    views: list = field(default_factory=list)  # (slot's target, view) of each inspection's view
    hidden: list = field(default_factory=list)  # then how much of its block each inspection
    # sees hidden by something resting on it
    unlike: list = field(default_factory=list)  # then the `Unlike` patches each inspection
    # given the build believed sees (those of slots believed filled)
    look_unlike: list = field(default_factory=list)  # each look the `Unlike` patches it sees
    glances: bool = True  # whether a glance shows the block whole (else the frame cuts it)
    offset: float = 0.0  # where the last inspection saw its block (m off its slot, along x)
    glanced: tuple | None = None  # (the arm's log length, the slot) at the last glance
    looked_from: list = field(default_factory=list)  # the view of each look

    def look(self, backend, view, specs, known=(), build=None) -> Perception:
        self.looked_from.append(view)
        blocks = self.looks.pop(0) if len(self.looks) > 1 else self.looks[0]
        noisy = self.noisy_looks > 0
        self.noisy_looks -= noisy
        fallen = tuple(self.fallen.pop(0)) if self.fallen else ()
        leaning = tuple(self.leaning.pop(0)) if self.leaning else ()
        clutter = tuple(self.clutter.pop(0)) if self.clutter else ()
        odd = tuple(self.look_unlike.pop(0)) if self.look_unlike else ()
        return Perception(
            tuple(blocks),
            noisy=noisy,
            timesteps=2,
            unlike=tuple(u for u in odd if build and u.slot in build),
            fallen=fallen,
            leaning=leaning,
            clutter=clutter,
        )

    def inspect(self, backend, view, target, spec, beside, then=None, build=None) -> Inspection:
        if view is not None:
            backend.move_count = getattr(backend, "move_count", 0) + 1
            self.then.append(then)
            self.views.append((target, view))
        glanced = self.glanced == (len(backend.log), target)  # the arm has not moved since
        if view is not None and glanced:
            offset = self.offset  # where the glance just before saw it
        else:  # a glance (each placement's first inspection), or a look again at the build
            offset = 0.02 if self.misplaced else (self.offsets.pop(0) if self.offsets else 0.0)
            self.misplaced -= self.misplaced > 0
            self.offset = offset
        self.glanced = (len(backend.log), target) if view is None else None
        pose = Pose(target.x + offset, target.y, target.z, target.yaw)
        self.seen.append(pose)
        cut = view is None and not self.glances
        estimate = TopEstimate(pose, 0.0, (0.075, 0.025), 500, cut)
        hidden = self.hidden.pop(0) if self.hidden else 0.0
        # a slot the test says the frame shows otherwise than believed, while it is believed
        odd = (
            tuple(u for u in self.unlike.pop(0) if u.slot in build) if self.unlike and build else ()
        )
        return Inspection(estimate, timesteps=0 if view is None else 3, hidden=hidden, unlike=odd)


STRUCTURE = resolve_structure("tower:1")  # two slots, L1-a then L1-b


def blocks(*ids) -> list[BlockPose]:
    return [BlockPose(b, Pose(-0.2 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in enumerate(ids)]


def run(arm=None, eyes=None, structure=STRUCTURE, **config):
    arm = arm or FakeArm()
    eyes = eyes or FakeEyes([blocks("D1", "D2")])
    verdicts = []
    done = assemble(
        RunConfig(structure, state="vision", **config),
        arm,
        eyes,
        np.random.default_rng(0),
        observers=Observers(on_inspected=verdicts.append),
    )
    return done, arm, eyes, verdicts


def logged_moves(arm: FakeArm) -> list:
    """Record every waypoint the fake arm is sent."""
    poses, move = [], arm.move
    arm.move = lambda waypoint, following=None: (poses.append(waypoint), move(waypoint))[1]
    return poses


@dataclass
class FakeFeeder:
    """A `Feeder` that notes each refill and what the arm had done by then."""

    arm: FakeArm
    failure: str | None = None
    refills: list = field(default_factory=list)  # (slots, labels of the carries done so far)

    def refill(self, slots):
        carried = [label for label in self.arm.log if label.startswith("lower block")]
        self.refills.append((tuple(slots), carried))
        return self.failure


#: a pick area that holds one default block at a time: tower:1's two come in two batches
ONE_AT_A_TIME = CellLayout(pick_size=(0.13, 0.08))


CLEAR_Z = 0.1  # the slides' travel height in the unit tests below
