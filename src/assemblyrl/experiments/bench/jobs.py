"""The bench's jobs: each one independent, seeded, and building its own simulator.

A job is a frozen dataclass of plain values (it travels to a worker process or a Ray task by
pickle), with a `key` naming it in the job store, a `kind`, the class of its result
(`returns`) and a `run(work)` that does the work and returns that result (`work`: a folder
for files a job keeps between attempts, such as a baseline's checkpoints). Nothing a job
returns depends on the backend that ran it, except the fields named in `WALL_CLOCK`
(seconds measured on the worker), which the report keeps apart.
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar

#: result fields that are wall-clock measurements (they differ from run to run)
WALL_CLOCK = frozenset({"planner_seconds", "train_seconds", "seconds"})
#: baseline learning curves are kept at most this many points (averaged in bins)
CURVE_POINTS = 200


def _tuples(value):
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


class Result:
    """A job's result: a frozen dataclass that goes to JSON and back unchanged."""

    def to_json(self) -> dict:
        return asdict(self)  # type: ignore[call-overload]

    @classmethod
    def from_json(cls, data: dict):
        return cls(**{k: _tuples(v) for k, v in data.items()})


def _quiet_console():
    from rich.console import Console

    return Console(file=io.StringIO())


# --- episodes of the high-level planners -------------------------------------------------


@dataclass(frozen=True)
class EpisodeResult(Result):
    success: bool
    timesteps: int
    assembly_time_s: float
    blocks_placed: int
    blocks: int
    extra_timesteps: int
    faults_effective: int
    faults_detected: int
    failure: str | None


@dataclass(frozen=True)
class EpisodeJob:
    """One `assemblyrl run` episode on its defaults but the named settings."""

    kind: ClassVar[str] = "episode"
    returns: ClassVar[type[Result]] = EpisodeResult
    structure: str
    robot: str
    planner: str
    seed: int
    faults: tuple[str, ...] = ()
    state: str = "vision"

    @property
    def key(self) -> str:
        faults = "+".join(self.faults) or "none"
        return (
            f"episode-{self.robot}-{self.structure}-{self.planner}-{self.state}-{faults}"
            f"-s{self.seed}"
        )

    @property
    def command(self) -> str:
        """The `assemblyrl run` command line that runs this episode again, by itself."""
        inject = f" --inject {','.join(self.faults)}" if self.faults else ""
        return (
            f"assemblyrl run --robot {self.robot} --structure {self.structure} "
            f"--state {self.state} --planner {self.planner} --seed {self.seed}{inject}"
        )

    def run(self, work: Path) -> EpisodeResult:
        from assemblyrl.episode import run_episode
        from assemblyrl.experiments.runs import RunRequest, build_config

        request = RunRequest(
            structure=self.structure,
            robot=self.robot,
            state=self.state,
            planner=self.planner,
            seed=self.seed,
            inject=self.faults,
        )
        record = run_episode(build_config(request, _quiet_console()), self.seed)
        return EpisodeResult(
            success=record.success,
            timesteps=record.timesteps,
            assembly_time_s=round(record.assembly_time_s, 4),
            blocks_placed=sum(b.ok for b in record.blocks),
            blocks=len(record.blocks),
            extra_timesteps=record.extra_timesteps,
            faults_effective=sum(f.effective for f in record.faults),
            faults_detected=sum(f.effective and f.detected for f in record.faults),
            failure=record.failure,
        )


@dataclass(frozen=True)
class RecordResult(Result):
    """An episode's whole record, as `EpisodeRecord.to_json` writes it."""

    record: dict


def structure_inputs(structure: str) -> str:
    """What of a structure the behaviour version does not cover, for `ClosedLoopJob.inputs`:
    a digest of its file's bytes ("" for a built-in)."""
    import hashlib

    path = Path(structure)
    if not path.is_file():
        return ""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:8]


