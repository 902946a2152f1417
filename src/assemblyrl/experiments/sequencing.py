"""`assemblyrl plan`, `train` and `compare`: assembly sequencing on the learned cost model.

Every planner of a scene is costed on the same model (segments measured in simulation for that
scene and cached), so their costs compare; `compare` then executes each plan in full simulation
and checks it block by block.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from rich.progress import Progress

from assemblyrl.episode import (
    check_layouts,
    cost_model,
    first_batch,
    layout_blocks,
    observation_tool_pose,
    refill_layouts,
    require_cost,
    run_episode,
    scene_costs,
)
from assemblyrl.errors import ConfigError, Interrupted, PlanningError, warn
from assemblyrl.feeding import feed_batches
from assemblyrl.outputs import (
    RunDirectory,
    atomic_write_json,
    check_output_file,
)
from assemblyrl.pipeline import RunConfig, build_problem, plan_scene
from assemblyrl.planning import Plan
from assemblyrl.planning.exact import solve
from assemblyrl.planning.qlearning import QLearningPlanner
from assemblyrl.planning.registry import PLANNERS, planner_settings
from assemblyrl.progress import console as progress_console
from assemblyrl.progress import counting
from assemblyrl.sim.clock import MotionConfig
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.trajectory import MIN_SPEED_SCALE
from assemblyrl.sim.world import CellLayout
from assemblyrl.structures import Structure, resolve_structure, validate
from assemblyrl.structures.io import StructureSpec, naming_the_file
from assemblyrl.validation import require_choice, require_int, require_number, require_seed
from assemblyrl.workcell import check_pick_area, with_pick_area

MAX_LAYOUTS = 10_000
MAX_TRAIN_EPISODES = 10_000_000
#: files `train` writes into its folder (what --overwrite removes, and nothing else)
TRAIN_FILES = ("training.json", "qtable.npz", "learning_curve.png")


class _NamesAStructure:
    """A request whose `structure` is a Structure, a built-in's name or a file."""

    structure: StructureSpec
    robot: str
    speed_scale: float
    #: the pick area as "CX,CY,SX,SY" (m); None: the default layout's
    pick_area: str | None = None

    @property
    def motion(self) -> MotionConfig:
        """The motion the cost lab measures and the episodes run with."""
        return MotionConfig(speed_scale=self.speed_scale)

    @cached_property
    def resolved(self) -> Structure:
        """The structure, loaded once."""
        return resolve_structure(self.structure)

    @property
    def layout(self) -> CellLayout:
        """The cell's layout: the default one, with the pick area asked for."""
        return with_pick_area(self.pick_area)

    def _check(
        self, seeds: Sequence[int], planner: str | None = None, one_batch: str | None = None
    ) -> None:
        """Names first, then the structure against the robot and the layouts of `seeds`; with
        `one_batch` (the command's name), a structure fed in batches is refused."""
        require_choice("robot", self.robot, ARMS)
        require_number("--speed-scale", self.speed_scale, MIN_SPEED_SCALE, 1.0)
        if planner is not None:
            require_choice("planner", planner, PLANNERS)
        with naming_the_file(self.structure):
            model = ARMS[self.robot].model()
            layout = self.layout
            validate(self.resolved, model.reach, layout.build_origin, model.hand())
            if self.pick_area is not None:
                check_pick_area(layout, model.reach, self.resolved)
            batches = feed_batches(self.resolved, layout)
            if one_batch is not None and len(batches) > 1:
                raise ConfigError(
                    f"{one_batch} plans one scene, and the {len(self.resolved.slots)} blocks of "
                    f"{self.resolved.name} come in {len(batches)} batches: `assemblyrl plan` "
                    "and `assemblyrl run` take them batch by batch (or at once, in a larger "
                    "--pick-area)"
                )
            check_layouts(self.resolved, layout, seeds)


