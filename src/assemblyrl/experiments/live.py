"""`assemblyrl run --backend kortex`: the closed loop on a real Kinova Gen3.

The same pipeline as in simulation (vision, planning, the looks at each placed block and the
recoveries), through `KortexManipulator`. No simulator is there to judge the result: success
is the robot's own verdict (every slot seen filled within tolerance).

Order of work: the request's options are checked when it is made; then that `kortex_api`
imports; the output folder; the structure (against the Gen3's reach and hand) and the
calibration; only then the arm is connected (its tool transform checked against the
model's). `--dry-run` connects, reads the arm's state and
prints every pose it knows it would send (the looks, and each slot's approach, release and
retreat), each checked against the safety limits, and moves nothing. Once connected, the
run's record (`live.json`) is written when it ends however it ends (a stopped arm, Ctrl-C, a
crash); the credentials never are.
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from assemblyrl.backends.base import Manipulator
from assemblyrl.backends.kortex import (
    Credentials,
    FrameSource,
    KortexManipulator,
    Workspace,
    kortex_pose,
    load_api,
)
from assemblyrl.errors import ArmFault, CalibrationError, ConfigError
from assemblyrl.executor import Carrier
from assemblyrl.feeding import Feeder, feed_batches
from assemblyrl.metrics import Recovery, StepRecord, Verdict
from assemblyrl.outputs import RunDirectory
from assemblyrl.perception import VisionConfig, VisionSource
from assemblyrl.pipeline import Observers, RunConfig, assemble
from assemblyrl.planning.registry import PLANNERS, planner_settings
from assemblyrl.skills import SkillParams
from assemblyrl.structures.io import StructureSpec, structure_json, structure_label
from assemblyrl.structures.spec import Structure
from assemblyrl.tasks import DEFAULT_TOLERANCE_DEG, DEFAULT_TOLERANCE_MM, Tolerances
from assemblyrl.types import BlockPose, Pose
from assemblyrl.validation import require_choice, require_number
from assemblyrl.viewpoints import look_views
from assemblyrl.workcell import CellLayout, MotionConfig

ROBOT = "kinova"
#: the detector the real arm sees with (the paper's)
DEFAULT_DETECTOR = "paper"
#: the real arm's default speed fraction
DEFAULT_SPEED_SCALE = 0.3
LIVE_FILES = ("live.json", "config.json")
_HOST = re.compile(r"^[A-Za-z0-9][A-Za-z0-9.-]{0,252}$")


@dataclass(frozen=True)
class LiveRequest:
    """The options of a run on the real arm, checked when the request is made.

    Raises:
        ConfigError: a bad address, number, name or workspace.
    """

    robot_ip: str
    structure: StructureSpec = "tower"  # a built-in's name, a file or a Structure
    planner: str = "fixed"  # no cost lab on the arm: cost-aware planners get the prior
    time_limit: float | None = None
    policy: Path | None = None  # the policy planner's file (None: the shipped one)
    calibration: Path | None = None
    speed_scale: float = DEFAULT_SPEED_SCALE
    workspace: Workspace = field(default_factory=Workspace)
    seed: int = 0
    out: Path | None = None
    overwrite: bool = False
    dry_run: bool = False
    tolerance_mm: float = DEFAULT_TOLERANCE_MM
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    timeout_s: float = 30.0
    inspect: bool = True

    def __post_init__(self) -> None:
        try:
            ipaddress.ip_address(self.robot_ip)
        except ValueError:
            if not _HOST.match(self.robot_ip):
                raise ConfigError(
                    f"--robot-ip {self.robot_ip!r} is neither an IP address nor a host name"
                ) from None
        require_choice("planner", self.planner, PLANNERS)
        planner_settings(self.planner, self.time_limit, self.policy)
        require_number("--speed-scale", self.speed_scale, 0.01, 1.0)
        require_number("--tolerance-mm", self.tolerance_mm, 0.01, 1000.0, positive=True)
        require_number("--tolerance-deg", self.tolerance_deg, 0.01, 180.0, positive=True)
        require_number("--action-timeout", self.timeout_s, 1.0, 600.0)
        if self.calibration is None and not self.dry_run:
            raise ConfigError(
                "the real arm needs its own calibration: --calibration FILE, from "
                "`assemblyrl calibrate --backend kortex --robot-ip IP --out FILE`"
            )

    def to_json(self) -> dict:
        data = {**asdict(self), "structure": structure_json(self.structure)}
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in data.items()}


@dataclass(frozen=True)
class ArmState:
    """What the arm reported on connecting."""

    joints_deg: tuple[float, ...]
    tool: Pose
    gripper_mm: float


@dataclass(frozen=True)
class PlannedPose:
    """A pose the run knows before it sees anything, and whether the limits let it go."""

    label: str
    kortex: tuple[float, float, float, float, float, float]
    refusal: str | None


@dataclass(frozen=True)
class LiveResult:
    """A run on the real arm: the robot's own account (no ground truth exists)."""

    robot_ip: str
    structure: str
    speed_scale: float
    dry_run: bool
    success: bool
    failure: str | None
    seconds: float
    timesteps: int
    state: ArmState | None
    planned: tuple[PlannedPose, ...] = ()
    order: tuple[tuple[str, str], ...] = ()
    steps: tuple[StepRecord, ...] = ()
    verdicts: tuple[Verdict, ...] = ()
    recoveries: tuple[Recovery, ...] = ()
    workspace: str = ""

    def to_json(self) -> dict:
        return asdict(self)