@dataclass(frozen=True)
class ClosedLoopJob:
    """One episode of a group of `benchmarks/closed_loop.py` or `reliability.py`: `assemblyrl
    run` on its defaults but the fixed planner and `options` (RunRequest's fields, the planner
    among them), with the looks at the build
    (`open_loop`: without them, the paper's open loop).

    `inputs`: a digest of what the episode reads that the behaviour version does not cover
    (a structure file's bytes; "" for a built-in). The key holds a digest of every field but
    the seed, so a job with other settings is never answered by another's record.
    """

    kind: ClassVar[str] = "closed_loop"
    returns: ClassVar[type[Result]] = RecordResult
    name: str  # the group
    structure: str
    options: tuple[tuple[str, object], ...]
    open_loop: bool
    seed: int
    inputs: str = ""

    @property
    def key(self) -> str:
        import hashlib

        slug = self.name.replace("examples/", "").replace(".yaml", "").replace("/", "-")
        fields = repr((self.name, self.structure, self.options, self.open_loop, self.inputs))
        digest = hashlib.sha256(fields.encode()).hexdigest()[:8]
        return f"loop-{slug}-{digest}-s{self.seed}"

    def run(self, work: Path) -> RecordResult:
        from dataclasses import replace

        from assemblyrl.episode import run_episode
        from assemblyrl.experiments.runs import RunRequest, build_config

        # the fixed planner: the same plan with and without the looks, so the view cost is
        # theirs
        options = {"structure": self.structure, "planner": "fixed", **dict(self.options)}
        request = RunRequest(**options)
        config = build_config(request, _quiet_console())
        if self.open_loop:
            config = replace(config, inspect=False)
        return RecordResult(run_episode(config, self.seed).to_json())


# --- the low-level baselines ---------------------------------------------------------------


@dataclass(frozen=True)
class BaselineResult(Result):
    success_rate: float
    mean_reward: float
    mean_episode_length: float
    mean_success_length: float | None
    mean_blocks_placed: float
    eval_episodes: int
    training_episodes: int
    #: (timesteps, mean episode reward, success rate) per bin of training episodes
    curve: tuple[tuple[float, float, float], ...]
    train_seconds: float
    #: the checkpoint's step count when an interrupted job went on from one (None: one go);
    #: resumed training draws its own seed, so such a run is not bit-for-bit repeatable
    resumed_from: int | None = None


