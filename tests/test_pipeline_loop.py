"""The closed loop against a fake arm and fake eyes, no simulator: what it does when all goes
well, and how it recovers when a grasp is empty, a block is dropped or misplaced, a look
misses a block or is noisy; and that `pipeline` never imports the simulator."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import assemblyrl.pipeline as pipeline
from assemblyrl.camera import Intrinsics, WristMount, camera_pose
from assemblyrl.perception import Clutter, Inspection, Leaned, Perception
from assemblyrl.pipeline import MAX_ATTEMPTS, Observers, RunConfig, assemble
from assemblyrl.structures import resolve_structure
from assemblyrl.structures.spec import Hand
from assemblyrl.types import ActionResult, BlockPose, BlockSpec, Pose
from assemblyrl.viewpoints import inspection_view
from assemblyrl.vision.depth import TopEstimate
from assemblyrl.workcell import CellLayout

SRC = Path(pipeline.__file__).parent


def test_pipeline_imports_nothing_from_the_simulator():
    tree = ast.parse((SRC / "pipeline.py").read_text())
    imported = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert imported and not [m for m in imported if m.startswith(("assemblyrl.sim", "pybullet"))]
    # nor through what it imports
    code = (
        "import sys, assemblyrl.pipeline; "
        "print(sorted(m for m in sys.modules if m.startswith(('assemblyrl.sim', 'pybullet'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@dataclass
class FakeArm:
    """A `Manipulator` that moves instantly (one timestep a move) and can miss grasps."""

    empty_grasps: int = 0  # the first N grasps close on nothing
    drops: tuple = ()  # the carries (counted from 0) that lose their block
    caught: int = 0  # the first N releases stop at 29 mm, a finger caught on the block
    caught_letting_go: int = 0  # ... and the first N blocks set aside, let go low
    caught_at: float = 0.029  # where caught fingers stop (m)
    blocked: int = 0  # the first N descents to a block stop 14 mm short, on something beside it
    blocked_descents: tuple = ()  # ... or these descents (counted from 0)
    descents: int = 0
    min_reach: float = 0.0  # poses nearer the base than this (m, horizontally) are out of reach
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
            self.width = 0.0 if self.empty_grasps else 0.025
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
        self.width = width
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
    glances: bool = True  # whether a glance shows the block whole (else the frame cuts it)
    offset: float = 0.0  # where the last inspection saw its block (m off its slot, along x)
    glanced: tuple | None = None  # (the arm's log length, the slot) at the last glance

    def look(self, backend, view, specs, known=()) -> Perception:
        blocks = self.looks.pop(0) if len(self.looks) > 1 else self.looks[0]
        noisy = self.noisy_looks > 0
        self.noisy_looks -= noisy
        fallen = tuple(self.fallen.pop(0)) if self.fallen else ()
        leaning = tuple(self.leaning.pop(0)) if self.leaning else ()
        clutter = tuple(self.clutter.pop(0)) if self.clutter else ()
        return Perception(
            tuple(blocks),
            noisy=noisy,
            timesteps=2,
            fallen=fallen,
            leaning=leaning,
            clutter=clutter,
        )

    def inspect(self, backend, view, target, spec, beside, then=None) -> Inspection:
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
        return Inspection(estimate, timesteps=0 if view is None else 3, hidden=hidden)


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


def test_all_goes_well_each_block_is_carried_once_and_judged_in_place():
    done, _, _, verdicts = run()
    assert done.failure is None and done.recoveries == () and done.extra_timesteps == 0
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", True), ("L1-b", True)]
    kinds = [s.kind for s in done.steps]
    assert kinds == ["look", "carry", "inspect", "carry", "inspect"]
    assert done.timesteps == sum(s.timesteps for s in done.steps)


def test_a_glance_that_settles_the_block_costs_no_move():
    eyes = FakeEyes([blocks("D1", "D2")])
    done, arm, _, verdicts = run(eyes=eyes)
    assert done.failure is None and [v.ok for v in verdicts] == [True, True]
    assert eyes.then == [] and getattr(arm, "move_count", 0) == 0
    assert [s.timesteps for s in done.steps if s.kind == "inspect"] == [0, 0]


def test_a_view_follows_a_glance_that_cannot_settle_the_block_on_the_way_to_the_next_carry():
    eyes = FakeEyes([blocks("D1", "D2")], glances=False)
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None and [v.ok for v in verdicts] == [True, True]
    first, last = eyes.then
    # after L1-a comes the travel above D2; after the last slot nothing (the arm stops)
    assert first is not None and first.label == "move above block D2" and last is None
    # a glance the frame cut is the price of glancing, not a recovery
    assert done.extra_timesteps == 0 and done.recoveries == ()


def test_a_glance_near_the_tolerance_is_checked_from_the_view():
    # 8 mm off: within the 10 mm tolerance, but not by the glance's 3 mm to spare
    eyes = FakeEyes([blocks("D1", "D2")], offsets=[0.008, 0.0])
    done, _, _, verdicts = run(eyes=eyes)
    assert done.failure is None and len(eyes.then) == 1
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", True), ("L1-b", True)]


def test_without_inspection_the_loop_is_the_papers_open_loop():
    done, _, _, verdicts = run(inspect=False)
    assert done.failure is None and verdicts == []
    assert [s.kind for s in done.steps] == ["look", "carry", "carry"]


def test_an_empty_grasp_looks_again_and_plans_again():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, arm, _, _ = run(arm=FakeArm(empty_grasps=1), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["empty grasp"]
    looks = [s for s in done.steps if s.kind == "look"]
    assert [s.slot for s in looks] == ["", "L1-a", ""]  # look, rise from the block, look
    # the block is carried again, into the same slot, with ids from the second look
    assert done.order == (("D1/2", "L1-a"), ("D2/2", "L1-b"))
    assert done.extra_timesteps > 0
    assert "rise to look again" in arm.log  # up from the block before travelling to look


def test_a_blocked_descent_looks_again_and_grips_the_block_off_centre():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, arm, _, _ = run(arm=FakeArm(blocked=1), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["blocked"]
    assert done.order == (("D1/2", "L1-a"), ("D2/2", "L1-b"))
    (block,) = [b for b in blocks("D1") if b.id == "D1"]
    descents = [pose for label, pose in arm.moved if label == "descend to block D1/2"]
    # a quarter of its 75 mm length along its axis, away from D2 (which lies at +x)
    axis = np.array([np.cos(0.3), np.sin(0.3)])
    shift = np.asarray(descents[0].position[:2]) - np.asarray(block.pose.position[:2])
    assert shift @ axis == pytest.approx(-0.01875) and abs(shift @ [-axis[1], axis[0]]) < 1e-9
    # and it goes into its slot centred: the tool over the slot is as far off its centre
    slot = RunConfig(STRUCTURE).layout.slot_pose(STRUCTURE.slot("L1-a"))
    (release,) = [pose for label, pose in arm.moved if label == "lower block D1/2 into slot L1-a"]
    assert np.hypot(release.x - slot.x, release.y - slot.y) == pytest.approx(0.01875)


def test_a_blocked_block_waits_while_the_others_fill_the_slots():
    eyes = FakeEyes([blocks("D1", "D2", "D3")])
    done, *_ = run(arm=FakeArm(blocked=1), eyes=eyes)
    assert done.failure is None and [r.trigger for r in done.recoveries] == ["blocked"]
    assert done.order == (("D2/2", "L1-a"), ("D3/2", "L1-b"))


def test_a_dropped_block_is_looked_for_and_carried_again():
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    done, *_ = run(arm=FakeArm(drops=(0,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped"]
    assert "slipped out" in done.recoveries[0].detail


def test_a_drop_that_knocks_a_placed_block_empties_its_slot_and_plans_it_again():
    # the second carry drops its block; the look at the build that follows finds L1-a's block
    # 30 mm off: that slot is filled again, from the next look's blocks
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")], offsets=[0.0, 0.03])
    done, _, _, verdicts = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "knocked"]
    assert "ended 30.0 mm from its slot" in done.recoveries[1].detail
    assert [(v.slot, v.ok) for v in verdicts] == [
        ("L1-a", True),
        ("L1-a", False),
        ("L1-a", True),
        ("L1-b", True),
    ]
    assert {s for _, s in done.order[-2:]} == {"L1-a", "L1-b"}


def test_a_misplaced_block_is_picked_from_where_it_is_seen_and_placed_again():
    eyes = FakeEyes([blocks("D1", "D2")], misplaced=1)
    done, arm, _, verdicts = run(eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["misplaced"]
    assert "ended 20.0 mm from its slot" in done.recoveries[0].detail
    assert [(v.slot, v.ok) for v in verdicts] == [("L1-a", False), ("L1-a", True), ("L1-b", True)]
    # the second carry of D1 starts where the inspection saw it, 20 mm off the slot
    descents = [label for label in arm.log if label.startswith("descend to block D1")]
    assert len(descents) == 2
    assert done.order == (("D1", "L1-a"), ("D1", "L1-a"), ("D2", "L1-b"))


def test_a_block_misplaced_every_time_gives_up_after_the_attempts_with_the_reason():
    eyes = FakeEyes([blocks("D1", "D2")], misplaced=100)
    done, *_ = run(eyes=eyes)
    assert done.failure.startswith(f"slot L1-a: {MAX_ATTEMPTS} carries failed")
    assert "from its slot" in done.failure
    assert len(done.order) == MAX_ATTEMPTS


def test_a_look_that_misses_a_block_looks_again():
    eyes = FakeEyes([blocks("D1"), blocks("D1"), blocks("D1"), blocks("D1", "D2")])
    done, *_ = run(eyes=eyes)
    assert done.failure is None
    # the pick area's view is short: the search goes on to the other two views, in vain,
    # then a second search sees both
    assert [r.trigger for r in done.recoveries] == ["too few blocks"] * 3
    assert "need 1 of size 75 x 25 x 15 mm more" in done.recoveries[0].detail
    assert [s.kind for s in done.steps].count("look") == 4


def test_blocks_never_all_seen_fail_with_what_is_missing():
    done, *_ = run(eyes=FakeEyes([blocks("D1")]))
    assert done.failure.startswith(
        f"after {pipeline.MAX_LOOKS} looks the empty slots need 1 of size 75 x 25 x 15 mm"
    )
    assert done.order == ()


def test_a_noisy_frame_is_taken_again():
    done, *_ = run(eyes=FakeEyes([blocks("D1", "D2")], noisy_looks=1))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["noisy image"]


def test_blocks_seen_where_placed_ones_are_believed_are_not_loose():
    # the second carry drops its block; the look that follows sees the placed one as well
    placed = BlockPose("D9", Pose(-0.2, 0.125, 0.0075, 0.0))  # where slot L1-a's block is
    eyes = FakeEyes([blocks("D1", "D2"), [placed, *blocks("D2")]])
    done, *_ = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped"]
    assert done.order == (("D1", "L1-a"), ("D2/2", "L1-b"))  # D9 is not taken for loose


def test_a_block_seen_on_its_side_is_pushed_over_and_looked_for_again():
    lying = BlockPose("D2", Pose(-0.1, -0.2, 0.0125, 0.0))
    looks = [blocks("D1")] * 3 + [blocks("D1", "D2")]  # a whole search without D2, then D2
    done, arm, *_ = run(eyes=FakeEyes(looks, fallen=[[lying]] * 3))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("fallen") == 1
    pushes = [i for i, label in enumerate(arm.log) if label == "push block D2 over"]
    assert len(pushes) == 1
    # closed fingers come down beside the block, then push it across its narrow side
    assert arm.log[pushes[0] - 1] == "come down beside block D2"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def logged_moves(arm: FakeArm) -> list:
    """Record every waypoint the fake arm is sent."""
    poses, move = [], arm.move
    arm.move = lambda waypoint, following=None: (poses.append(waypoint), move(waypoint))[1]
    return poses


def test_a_block_on_its_side_beside_a_placed_one_is_not_pushed_over_onto_it():
    # D2 is dropped and lands on a side 10 mm from L1-a's block (y = 0.125, along x): there is
    # no room for the fingers between them, and pushed from the other side it would tip onto
    # that block (it lands 20 mm across); nor for a finger to grip it across its thickness:
    # it is slid along, clear of that block
    lying = BlockPose("D2", Pose(-0.2, 0.095, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,))
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "come down beside block D2" not in arm.log and "slide block D2 along" in arm.log
    assert "no room beside it" in next(r.detail for r in done.recoveries if r.trigger == "fallen")


def test_a_block_lying_turned_against_the_build_is_gripped_at_its_far_end():
    # D2, dropped, lies turned 16 degrees against L1-a's block, 1 mm from it at its -x end:
    # the open fingers come down clear of that block only a third of its length toward +x
    turned = BlockPose("D2", Pose(-0.18, 0.089, 0.0075, math.radians(-16)))
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes([blocks("D1", "D2"), [turned]]))
    assert done.failure is None and [r.trigger for r in done.recoveries] == ["dropped"]
    (descent,) = [w.pose for w in sent if w.label == "descend to block D2/2"]
    third = 0.075 / 3
    c, s = math.cos(turned.pose.yaw), math.sin(turned.pose.yaw)
    assert descent.x == pytest.approx(turned.pose.x + third * c)
    assert descent.y == pytest.approx(turned.pose.y + third * s)


def test_a_block_gripped_beside_the_build_is_followed_by_a_look_at_the_build():
    # D2, dropped, lies flat 2.5 mm from L1-a's block, along it: the open fingers cannot come
    # down clear of that block, and this arm (reaching no nearer its base than 0.36 m) cannot
    # slide it clear either way. The slots need it, so it is gripped all the same; once it is
    # placed the robot looks at the build again, for what the fingers knocked
    near = BlockPose("D2", Pose(-0.21, 0.0975, 0.0075, 0.0))
    l1a, l1b = Pose(-0.2, 0.125, 0.0075, 0.0), Pose(-0.2, 0.175, 0.0075, 0.0)
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near]])
    arm = FakeArm(drops=(1,), min_reach=0.36)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and "slide block D2/2 along" not in arm.log
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped"]
    assert "gripped beside the build" in done.recoveries[1].detail
    # L1-a after the drop; L1-b's glance; then both again
    assert eyes.seen == [l1a, l1a, l1b, l1a, l1b]
    # the look again finds L1-a's block knocked 20 mm: it is carried again
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near]], offsets=[0.0, 0.0, 0.0, 0.02])
    arm = FakeArm(drops=(1,), min_reach=0.36)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped", "knocked"]
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L1-a"]
    # the fingers come down on something there and stop: they rise, and L1-a is looked at
    # again before the next look for the blocks
    eyes = FakeEyes([blocks("D1", "D2"), [near], [near], [near]])
    arm = FakeArm(drops=(1,), min_reach=0.36, blocked_descents=(2,))
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "blocked", "cramped"]
    assert eyes.seen[:3] == [l1a, l1a, l1a]  # after the drop; after the blocked descent


def test_a_block_on_its_side_the_arm_cannot_push_over_is_not_pushed():
    # D2 lands on a side in the open, 0.22 m from the base: the arm reaches no nearer than
    # 0.25 m, so it is not pushed over (the rise from it would take a joint past its limit)
    lying = BlockPose("D2", Pose(-0.38, 0.0, 0.0125, 0.0))
    looks = lambda: [blocks("D1", "D2"), [], [], [], blocks("D2")]  # noqa: E731
    eyes = FakeEyes(looks(), fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,), min_reach=0.25)
    done, *_ = run(arm=arm, eyes=eyes)
    assert "come down beside block D2" not in arm.log
    fallen = next(r.detail for r in done.recoveries if r.trigger == "fallen")
    assert fallen == "block D2 lies on a side, where the arm cannot push it over"
    # the same block 0.3 m from the base is pushed over
    far = BlockPose("D2", Pose(-0.3, 0.0, 0.0125, 0.0))
    eyes = FakeEyes(looks(), fallen=[[], [far], [far], [far]])
    arm = FakeArm(drops=(1,), min_reach=0.25)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and "push block D2 over" in arm.log


def test_a_block_on_its_side_against_a_placed_one_is_slid_along_it_clear_then_pushed_over():
    # D2 lies on its side 3 mm from L1-a's block, along it: no room for a finger between them
    # to push it over or grip it across its thickness; it is slid along its length until its
    # end is 30 mm past that block, and the next look, seeing it there, pushes it over
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    slid = BlockPose("D2", Pose(-0.21 - 0.095, 0.1025, 0.0125, 0.0))
    # a search looks from the three look views: D2 is seen on its side from each
    looks = [blocks("D1", "D2"), *[[]] * 6, blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], *[[lying]] * 3, *[[slid]] * 3])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    slides = [w.pose for w in sent if w.label == "slide block D2 along"]
    assert len(slides) == 1 and "push block D2 over" in arm.log
    assert arm.log.index("slide block D2 along") < arm.log.index("push block D2 over")
    # along x the shorter way, -x: L1-a's block spans x -0.2375..-0.1625, D2 -0.2475..-0.1725
    detail = next(r.detail for r in done.recoveries if "slid" in r.detail)
    assert "slid 95 mm along" in detail  # its trailing end 30 mm past x -0.2375
    # the fingers come down 10 mm beyond its +x end, overhang it away from the placed block
    # only, and push it 95 mm on
    (down,) = [w.pose for w in sent if w.label == "come down beyond block D2"]
    assert down.x - 0.0375 > lying.pose.x and down.y < lying.pose.y
    assert down.x - slides[0].x == pytest.approx(0.01 + 0.095) and slides[0].y == down.y


def test_a_slide_or_a_push_over_that_stops_short_rises_and_looks_again():
    # as in the test above, D2 on its side against L1-a's block is slid clear, then pushed
    # over; each push stops 3 mm short (the block met something): the arm rises from it and
    # the next look tells where the block is
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    slid = BlockPose("D2", Pose(-0.21 - 0.095, 0.1025, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), *[[]] * 6, blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], *[[lying]] * 3, *[[slid]] * 3])
    arm = FakeArm(drops=(1,), stops=["slide block D2 along", "push block D2 over"])
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None and not arm.stops
    blocked = [r.detail for r in done.recoveries if r.trigger == "blocked"]
    assert [d.split(":")[0] for d in blocked] == ["slide block D2 along", "push block D2 over"]
    for push in ("slide block D2 along", "push block D2 over"):
        assert arm.log[arm.log.index(push) + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_flat_block_the_fingers_cannot_come_down_beside_is_slid_clear_before_its_carry():
    # D2, dropped, lies flat 2.5 mm from L1-a's block, along it: the fingers closing across
    # it would come down on that block wherever they grip it; it is slid clear, looked for
    # again and carried from there
    near = BlockPose("D2", Pose(-0.21, 0.0975, 0.0075, 0.0))
    slid = BlockPose("D2", Pose(-0.305, 0.0975, 0.0075, 0.0))
    looks = [blocks("D1", "D2"), [near], [slid]]  # a search stops at the view that sees it
    arm = FakeArm(drops=(1,))
    done, *_ = run(arm=arm, eyes=FakeEyes(looks))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "cramped"]
    assert "flat, slid 95 mm along" in done.recoveries[1].detail
    slide = arm.log.index("slide block D2/2 along")
    assert arm.log.index("descend to block D2/3") > slide  # the block seen after the slide
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_resting_on_a_placed_one_is_not_taken_for_it():
    placed = Pose(-0.12, 0.15, 0.0075, 0.0)
    on_it = Pose(-0.114, 0.16, 0.0225, 0.2)  # one course up, 12 mm over
    assert not pipeline.same_place(on_it, placed)
    assert pipeline.same_place(Pose(-0.114, 0.16, 0.011, 0.2), placed)  # 3.5 mm up: that one


def test_a_block_on_its_side_is_not_pushed_over_onto_a_loose_block():
    lying = BlockPose("D2", Pose(-0.2, 0.0, 0.0125, 0.0))
    assert pipeline._push_room(lying, 1, []) and pipeline._push_room(lying, -1, [])
    # side +1 tips it toward -y, where it lands 20 mm over: a loose block lies there
    loose = [(Pose(-0.2, -0.045, 0.0075, 0.0), BlockSpec())]
    assert pipeline.tipped_pose(lying.pose, lying.spec, 1).y == pytest.approx(-0.02)
    assert not pipeline._push_room(lying, 1, [], loose)
    assert pipeline._push_room(lying, -1, [], loose)


CLEAR_Z = 0.1  # the slides' travel height in the unit tests below


def test_a_slide_needs_a_standing_block_beside_and_room_for_the_fingers_behind():
    spec = BlockSpec()
    hand = FakeArm().hand
    beside = [(Pose(-0.2, 0.125, 0.0075, 0.0), spec)]
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    plan = pipeline._slide_plan(lying, beside, beside, hand, CLEAR_Z)
    assert plan.direction == -1 and plan.distance == pytest.approx(0.095)
    assert plan.away == pytest.approx((0.0, -1.0))
    # the closed fingers come down beyond its +x end, overhanging it away from the placed block
    down = plan.waypoints[pipeline.SLIDE_DESCENT].pose
    assert down.x > lying.pose.x + 0.0375 and down.y < lying.pose.y
    alone = BlockPose("D2", Pose(-0.21, 0.05, 0.0125, 0.0))  # nothing within 30 mm
    assert pipeline._slide_plan(alone, beside, beside, hand, CLEAR_Z) is None
    # a standing block where the fingers would come down behind it, that way: the other way
    behind = [*beside, (Pose(-0.21 + 0.075, 0.1025, 0.0075, 0.0), spec)]
    assert pipeline._slide_plan(lying, behind, behind, hand, CLEAR_Z).direction == 1


def test_a_slide_goes_the_way_that_leaves_the_block_where_the_arm_reaches_it():
    # the shorter way, -x, would leave the block's centre at (-0.305, 0.1025), 0.312 m from the
    # base at (-0.6, 0): an arm that reaches no nearer than 0.33 m slides it the longer way, +x
    # (every pose of that 0.34 m or more away), and one that reaches no nearer than 0.5 m has
    # no way at all (the fingers come down 0.35 m away)
    spec, hand = BlockSpec(), FakeArm().hand
    beside = [(Pose(-0.2, 0.125, 0.0075, 0.0), spec)]
    lying = BlockPose("D2", Pose(-0.21, 0.1025, 0.0125, 0.0))
    assert pipeline._slide_plan(lying, beside, beside, hand, CLEAR_Z).direction == -1
    for nearest, direction in ((0.33, 1), (0.5, None)):
        reaches = FakeArm(min_reach=nearest).reaches
        plan = pipeline._slide_plan(lying, beside, beside, hand, CLEAR_Z, reaches)
        assert (plan and plan.direction) == direction


def test_a_release_caught_twice_on_the_block_rises_and_looks_again():
    # both openings stop at 26 mm, on the 25 mm block: the arm rises from it all the same,
    # looks at the build and for the blocks, and carries what it finds
    eyes = FakeEyes([blocks("D1", "D2"), blocks("D1", "D2")])
    arm = FakeArm(caught=2, caught_at=0.026)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked", "release blocked"]
    again = arm.log.index("release block D1 again")
    assert arm.log[again + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_finger_caught_letting_go_of_a_block_set_aside_rises_and_looks_again():
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1,), caught_letting_go=1)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    assert "release blocked" in [r.trigger for r in done.recoveries]
    let_go = arm.log.index("let go of block D2")
    assert arm.log[let_go + 1] == "rise to look again"
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_on_its_side_is_pushed_over_only_where_it_lands_clear():
    placed = [(Pose(-0.2, 0.125, 0.0075, 0.0), BlockSpec())]
    far = BlockPose("D2", Pose(-0.2, 0.03, 0.0125, 0.0))  # 95 mm from the placed block
    # 62 mm: the fingers fit on either side, but pushed toward the placed block it would land
    # 17 mm from it (its centre 20 mm over, its near side half its 25 mm width from that)
    near = BlockPose("D2", Pose(-0.2, 0.063, 0.0125, 0.0))
    assert pipeline._push_room(far, 1, placed) and pipeline._push_room(far, -1, placed)
    sides = [side for side in (1, -1) if pipeline._push_room(near, side, placed)]
    assert len(sides) == 1
    landed = pipeline.tipped_pose(near.pose, near.spec, sides[0])
    assert landed.y < near.pose.y  # the push that tips it away from the placed block


def test_something_no_block_explains_standing_high_is_gripped_at_its_top_and_let_go_high():
    # D2 is dropped and lands on its end: a look sees no block, but something 75 mm high and
    # 15 mm wide at its top. It is gripped 10 mm below its top, lifted a block's length
    # higher than a carry travels (it may hang by its whole length) and let go half a
    # length higher than low over a clear spot, so it falls over; the next look finds it flat
    standing = Clutter(Pose(-0.25, 0.0, 0.075, 0.3), 0.015, 0.004)
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, clutter=[[], [standing], [standing], [standing]])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "clutter" in [r.trigger for r in done.recoveries]
    (grip,) = [w.pose for w in sent if w.label == "descend to block clutter"]
    assert grip.position[:2] == pytest.approx((-0.25, 0.0)) and grip.z < 0.075
    (aside,) = [w.pose for w in sent if w.label == "carry block clutter aside"]
    (carry,) = [w.pose for w in sent if w.label == "carry block D1 above slot L1-a"]
    assert aside.z >= carry.z + 0.075
    (let_go,) = [w.pose for w in sent if w.label == "lower block clutter"]
    # its lowest point may be a block's length below the fingers: let go half a length up
    assert let_go.z >= 0.075 + 0.075 / 2
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_that_falls_on_its_way_aside_is_noticed_and_looked_for_where_it_fell():
    # as below, D2 leans after a drop and is carried aside; on that carry too it slips out:
    # the robot notices (a fault it would otherwise not be matched to) and looks again
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1, 2))
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    dropped = [(r.slot, r.block) for r in done.recoveries if r.trigger == "dropped"]
    assert dropped == [("L1-b", "D2"), (None, "D2")]
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_leaning_block_is_set_down_flat_where_there_is_room_and_looked_for_again():
    # D2 leans 30 degrees against L1-a's block after a drop
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]  # a whole search without D2 flat
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning]]))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("leaning") == 1
    at = arm.log.index("grasp block D2")
    assert arm.log[at - 1] == "descend to block D2" and "carry block D2 aside" in arm.log[at:]
    down = next(w.pose for w in sent if w.label == "lower block D2")
    # let go low over the pick area, clear of the other loose block (D1 is at x -0.2)
    length, height, tilt = 0.075, 0.015, math.radians(30)
    lowest = length / 2 * math.sin(tilt) + height / 2 * math.cos(tilt)
    assert down.z == pytest.approx(0.006 + lowest + 0.003, abs=1e-6)
    assert abs(down.y + 0.2) <= 0.135 and math.dist(down.position[:2], (-0.2, -0.2)) > 0.075
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_block_on_its_side_with_no_room_to_push_it_is_set_down_where_there_is(monkeypatch):
    # D2 lies on a side where no side is free to push from (the room check says so), with
    # room for the fingers to grip it across its thickness
    lying = BlockPose("D2", Pose(-0.2, 0.0, 0.0125, 0.0))
    looks = [blocks("D1", "D2"), [], [], [], blocks("D2")]
    eyes = FakeEyes(looks, fallen=[[], [lying], [lying], [lying]])
    arm = FakeArm(drops=(1,))
    sent = logged_moves(arm)
    monkeypatch.setattr(pipeline, "_room", lambda point, known: False)
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    assert "push block D2 over" not in arm.log and "carry block D2 aside" in arm.log
    aside = next(i for i, w in enumerate(sent) if w.label == "carry block D2 aside")
    descent = sent[aside - 2]
    assert descent.label == "descend to block D2"
    assert descent.pose.z == pytest.approx(0.0125 + 0.006)  # gripped across its thickness
    down = next(w.pose for w in sent if w.label == "lower block D2")
    assert down.z == pytest.approx(0.006 + 0.0125 + 0.003)  # set down on its side, low


def test_a_block_resting_on_another_is_set_aside_when_a_block_is_missing():
    # D1 was dropped onto D2, hiding it: a whole search sees only D1, one block up
    on_top = BlockPose("D1", Pose(-0.1, -0.2, 0.0225, 0.0))
    looks = [blocks("D1", "D2"), [on_top], [on_top], [on_top], blocks("D1", "D2")]
    arm = FakeArm(drops=(0,))
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes(looks))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries].count("stacked") == 1
    aside = next(
        i
        for i, w in enumerate(sent)
        if w.label.startswith("carry block D1/") and "aside" in w.label
    )
    assert sent[aside - 2].pose.z == pytest.approx(0.0225 + 0.006)  # gripped where it rests
    assert sent[aside + 1].pose.z == pytest.approx(0.006 + 0.0075 + 0.003)  # let go low
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_knocked_block_still_in_its_slot_goes_back_in_before_anything_else_goes_there():
    # D2 is dropped; the look again at L1-a finds its block knocked 20 mm, still in its place
    knocked = BlockPose("K", Pose(-0.2, 0.145, 0.0075, 0.0))  # slot L1-a is at y 0.125
    far = BlockPose("F", Pose(-0.1, -0.2, 0.0075, 0.0))
    eyes = FakeEyes([blocks("D1", "D2"), [far, knocked]], offsets=[0.0, 0.02])
    done, *_ = run(arm=FakeArm(drops=(1,)), eyes=eyes)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "knocked", "in slot"]
    # the block in L1-a's place is carried back into it, the other one into L1-b
    assert done.order == (("D1", "L1-a"), ("K/2", "L1-a"), ("F/2", "L1-b"))


def test_a_release_that_catches_twice_but_clears_the_block_goes_on_and_is_inspected():
    done, arm, *_ = run(arm=FakeArm(caught=2))
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["release blocked", "release blocked"]
    at = arm.log.index("release block D1 again")
    assert arm.log[at - 2 : at] == ["grip block D1 again", "lift block D1 a little"]
    assert arm.log[at + 1] == "retreat from slot L1-a"  # on, and the look judges it
    assert done.order == (("D1", "L1-a"), ("D2", "L1-b"))


def test_a_spare_block_of_the_wrong_size_is_not_used():
    cube = BlockPose("D3", Pose(0.0, -0.2, 0.025, 0.0), BlockSpec((0.05, 0.05, 0.05)))
    done, *_ = run(eyes=FakeEyes([[*blocks("D1", "D2"), cube]]))
    assert done.failure is None and all(b != "D3" for b, _ in done.order)


def test_the_fake_arm_is_a_manipulator():
    from assemblyrl.backends.base import Manipulator

    assert isinstance(FakeArm(), Manipulator)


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


def test_blocks_that_do_not_fit_come_in_batches_with_a_refill_once_the_first_is_built():
    arm = FakeArm()
    feeder = FakeFeeder(arm)
    eyes = FakeEyes([blocks("D1"), blocks("D2")])
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    done = assemble(config, arm, eyes, np.random.default_rng(0), feeder=feeder)
    assert done.failure is None and done.batches == 2
    # the refill brings L1-b's block, once L1-a's is in place, and the robot looks again
    assert feeder.refills == [(("L1-b",), ["lower block D1 into slot L1-a"])]
    assert [s.kind for s in done.steps] == ["look", "carry", "inspect", "look", "carry", "inspect"]
    assert done.order == (("D1", "L1-a"), ("D2/2", "L1-b"))


def test_a_refill_that_cannot_be_made_ends_the_episode_with_its_reason():
    arm = FakeArm()
    feeder = FakeFeeder(arm, failure="no room")
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    eyes = FakeEyes([blocks("D1"), blocks("D2")])
    done = assemble(config, arm, eyes, np.random.default_rng(0), feeder=feeder)
    assert done.failure == "refilling the pick area: no room"
    assert done.order == (("D1", "L1-a"),)


def test_a_structure_that_needs_batches_needs_a_feeder():
    config = RunConfig(STRUCTURE, state="vision", layout=ONE_AT_A_TIME)
    with pytest.raises(ValueError, match="2 batches: no feeder"):
        assemble(config, FakeArm(), FakeEyes([blocks("D1")]), np.random.default_rng(0))


def test_a_slot_view_the_arm_cannot_reach_is_taken_turned_half_a_turn():
    # the camera sits 70 mm beside the tool: at yaw 0 the tool is on the base's side of the
    # slot, turned by pi on the far side; an arm that reaches nothing near its base turns
    near = FakeArm(min_reach=0.0)
    far = FakeArm(min_reach=0.45)
    layout = CellLayout()
    slot = layout.slot_pose(STRUCTURE.slot("L1-a"))
    plain = inspection_view(STRUCTURE, layout, near, "L1-a", [], 0.0)
    turned = inspection_view(STRUCTURE, layout, far, "L1-a", [], 0.0)
    assert plain.yaw == 0.0 and abs(turned.yaw) == pytest.approx(math.pi)
    base = np.asarray(near.base_position[:2])
    assert np.linalg.norm(np.asarray(turned.position[:2]) - base) > np.linalg.norm(
        np.asarray(plain.position[:2]) - base
    )
    # both look down at the slot from the same height
    for view in (plain, turned):
        eye, _ = camera_pose(view, near.mount)
        assert eye[:2] == pytest.approx([slot.x, slot.y])
    assert turned.z == pytest.approx(plain.z)


def test_a_pick_area_seen_in_two_views_is_no_shortfall_until_both_are_seen():
    # the eyes see D1 from the first view of the area and D2 from the second
    arm = FakeArm()
    second = [BlockPose("D2", Pose(-0.2, -0.4, 0.0075, 0.3))]
    eyes = FakeEyes([blocks("D1"), second])
    layout = CellLayout(pick_center=(-0.2, -0.25), pick_size=(0.36, 0.5))
    config = RunConfig(STRUCTURE, state="vision", layout=layout)
    assert len(pipeline.pick_tiles(layout, arm)) == 2
    done = assemble(config, arm, eyes, np.random.default_rng(0))
    assert done.failure is None and done.recoveries == ()
    assert [s.kind for s in done.steps][:3] == ["look", "look", "carry"]


def test_a_leaning_block_the_fingers_cannot_come_down_to_is_left_for_the_next_look():
    # D2 leans after a drop; the descent to it is blocked once (on something beside it)
    leaning = Leaned(BlockPose("D2", Pose(-0.2, 0.08, 0.02, 1.5)), math.radians(30))
    looks = [blocks("D1", "D2"), [], [], [], [], [], [], [], blocks("D2")]
    arm = FakeArm(drops=(1,), blocked_descents=(2,))  # D1's, D2's, then the one to set aside
    eyes = FakeEyes(looks, leaning=[[], [leaning], [leaning], [leaning], [leaning]])
    done, *_ = run(arm=arm, eyes=eyes)
    assert done.failure is None
    triggers = [r.trigger for r in done.recoveries]
    assert triggers[0] == "dropped" and triggers.count("leaning") == 2
    assert triggers[triggers.index("leaning") + 1] == "blocked"
    # it rose from the blocked descent, and the next look's leaning block was set aside
    at = arm.log.index("descend to block D2", arm.log.index("carry block D2 above slot L1-b"))
    assert arm.log[at + 1] == "rise to look again"
    assert "carry block D2 aside" in arm.log[at:]
    assert {s for _, s in done.order} == {"L1-a", "L1-b"}


def test_a_knocked_block_taken_out_uncovers_the_ones_it_rested_on_for_a_look():
    # tower:2: L1-a, L1-b, then L2-a on both; the fourth carry (L2-b) drops its block, and
    # the look again finds L2-a's block knocked 30 mm: the blocks it rested on are looked at
    structure = resolve_structure("tower:2")
    loose = [BlockPose(b, Pose(-0.3 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in
             enumerate(("D1", "D2", "D3", "D4"))]  # fmt: skip
    eyes = FakeEyes([loose, [*loose[3:], BlockPose("K", Pose(-0.1, -0.2, 0.0075, 0.0))]],
                    offsets=[0.0, 0.0, 0.0, 0.03, 0.0, 0.0])  # fmt: skip
    done, _, _, verdicts = run(arm=FakeArm(drops=(3,)), eyes=eyes, structure=structure)
    assert done.failure is None
    looked = [(v.slot, v.ok) for v in verdicts]
    assert looked[:3] == [("L1-a", True), ("L1-b", True), ("L2-a", True)]
    # after the drop: L2-a knocked, then L1-a and L1-b (now uncovered) looked at again
    assert looked[3:6] == [("L2-a", False), ("L1-a", True), ("L1-b", True)]
    assert [r.trigger for r in done.recoveries][:2] == ["dropped", "knocked"]
    # L2-a's block is somewhere about the build until a look finds it: the views of L1-a and
    # L1-b clear it as if it stood (lower, the way between them could sweep through it)
    from assemblyrl.viewpoints import inspection_view
    from assemblyrl.workcell import CellLayout

    after = [view for target, view in eyes.views if target.z < 0.01][-2:]
    for slot, view in zip(("L1-a", "L1-b"), after, strict=True):
        clear = inspection_view(structure, CellLayout(), FakeArm(), slot, ["L2-a"], view.yaw)
        lower = inspection_view(structure, CellLayout(), FakeArm(), slot, [], view.yaw)
        assert view.z == pytest.approx(clear.z) and view.z > lower.z + 0.01


def test_a_block_hidden_by_one_fallen_on_it_stays_placed_until_that_one_is_set_aside():
    # tower:2: the fourth carry (L2-b) drops its block onto L2-a's: the look again sees 30 %
    # of L2-a's top hidden by something resting on it, and the rest 30 mm off. L2-a stays
    # filled (so L1-a and L1-b, under it, stay covered, not judged from their hidden tops);
    # the look over the build finds the block resting there, which is set aside, and L2-a
    # is looked at again: in place
    structure = resolve_structure("tower:2")
    loose = [BlockPose(b, Pose(-0.3 + 0.05 * i, -0.2, 0.0075, 0.3)) for i, b in
             enumerate(("D1", "D2", "D3", "D4"))]  # fmt: skip
    on_top = BlockPose("R", Pose(-0.2, 0.15, 0.0375, 0.4))  # on L2-a's block, turned
    aside = BlockPose("A", Pose(-0.1, -0.2, 0.0075, 0.0))
    # what shows of L2-a's top is seen 30 mm off, 30 % of it hidden
    eyes = FakeEyes(
        [loose, [on_top], [aside]], offsets=[0.0] * 3 + [0.03], hidden=[0.0] * 3 + [0.3]
    )
    arm = FakeArm(drops=(3,))
    done, _, _, verdicts = run(arm=arm, eyes=eyes, structure=structure)
    assert done.failure is None
    assert [(v.slot, v.ok, v.hidden) for v in verdicts][3:5] == [
        ("L2-a", False, True),
        ("L2-a", True, False),
    ]
    assert [r.trigger for r in done.recoveries] == ["dropped", "covered", "stacked"]
    assert "carry block R/2 aside" in arm.log
    assert [s for _, s in done.order] == ["L1-a", "L1-b", "L2-a", "L2-b"]
    # the look over the build finds nothing to take off, and L2-a is still hidden: it is
    # emptied as a knocked one is (then L1-a and L1-b are looked at), not believed placed
    eyes = FakeEyes(
        [loose, [], [aside, BlockPose("K", Pose(-0.1, -0.25, 0.0075, 0.0))]],
        offsets=[0.0] * 3 + [0.03, 0.03],
        hidden=[0.0] * 3 + [0.3, 0.3],
    )
    done, _, _, verdicts = run(arm=FakeArm(drops=(3,)), eyes=eyes, structure=structure)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries][:3] == ["dropped", "covered", "knocked"]
    assert [(v.slot, v.hidden) for v in verdicts][3:7] == [
        ("L2-a", True),
        ("L2-a", True),
        ("L1-a", False),
        ("L1-b", False),
    ]
    assert [s for _, s in done.order][3:] == ["L2-a", "L2-b"]
    # the block that fell lies on its side on L2-a's: it is set aside, gripped across its
    # thickness, and L2-a, looked at again, is in place
    on_side = BlockPose("S", Pose(-0.2, 0.15, 0.0425, 0.4))  # its 25 mm width standing
    eyes = FakeEyes(
        [loose, [], [aside]],
        offsets=[0.0] * 3 + [0.03],
        hidden=[0.0] * 3 + [0.3],
        fallen=[[], [on_side], []],
    )
    arm = FakeArm(drops=(3,))
    done, _, _, verdicts = run(arm=arm, eyes=eyes, structure=structure)
    assert done.failure is None
    assert [r.trigger for r in done.recoveries] == ["dropped", "covered", "fallen"]
    assert "lies on a side on the build" in done.recoveries[2].detail
    assert "carry block S aside" in arm.log
    assert [(v.slot, v.ok) for v in verdicts][3:5] == [("L2-a", False), ("L2-a", True)]


def test_with_the_closed_loop_the_retreat_rises_clear_of_the_build_before_the_next_travel():
    from assemblyrl.viewpoints import INSPECT_CLEARANCE

    def retreats(arm):
        return [pose.z for label, pose in arm.moved if label.startswith("retreat from slot")]

    closed, open_ = FakeArm(), FakeArm()
    run(arm=closed)
    run(arm=open_, inspect=False)
    # tower:1's blocks are 15 mm tall: the glance is taken, and the travel leaves, 25 mm
    # above their tops; the paper's open loop keeps its own retreat, lower
    assert retreats(closed) == pytest.approx([0.015 + INSPECT_CLEARANCE] * 2)
    assert all(z < 0.015 + INSPECT_CLEARANCE for z in retreats(open_))


def test_the_empty_fingers_come_to_a_block_beside_the_build_from_above_what_stands():
    # D4 lies 65 mm from the tower's middle: the travel to it ends where the fingertips clear
    # the tops of the blocks already standing near it, then the descent is a straight line;
    # the travels to the blocks in the pick area end at the plain 30 mm approach
    loose = [*blocks("D1", "D2", "D3"), BlockPose("D4", Pose(-0.2, 0.06, 0.0075, 0.0))]
    arm = FakeArm()
    sent = logged_moves(arm)
    done, *_ = run(arm=arm, eyes=FakeEyes([loose]), structure=resolve_structure("tower:2"))
    assert done.failure is None
    above = {w.label[-2:]: w.pose.z for w in sent if w.label.startswith("move above block")}
    assert [above[b] for b in ("D1", "D2", "D3")] == pytest.approx([0.03] * 3)
    order = [block for block, _ in done.order]
    standing = [s for b, s in done.order[: order.index("D4")]]
    tops = [0.015 if s.startswith("L1") else 0.03 for s in standing]
    assert above["D4"] == pytest.approx(max(tops) + arm.fingertip_depth + 0.005)
    assert above["D4"] > 0.03


def test_blocks_the_open_fingers_cannot_come_down_beside_wait_while_others_fill_the_slots():
    # D1 and D2 lie side by side 7 mm apart: the fingers closing across either would come
    # down on the other; D3 and D4, clear, fill the two slots
    side = [BlockPose(b, Pose(-0.1, y, 0.0075, 0.0)) for b, y in (("D1", -0.2), ("D2", -0.168))]
    clear = [BlockPose(b, Pose(-0.3, y, 0.0075, 0.0)) for b, y in (("D3", -0.25), ("D4", -0.15))]
    done, *_ = run(eyes=FakeEyes([side + clear]))
    assert done.failure is None and done.recoveries == ()
    assert sorted(block for block, _ in done.order) == ["D3", "D4"]


def test_a_block_is_set_aside_where_the_arm_reaches():
    # the spot farthest from the one other block is in the pick area's corner nearest the
    # arm's base, 0.39 m from it; an arm that reaches no nearer than 0.42 m sets it down
    # elsewhere, clear too
    layout = CellLayout()
    block = BlockPose("D2", Pose(-0.2, 0.1, 0.0125, 0.0))
    others = [(Pose(*layout.pick_center, 0.0075, 0.0), BlockSpec())]
    anywhere = pipeline._free_spot(layout, block, others)
    base = FakeArm().base_position[:2]
    assert math.dist(anywhere, base) < 0.42
    reaches = lambda xy: math.dist(xy, base) >= 0.42  # noqa: E731
    spot = pipeline._free_spot(layout, block, others, reaches)
    assert math.dist(spot, base) >= 0.42
    assert math.dist(spot, layout.pick_center) - 0.075 >= pipeline.ASIDE_CLEARANCE
    assert pipeline._free_spot(layout, block, others, lambda xy: False) is None