def scene(structure: Structure, seed: int, layout: CellLayout):
    """The loose blocks of episode `seed` (as `run` lays them out: its first batch) and the
    episode's generator."""
    rng = np.random.default_rng(seed)
    return layout_blocks(structure, layout, rng, first_batch(structure, layout)), rng


def _percent_over(
    value: float | None, reference: float | None, absolute: bool = False
) -> float | None:
    """How many percent `value` lies above `reference` (None where there is no reference)."""
    if value is None or reference is None or reference <= 0:
        return None
    difference = value - reference
    return 100 * (abs(difference) if absolute else difference) / reference


def _rounded(timesteps: float | None) -> float | None:
    """Costs add segments measured to the physics step: a thousandth of a step is plenty."""
    return None if timesteps is None else round(timesteps, 3)


def optimum_or_none(problem) -> float | None:
    try:
        return solve(problem).plan.cost
    except PlanningError:  # too many states to solve exactly
        return None


@dataclass(frozen=True)
class PlanRequest(_NamesAStructure):
    """The options of `assemblyrl plan`, checked when made (the structure is resolved)."""

    structure: StructureSpec = "tower"
    seed: int = 0
    planner: str = "qlearning"
    robot: str = "panda"
    speed_scale: float = 1.0
    time_limit: float | None = None  # the certified planner's budget (s)
    cost: str | None = None  # the cost model: measured (None), learned
    policy: Path | None = None  # the policy planner's file (None: the shipped one)
    pick_area: str | None = None  # "CX,CY,SX,SY" (m); None: the default layout's

    def __post_init__(self) -> None:
        require_seed("--seed", self.seed)
        self._check((self.seed,), self.planner)
        planner_settings(self.planner, self.time_limit, self.policy)
        require_cost(self.cost, self.robot, self.motion)


def plan_report(request: PlanRequest) -> dict:
    """`assemblyrl plan`: one planner's plan, its cost and the optimum on the learned model.

    A structure fed in batches is planned batch by batch, as `run` builds it: the first from
    home with the blocks laid out at the start, each later one with the blocks its refill lays
    out on an empty pick area, from where a vision run ends its look at them (a run from
    truth, which does not move to look, plans from where its last inspection left the arm).
    The totals add the batches up as the report prints them (each batch rounded to a thousandth
    of a step, then summed), so the total is the sum of the printed parts; a bound and an
    optimum are given where every batch has one.
    """
    structure, seed, planner, robot = request.resolved, request.seed, request.planner, request.robot
    config = RunConfig(
        structure,
        robot=robot,
        planner=planner,
        time_limit=request.time_limit,
        policy=request.policy,
        cost=request.cost or "measured",
        measure_all=True,
        motion=request.motion,
        layout=request.layout,
    )
    first, rng = scene(structure, seed, config.layout)
    scenes = [first, *refill_layouts(structure, config.layout, seed)]
    batches = feed_batches(structure, config.layout)
    looking = observation_tool_pose(robot, config.layout) if len(batches) > 1 else None
    doing = "planning, measuring costs in the cost lab (cached)"
    if request.cost == "learned":
        doing = "planning, predicting costs (learned model)"
    models: list = []  # the cost models made so far, read by the progress bar as it redraws

    def costs(blocks, start):
        models.append(cost_model(config, blocks, start))
        return models[-1]

    def measured() -> str:
        count = sum(getattr(model, "measured", 0) for model in models)
        return f"{count} moves measured" if count else ""

    parts, failures = [], []
    with counting(doing, len(batches), measured) as advance:
        for k, (blocks, slots) in enumerate(zip(scenes, batches, strict=True)):
            at = None if k == 0 else looking
            began = time.perf_counter()
            plan, problem = plan_scene(config, blocks, rng, at, costs, slots, k > 0)
            took = time.perf_counter() - began  # the optimum's search is not the plan's time
            parts.append((slots, plan, took, optimum_or_none(problem)))
            failures += getattr(problem.cost, "failures", ())
            problem.cost.close()
            advance()
    seconds = sum(took for _, _, took, _ in parts)
    whole = _joined([plan for _, plan, _, _ in parts])
    optima = [optimum for *_, optimum in parts]
    optimal = _summed(optima)
    report = {
        "structure": structure.name,
        "seed": seed,
        "robot": robot,
        "speed_scale": request.speed_scale,
        "planner": planner,
        **_plan_json(whole),
        "optimal_cost_timesteps": _rounded(optimal),
        "gap_percent": _percent_over(whole.cost, optimal),
        "seconds": round(seconds, 3),
        "cost_failures": [asdict(f) for f in failures],
    }
    report["batches"] = [
        {"slots": list(slots), **_plan_json(plan), "seconds": round(took, 3)}
        for slots, plan, took, _ in parts
    ]
    return report