def structure_config(request: LiveRequest, vision: VisionConfig | None) -> RunConfig:
    """The pipeline's config for the Gen3 (the structure validated against its reach)."""
    from assemblyrl.robots.kinova_gen3 import gen3_model
    from assemblyrl.structures import resolve_structure, validate
    from assemblyrl.structures.io import naming_the_file

    skills = SkillParams()
    layout = CellLayout()
    with naming_the_file(request.structure):
        structure = resolve_structure(request.structure)
        model = gen3_model()
        validate(structure, model.reach, layout.build_origin, model.hand(), skills)
    return RunConfig(
        structure=structure,
        robot=ROBOT,
        state="vision",
        planner=request.planner,
        time_limit=request.time_limit,
        policy=request.policy,
        tolerances=Tolerances(position=request.tolerance_mm / 1000, yaw_deg=request.tolerance_deg),
        skills=skills,
        layout=layout,
        motion=MotionConfig("optimal", request.speed_scale),
        vision=vision,
        inspect=request.inspect,
    )


def arm_vision(model, structure, backend: Manipulator) -> VisionConfig:
    """The user's calibration and the detector's expectations for the arm's camera (at the
    size its stream serves: `backend.intrinsics` after a first frame)."""
    from assemblyrl.experiments.calibration import vision_config

    specs = [s.block for s in structure.slots]
    return vision_config(
        model, specs, backend.mount, backend.intrinsics, CellLayout(), DEFAULT_DETECTOR
    )


def planned_poses(config: RunConfig, backend: Manipulator, workspace: Workspace):
    """The poses a run sends whatever it sees: the looks for loose blocks, then each slot's
    approach from above, release and retreat (Kortex's base frame), each with its refusal."""
    poses: list[tuple[str, Pose]] = []
    for k, view in enumerate(look_views(config.layout, backend)):
        poses.append((f"look {k + 1} for blocks", view))
    carrier = Carrier.of(
        config.structure, config.layout, config.skills, backend.base_position, backend.hand.hang
    )
    for slot in config.structure.slots:
        # any block will do for the slot's end of the carry: one at the pick area's centre
        loose = BlockPose(
            "any", Pose(*config.layout.pick_center, slot.block.size[2] / 2), slot.block
        )
        for waypoint in carrier.waypoints(loose, slot.id)[5:]:
            if waypoint.pose is not None:
                poses.append((waypoint.label.replace("block any ", ""), waypoint.pose))
    result = []
    for label, pose in poses:
        target = kortex_pose(pose, backend.base_position)
        result.append(
            PlannedPose(label, target, workspace.refusal(target[:3], backend.fingertip_depth))
        )
    return tuple(result)


def read_state(backend: Manipulator) -> ArmState:
    joints = tuple(round(math.degrees(a), 2) for a in backend.joint_state())
    return ArmState(joints, backend.tool_pose(), round(backend.gripper_width() * 1000, 1))


@dataclass(frozen=True)
class PersonFeeder:
    """The refill of a real cell: a person is asked to lay the next batch's blocks in the
    pick area and say when they lie there.

    Attributes:
        structure: what is built (which blocks a batch brings).
        ask: shows the request and returns the answer (default: the terminal's `input`);
            an answer that starts with "q" stops the run.
    """

    structure: Structure
    ask: Callable[[str], str] = input

    def refill(self, slots: Sequence[str]) -> str | None:
        sizes = Counter(self.structure.slot(s).block for s in slots)
        blocks = ", ".join(f"{n} of {spec.size_mm}" for spec, n in sizes.items())
        answer = self.ask(
            f"lay {len(slots)} blocks ({blocks}) in the pick area, apart, then press Enter "
            "(q to stop): "
        )
        return "stopped at the refill" if answer.strip().lower().startswith("q") else None