@dataclass(frozen=True)
class BaselineJob:
    """`assemblyrl baseline`: train one HER agent (checkpointed in `work`), then evaluate it."""

    kind: ClassVar[str] = "baseline"
    returns: ClassVar[type[Result]] = BaselineResult
    algo: str
    structure: str
    robot: str
    timesteps: int
    eval_episodes: int
    seed: int = 0

    @property
    def key(self) -> str:
        return (
            f"baseline-{self.robot}-{self.structure}-{self.algo}-t{self.timesteps}"
            f"-e{self.eval_episodes}-s{self.seed}"
        )

    def run(self, work: Path) -> BaselineResult:
        import torch

        from assemblyrl.baselines.sb3 import Checkpoints
        from assemblyrl.experiments.baseline import BaselineRequest, run_baseline

        # one thread per job on either backend: the same floating-point sums, the same agent
        torch.set_num_threads(1)
        folder = work / self.key
        resume = Checkpoints(folder).latest() is not None  # an interrupted attempt's
        request = BaselineRequest(
            algo=self.algo,
            structure=self.structure,
            robot=self.robot,
            timesteps=self.timesteps,
            seed=self.seed,
            eval_episodes=self.eval_episodes,
            out=folder,
            resume=resume,
            overwrite=not resume,
            checkpoint_every=max(1, min(10_000, self.timesteps // 4)),
        )
        report = run_baseline(request)
        lengths = _success_lengths(folder / "report.json")
        return BaselineResult(
            success_rate=report.success_rate,
            mean_reward=report.mean_reward,
            mean_episode_length=report.mean_episode_length,
            mean_success_length=lengths,
            mean_blocks_placed=report.mean_blocks_placed,
            eval_episodes=report.eval_episodes,
            training_episodes=report.training_episodes,
            curve=_binned_curve(folder / "curve.csv"),
            train_seconds=report.train_seconds,
            resumed_from=report.resumed_from,
        )


def _success_lengths(report: Path) -> float | None:
    """The mean length of the evaluation episodes that built the structure (None: none did).

    An evaluation episode that builds the structure ends when it does, so with every episode
    capped at the same length, mean length = cap - (cap - success length) * success rate.
    """
    import json

    data = json.loads(report.read_text(encoding="utf-8"))
    rate, mean = data["success_rate"], data["mean_episode_length"]
    if rate <= 0:
        return None
    from assemblyrl.envs import STRUCTURE_NAMES

    cap = STRUCTURE_NAMES[data["structure"]][1]
    return round(cap - (cap - mean) / rate, 3)


def _binned_curve(path: Path) -> tuple[tuple[float, float, float], ...]:
    with open(path, encoding="utf-8", newline="") as handle:
        rows = [
            (int(r["timesteps"]), float(r["episode_reward"]), float(r["success"]))
            for r in csv.DictReader(handle)
        ]
    size = max(1, -(-len(rows) // CURVE_POINTS))
    out = []
    for start in range(0, len(rows), size):
        chunk = rows[start : start + size]
        out.append(
            (
                float(chunk[-1][0]),
                round(sum(r[1] for r in chunk) / len(chunk), 3),
                round(sum(r[2] for r in chunk) / len(chunk), 4),
            )
        )
    return tuple(out)


# --- vision and calibration ----------------------------------------------------------------


@dataclass(frozen=True)
class CalibrationResult(Result):
    samples: int
    holdout_samples: int
    r2_x: float
    r2_y: float
    holdout_mean_error_mm: float
    holdout_max_error_mm: float


@dataclass(frozen=True)
class CalibrationJob:
    """The wrist camera's grasp-point regression, as the episodes get it (and cache it)."""

    kind: ClassVar[str] = "calibration"
    returns: ClassVar[type[Result]] = CalibrationResult
    robot: str

    @property
    def key(self) -> str:
        return f"calibration-{self.robot}"

    def run(self, work: Path) -> CalibrationResult:
        from assemblyrl.experiments.calibration import CalibrationSetup, calibrate, keep_models

        setup = CalibrationSetup(robot=self.robot)
        _, models, report = calibrate(setup)
        keep_models(setup, models)  # the episodes that follow on this machine load it
        score = report.score("linear")
        return CalibrationResult(
            samples=report.samples,
            holdout_samples=report.holdout_samples,
            r2_x=round(score.r2_x, 6),
            r2_y=round(score.r2_y, 6),
            holdout_mean_error_mm=round(score.holdout_mean_error_mm, 3),
            holdout_max_error_mm=round(score.holdout_max_error_mm, 3),
        )


@dataclass(frozen=True)
class DetectionResult(Result):
    """The detector's scores; an error is None when nothing was matched (no NaN on disk)."""

    scenes: int
    blocks: int
    recall: float
    precision: float
    median_centre_error_px: float | None
    max_centre_error_px: float | None
    median_angle_error_deg: float | None
    p95_angle_error_deg: float | None
    max_angle_error_deg: float | None


@dataclass(frozen=True)
class DetectionJob:
    """The paper's detector on scenes rendered by the wrist camera, against their truth."""

    kind: ClassVar[str] = "detection"
    returns: ClassVar[type[Result]] = DetectionResult
    scenes: int
    seed: int = 0

    @property
    def key(self) -> str:
        return f"detection-n{self.scenes}-s{self.seed}"

    def run(self, work: Path) -> DetectionResult:
        from assemblyrl.experiments.scenes import render_scenes
        from assemblyrl.vision.accuracy import accuracy
        from assemblyrl.vision.detect import DetectParams

        scenes = [s.truth() for s in render_scenes(self.scenes, self.seed)]
        a = accuracy(DetectParams(method="paper"), scenes)
        return DetectionResult(
            scenes=len(scenes), blocks=sum(len(s.blocks) for s in scenes), **a.rounded()
        )


# --- sequencing: Q-learning's convergence, planners against structure size -----------------


@dataclass(frozen=True)
class ConvergenceResult(Result):
    episodes: int
    stop_reason: str
    final_cost: float
    optimal_cost: float | None
    #: (episode, greedy plan cost) at most CURVE_POINTS points
    greedy_curve: tuple[tuple[int, float], ...]


@dataclass(frozen=True)
class ConvergenceJob:
    """Q-learning with the paper's defaults on one scene's measured cost table."""

    kind: ClassVar[str] = "convergence"
    returns: ClassVar[type[Result]] = ConvergenceResult
    structure: str
    robot: str
    seed: int

    @property
    def key(self) -> str:
        return f"convergence-{self.robot}-{self.structure}-s{self.seed}"

    def run(self, work: Path) -> ConvergenceResult:
        from assemblyrl.episode import scene_costs
        from assemblyrl.experiments.sequencing import optimum_or_none, scene
        from assemblyrl.pipeline import RunConfig, build_problem
        from assemblyrl.planning.qlearning import QLearningPlanner
        from assemblyrl.structures import resolve_structure

        structure = resolve_structure(self.structure)
        config = RunConfig(structure, robot=self.robot, planner="qlearning")
        blocks, rng = scene(structure, self.seed, config.layout)
        cost = scene_costs(config, blocks)
        try:
            problem = build_problem(structure, blocks, cost)
            result = QLearningPlanner().train(problem, rng)
            optimal = optimum_or_none(problem)
        finally:
            cost.close()
        greedy = result.log.greedy_cost
        step = max(1, -(-len(greedy) // CURVE_POINTS))
        points = [(i + 1, round(greedy[i], 3)) for i in range(0, len(greedy), step)]
        if points[-1][0] != len(greedy):
            points.append((len(greedy), round(greedy[-1], 3)))
        return ConvergenceResult(
            episodes=result.log.episodes,
            stop_reason=result.log.stop_reason,
            final_cost=round(result.plan.cost, 3),
            optimal_cost=None if optimal is None else round(optimal, 3),
            greedy_curve=tuple(points),
        )


@dataclass(frozen=True)
class ScalingResult(Result):
    blocks: int
    lower_bound: float
    proven_optimal: bool
    #: per planner: (name, cost, gap to the lower bound in percent)
    costs: tuple[tuple[str, float, float], ...]
    #: per planner: (name, seconds)
    seconds: tuple[tuple[str, float], ...]


#: the planners the scaling job times, with the largest structure (blocks) each is run on
SCALING_PLANNERS: dict[str, int] = {
    "certified": 1000,
    "optimal": 12,
    "qlearning": 10,
    "policy": 1000,
    "greedy": 1000,
    "fixed": 1000,
}


@dataclass(frozen=True)
class ScalingJob:
    """Every planner on one synthetic scene of a structure (the geometric cost, no
    simulator): its plan's cost, its gap to the certified lower bound, and its seconds."""

    kind: ClassVar[str] = "scaling"
    returns: ClassVar[type[Result]] = ScalingResult
    structure: str
    seed: int
    time_limit: float

    @property
    def key(self) -> str:
        return f"scaling-{self.structure}-s{self.seed}-l{self.time_limit:g}"

    def run(self, work: Path) -> ScalingResult:
        from assemblyrl.planning import certify
        from assemblyrl.planning.registry import PLANNERS
        from assemblyrl.planning.synthetic import scene_problem

        problem = scene_problem(self.structure, self.seed)
        n = len(problem.slots)
        start = time.perf_counter()
        certificate = certify(problem, time_limit=self.time_limit)
        timed = {"certified": (certificate.plan.cost, time.perf_counter() - start)}
        for name, most in SCALING_PLANNERS.items():
            if name == "certified" or n > most:
                continue
            start = time.perf_counter()
            plan = PLANNERS[name]().plan(problem, self.seed)
            timed[name] = (plan.cost, time.perf_counter() - start)
        bound = certificate.lower_bound
        return ScalingResult(
            blocks=n,
            lower_bound=round(bound, 3),
            proven_optimal=certificate.proven_optimal,
            costs=tuple(
                (name, round(c, 3), round(100 * (c - bound) / bound, 3))
                for name, (c, _) in timed.items()
            ),
            seconds=tuple((name, round(s, 4)) for name, (_, s) in timed.items()),
        )


Job = (
    EpisodeJob
    | ClosedLoopJob
    | BaselineJob
    | CalibrationJob
    | DetectionJob
    | ConvergenceJob
    | ScalingJob
)