def _joined(plans: Sequence[Plan]) -> Plan:
    """The plans of a structure's batches, one after the other, their costs and bounds the sums
    of the rounded parts the report prints (rounding each part keeps a proof: bound >= cost)."""
    return Plan(
        tuple(step for p in plans for step in p.steps),
        _summed([p.cost for p in plans]),
        _summed([p.lower_bound for p in plans]),
    )


def _summed(parts: Sequence[float | None]) -> float | None:
    """The total of the batches' costs as the report prints them: the sum of the rounded parts
    (rounded again, for the float sum's last bits); the one part as it is; None if one is None."""
    if None in parts:
        return None
    if len(parts) == 1:
        return parts[0]
    return _rounded(sum(_rounded(part) for part in parts))


def _plan_json(plan: Plan) -> dict:
    return {
        "order": [list(step) for step in plan.steps],
        "cost_timesteps": _rounded(plan.cost),
        "cost_s": plan.cost / 25,
        "lower_bound_timesteps": _rounded(plan.lower_bound),
        "gap": None if plan.gap is None else round(plan.gap, 6),
        "proven_optimal": plan.proven_optimal,
    }


@dataclass(frozen=True)
class TrainRequest(_NamesAStructure):
    """The options of `assemblyrl train`, checked when made (outputs included)."""

    structure: StructureSpec = "tower"
    seed: int = 0
    episodes: int = QLearningPlanner().episodes
    out: Path | None = None
    robot: str = "panda"
    overwrite: bool = False
    speed_scale: float = 1.0

    def __post_init__(self) -> None:
        require_seed("--seed", self.seed)
        require_int("--episodes", self.episodes, 1, MAX_TRAIN_EPISODES)
        self._check((self.seed,), one_batch="train")
        if self.overwrite and self.out is None:
            warn("--overwrite has no effect without --out (the default folder is always new)")
        _ = self.folder  # made now: a folder that cannot be used is refused before any work

    @cached_property
    def folder(self) -> RunDirectory:
        """The output folder, refused now if it cannot be written or holds files."""
        return RunDirectory(self.out, TRAIN_FILES, self.overwrite)


def train(request: TrainRequest) -> dict:
    """`assemblyrl train`: Q-learning with a progress bar; Q-table, curve plot and log saved."""
    folder = request.folder
    structure = request.resolved
    config = RunConfig(structure, robot=request.robot, planner="qlearning", motion=request.motion)
    blocks, rng = scene(structure, request.seed, config.layout)
    cost = scene_costs(config, blocks)
    problem = build_problem(structure, blocks, cost)
    learner = QLearningPlanner(episodes=request.episodes)
    with Progress(console=progress_console(), transient=True) as progress:
        task = progress.add_task("Q-learning", total=request.episodes)
        result = learner.train(problem, rng, on_episode=lambda _: progress.advance(task))
    optimal = optimum_or_none(problem)
    cost.close()
    report = {
        "structure": structure.name,
        "seed": request.seed,
        "robot": request.robot,
        "speed_scale": request.speed_scale,
        "episodes": result.log.episodes,
        "stop_reason": result.log.stop_reason,
        "order": [list(step) for step in result.plan.steps],
        "cost_timesteps": _rounded(result.plan.cost),
        "optimal_cost_timesteps": _rounded(optimal),
        "cost_failures": [asdict(f) for f in cost.failures],
    }
    folder.start()
    try:
        result.table.save(folder.path / "qtable.npz", problem)
        folder.write_json("training.json", {**report, "log": result.log.as_dict()})
        folder.write_bytes("learning_curve.png", _curve(result.log, optimal))
    finally:
        folder.release()
    report["out"] = str(folder.path)
    return report