def run_on_arm(
    request: LiveRequest,
    username: str | None = None,
    password: str | None = None,
    connect: Callable[[Credentials], Manipulator] | None = None,
    camera: FrameSource | None = None,
    on_progress: Callable[[str], None] | None = None,
    feeder: Feeder | None = None,
) -> LiveResult:
    """Run `request` on the arm (see the module docstring).

    Args:
        request: the run.
        username, password: the Kortex user (else `ASSEMBLYRL_KORTEX_USER` / `_PASSWORD`).
        connect: makes the backend from the credentials (default: `KortexManipulator` at
            `request.robot_ip`; tests give one that talks to the double).
        camera: where frames come from (default: the vision module's streams).
        on_progress: told what the robot is doing.
        feeder: lays the first batch in the pick area and refills it between batches, where
            the structure's blocks do not fit it at once (default: a `PersonFeeder` asking at
            the terminal).

    Raises:
        KortexUnavailable, ConfigError, LoginRefused: before the arm moves (exit 2).
        ArmFault: the arm was stopped (the record is written first).
    """
    api = load_api() if connect is None else None  # no kortex_api: say so before anything
    folder = RunDirectory(request.out, LIVE_FILES, overwrite=request.overwrite)
    config = structure_config(request, None)
    model = None
    if not request.dry_run:
        from assemblyrl.vision import load_model

        model = load_model(request.calibration)
    credentials = Credentials.resolve(username, password, os.environ)

    def default(creds: Credentials) -> Manipulator:
        return KortexManipulator(
            request.robot_ip,
            creds,
            request.workspace,
            request.speed_scale,
            camera,
            request.timeout_s,
            api,
        )

    backend = (connect or default)(credentials)
    backend.connect()  # a refused login or an arm out of reach: nothing written yet
    started = time.monotonic()
    state, done, failure = None, None, None
    planned: tuple[PlannedPose, ...] = ()
    written = False
    try:
        state = read_state(backend)
        planned = planned_poses(config, backend, request.workspace)
        refused = [p for p in planned if p.refusal is not None]
        if refused and not request.dry_run:
            raise ConfigError(
                f"{refused[0].label}: {refused[0].refusal}; every pose the run would "
                "send must lie within the workspace (see --dry-run)"
            )
        folder.start()
        folder.write_json("config.json", request.to_json())
        written = True
        if not request.dry_run:
            backend.capture()  # the stream's size, for the detector's block areas
            vision = arm_vision(model, config.structure, backend)
            config = replace(config, vision=vision)
            observers = Observers(
                on_placed=(lambda slot: on_progress(f"placed {slot}")) if on_progress else None
            )
            source = VisionSource(config.vision)
            rng = np.random.default_rng(request.seed)
            feeder = feeder or PersonFeeder(config.structure)
            batches = feed_batches(config.structure, config.layout)
            # the blocks do not fit at once: only the first batch's may lie there at the start
            failure = feeder.refill(batches[0]) if len(batches) > 1 else None
            if failure is None:
                done = assemble(config, backend, source, rng, None, observers, feeder)
                failure = done.failure
    except BaseException as exc:  # the record says why the run ended, whatever it was
        if isinstance(exc, ArmFault):
            failure = f"arm stopped: {exc}"
        elif isinstance(exc, KeyboardInterrupt):
            failure = "interrupted (Ctrl-C)"
        else:
            failure = f"crashed: {type(exc).__name__}: {exc}"
        stop = getattr(backend, "stop", None)
        if stop is not None:  # between actions too: nothing may go on moving
            stop()
        if written:
            _write(folder, request, started, state, planned, done, failure)
        folder.release()
        raise
    finally:
        backend.close()
    try:
        return _write(folder, request, started, state, planned, done, failure)
    finally:
        folder.release()


def _write(folder, request, started, state, planned, done, failure) -> LiveResult:
    result = LiveResult(
        robot_ip=request.robot_ip,
        structure=structure_label(request.structure),
        speed_scale=request.speed_scale,
        dry_run=request.dry_run,
        success=(not request.dry_run) and done is not None and failure is None,
        failure=failure,
        seconds=round(time.monotonic() - started, 2),
        timesteps=done.timesteps if done is not None else 0,
        state=state,
        planned=planned,
        order=done.order if done is not None else (),
        steps=done.steps if done is not None else (),
        verdicts=done.verdicts if done is not None else (),
        recoveries=done.recoveries if done is not None else (),
        workspace=request.workspace.describe(),
    )
    folder.write_json("live.json", result.to_json())
    return result