def _curve(log, optimal: float | None) -> bytes:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    window = max(1, log.episodes // 100)
    kernel = np.ones(window) / window
    for values, label in (
        (log.episode_cost, "episode cost (epsilon-greedy)"),
        (log.greedy_cost, "greedy plan cost"),
    ):
        smooth = np.convolve(np.asarray(values, float), kernel, mode="valid")
        ax.plot(np.arange(len(smooth)) + window, smooth, lw=1.2, label=f"{label}, mean of {window}")
    ax.plot(log.episodes, log.greedy_cost[-1], "o", color="tab:red", label="final greedy plan")
    if optimal is not None:
        ax.axhline(optimal, color="k", ls="--", lw=1, label=f"optimum ({optimal:.0f})")
    twin = ax.twinx()
    twin.plot(log.epsilon, color="0.6", lw=0.8)
    twin.set_ylabel("epsilon", color="0.5")
    ax.set(xlabel="episode", ylabel="cost (control timesteps)", title="Q-learning")
    ax.legend()
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


@dataclass(frozen=True)
class Executed:
    """One planner's plan for one layout: its cost on the model and in full simulation."""

    seed: int
    planner: str
    success: bool
    model_timesteps: float
    executed_timesteps: int
    failure: str | None
    order: tuple[tuple[str, str], ...]

    @property
    def model_error_percent(self) -> float | None:
        if self.model_timesteps is None:
            return None
        return _percent_over(self.model_timesteps, self.executed_timesteps, absolute=True)


@dataclass(frozen=True)
class CompareRequest(_NamesAStructure):
    """The options of `assemblyrl compare`, checked when made (outputs included)."""

    structure: StructureSpec
    seeds: tuple[int, ...]
    planners: tuple[str, ...]
    robot: str = "panda"
    out: Path | None = None
    overwrite: bool = False
    speed_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ConfigError("compare needs at least one layout")
        if not self.planners:
            raise ConfigError("--planners is empty; name at least one planner")
        repeated = sorted({p for p in self.planners if self.planners.count(p) > 1})
        if repeated:
            raise ConfigError(f"--planners names {', '.join(repeated)} more than once")
        for planner in self.planners:
            require_choice("planner", planner, PLANNERS)
            planner_settings(planner, None)  # the policy's file and torch: before any episode
        self._check(self.seeds, one_batch="compare")
        if self.overwrite and self.out is None:
            warn("--overwrite has no effect without --out")
        if self.out is not None:
            check_output_file(self.out, "--out", ".json")
            if self.out.exists() and not self.overwrite:  # a results file is never lost quietly
                raise ConfigError(
                    f"--out {self.out} already exists; name a new file or pass --overwrite"
                )

    @classmethod
    def from_option(
        cls,
        structure,
        layouts: int,
        seed: int,
        planners: str,
        robot,
        out=None,
        overwrite=False,
        speed_scale: float = 1.0,
    ):
        """From the command line's values (`planners` comma-separated)."""
        layouts = require_int("--layouts", layouts, 1, MAX_LAYOUTS)
        seed = require_seed("--seed", seed, layouts)
        names = tuple(p.strip() for p in planners.split(","))
        if any(not name for name in names) and any(names):
            raise ConfigError(f"--planners {planners!r} has an empty name between commas")
        names = tuple(name for name in names if name)
        seeds = tuple(range(seed, seed + layouts))
        return cls(structure, seeds, names, robot, out, overwrite, speed_scale)


def compare(request: CompareRequest) -> dict:
    """Plan every layout with every planner on the learned model, execute each in simulation.

    With `out`, the report is rewritten after every layout (`"complete": false` until the
    last), so an interrupted comparison keeps the layouts it finished.
    """
    rows: list[Executed] = []
    try:
        with Progress(console=progress_console()) as progress:
            task = progress.add_task(request.resolved.name, total=len(request.seeds))
            for seed in request.seeds:
                rows += [_executed(request, seed, planner) for planner in request.planners]
                _keep(request, rows, complete=False)
                progress.advance(task)
    except KeyboardInterrupt:
        _keep(request, rows, complete=False)
        kept = f"; the finished ones are in {request.out}" if request.out is not None else ""
        done = len(rows) // len(request.planners)
        raise Interrupted(
            f"interrupted after {done} of {len(request.seeds)} layouts{kept}"
        ) from None
    return _keep(request, rows, complete=True)


def _executed(request: CompareRequest, seed: int, planner: str) -> Executed:
    config = RunConfig(
        request.resolved,
        robot=request.robot,
        state="truth",
        planner=planner,
        measure_all=True,
        motion=request.motion,
        # the open loop: the plans are compared on their pick-and-places, which the cost
        # model predicts, not on the looks at the build the closed loop adds between them
        inspect=False,
    )
    r = run_episode(config, seed)
    return Executed(
        seed, planner, r.success, r.predicted_timesteps, r.timesteps, r.failure, r.order
    )


def _keep(request: CompareRequest, rows: Sequence[Executed], complete: bool) -> dict:
    """The report of the layouts done so far (each with every planner), written to `out`."""
    report = {
        "structure": request.resolved.name,
        "robot": request.robot,
        "speed_scale": request.speed_scale,
        "complete": complete,
        "layouts_requested": len(request.seeds),
        "runs": [asdict(row) for row in rows],
        "summary": summarize(rows, request.planners) if rows else {},
    }
    if request.out is not None:
        atomic_write_json(request.out, report)
    return report


def _mean(values) -> float | None:
    kept = [v for v in values if v is not None]
    return statistics.fmean(kept) if kept else None


def _max(values) -> float | None:
    return max((v for v in values if v is not None), default=None)


def summarize(rows: Sequence[Executed], planners: Sequence[str]) -> dict:
    """Per planner: success, model and executed time, gap to the optimum, time saved by it.

    The time the optimal plan saves is averaged over the layouts where both plans built the
    structure (a failed episode's time says nothing about its plan); None where there is none.
    """
    by = {(r.seed, r.planner): r for r in rows}
    seeds = sorted({r.seed for r in rows})
    out = {}
    for planner in planners:
        mine = [by[(s, planner)] for s in seeds]
        entry = {
            "success_rate": sum(r.success for r in mine) / len(mine),
            "model_error_percent_mean": _mean(r.model_error_percent for r in mine),
            "model_error_percent_max": _max(r.model_error_percent for r in mine),
            "mean_model_timesteps": _mean(r.model_timesteps for r in mine),
            "mean_executed_timesteps": statistics.fmean(r.executed_timesteps for r in mine),
        }
        if "optimal" in planners:
            pairs = [(r, by[(r.seed, "optimal")]) for r in mine]
            gaps = [_percent_over(r.model_timesteps, o.model_timesteps) for r, o in pairs]
            saved = [
                -_percent_over(o.executed_timesteps, r.executed_timesteps)
                for r, o in pairs
                if r.success and o.success and r.executed_timesteps > 0
            ]
            entry["max_gap_to_optimal_percent"] = _max(gaps)
            entry["optimal_saves_percent"] = _mean(saved)
        out[planner] = entry
    return out