def describe(report: dict) -> str:
    """The terminal report of a `LiveResult.to_json()`: the arm's state, the limits, then the
    poses (a dry run) or the outcome."""
    lines = []
    state = report["state"]
    if state is not None:
        tool = state["tool"]
        joints = ", ".join(f"{a:.1f}" for a in state["joints_deg"])
        lines.append(f"arm at {report['robot_ip']}: joints {joints} deg")
        lines.append(
            f"tool at x {tool['x']:.3f}, y {tool['y']:.3f}, z {tool['z']:.3f} m (world), yaw "
            f"{math.degrees(tool['yaw']):.1f} deg; gripper open {state['gripper_mm']:.1f} mm"
        )
    lines.append(f"workspace: {report['workspace']}; speed scale {report['speed_scale']:g}")
    if report["dry_run"]:
        planned = report["planned"]
        lines.append(f"{len(planned)} poses it would send (Kortex base frame, m and deg):")
        for p in planned:
            x, y, z, tx, ty, tz = p["kortex"]
            verdict = "ok" if p["refusal"] is None else f"REFUSED: {p['refusal']}"
            lines.append(
                f"  {p['label']:34s} x {x:6.3f}  y {y:6.3f}  z {z:6.3f}  "
                f"theta {tx:3.0f} {ty:2.0f} {tz:6.1f}  {verdict}"
            )
        lines.append("dry run: nothing was sent; the carries depend on what the camera sees")
        return "\n".join(lines) + "\n"
    built = "built" if report["success"] else f"not built: {report['failure']}"
    lines.append(
        f"{report['structure']}: {built} ({len(report['order'])} placements, "
        f"{len(report['recoveries'])} recoveries, {report['seconds']:.1f} s)"
    )
    return "\n".join(lines) + "\n"


#: frames in a row without exactly one block before a guided calibration gives up
MAX_MISSES = 5


def collect_on_arm(
    backend: Manipulator,
    samples: int,
    ask: Callable[[str], str] = input,
    say: Callable[[str], None] = print,
):
    """The paper's demonstrations on the real arm, guided in the terminal: for each, a block
    is put in the pick area, the arm looks from the observation pose, and the user jogs it
    (joystick or Kinova's Web App) until the fingers are centred over the block. Each sample
    pairs the block's detected centre (pixels) with the tool's displacement from the
    observation pose (m). A frame that does not show exactly one block is taken again.

    Returns:
        The `Demonstrations`, for the same fit as simulated ones.
    """
    from assemblyrl.experiments.calibration import (
        CALIBRATION_BLOCK,
        area_range,
        demonstration_pixel,
    )
    from assemblyrl.perception import take_frame
    from assemblyrl.sim.world import observation_height
    from assemblyrl.vision import DetectParams
    from assemblyrl.vision.demonstrations import Demonstrations
    from assemblyrl.vision.detect import detect

    layout = CellLayout()
    observe = look_views(layout, backend)[0]
    height = observation_height(backend.mount, layout)
    pixels, displacements, misses = [], [], 0
    while len(pixels) < samples:
        k = len(pixels) + 1
        ask(f"[{k}/{samples}] put one block in the pick area, away from the last, then Enter ")
        frame, _, failure = take_frame(backend, observe, "move to the observation pose")
        if failure is not None or frame is None:
            raise ArmFault(failure or "no frame")
        # the stream's own size (known from its first frame) sets the areas blocks have
        areas = area_range([CALIBRATION_BLOCK], height, backend.intrinsics)
        found = detect(frame.rgb, DetectParams(expected_area_px=areas), channels="rgb")
        if len(found.detections) != 1:
            misses += 1
            reasons = "; ".join(r.reason for r in found.rejected) or "nothing else"
            if misses >= MAX_MISSES:
                raise CalibrationError(
                    f"{misses} frames in a row without exactly one block (the last: "
                    f"{len(found.detections)} found, rejected: {reasons})"
                )
            say(f"  the camera sees {len(found.detections)} blocks, not one ({reasons}): again")
            continue
        misses = 0
        centre = demonstration_pixel(found.detections[0], frame.depth)
        ask(f"[{k}/{samples}] jog the arm until the open fingers are centred over it, then Enter ")
        here = backend.tool_pose()
        pixels.append(centre)
        displacements.append((here.x - observe.x, here.y - observe.y))
        say(
            f"  block at pixel ({centre[0]:.0f}, {centre[1]:.0f}): the tool moved "
            f"({(here.x - observe.x) * 1000:.0f}, {(here.y - observe.y) * 1000:.0f}) mm"
        )
    return Demonstrations(np.asarray(pixels), np.asarray(displacements))
