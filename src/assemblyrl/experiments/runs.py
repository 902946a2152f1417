"""`assemblyrl run`: episodes of the pipeline, their report, and the files a run writes."""

from __future__ import annotations

import statistics
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from assemblyrl.errors import ConfigError
from assemblyrl.experiments.calibration import CalibrationSetup, area_range, cached_model
from assemblyrl.metrics import EpisodeRecord, summarize
from assemblyrl.outputs import atomic_write_bytes, atomic_write_json, default_run_dir
from assemblyrl.perception import VisionConfig
from assemblyrl.pipeline import STATE_SOURCES, Hooks, RunConfig, layout_blocks, run_episode
from assemblyrl.planning.registry import PLANNERS
from assemblyrl.sim.robots import ARMS
from assemblyrl.sim.world import CellLayout, require_display
from assemblyrl.structures import resolve_structure, validate
from assemblyrl.tasks import Tolerances
from assemblyrl.vision import DetectParams, load_model
from assemblyrl.vision.detect import METHODS
from assemblyrl.vision.draw import draw_detections


@dataclass(frozen=True)
class RunRequest:
    """The options of `assemblyrl run`, as given."""

    structure: str = "tower"
    robot: str = "panda"
    state: str = "vision"
    planner: str = "fixed"
    detector: str = "paper"
    calibration: Path | None = None
    seed: int = 0
    episodes: int = 1
    out: Path | None = None
    video: Path | None = None
    picture: Path | None = None
    gui: bool = False
    tolerance_mm: float = 10.0
    tolerance_deg: float = 10.0


def _choice(kind: str, value: str, known) -> None:
    if value not in known:
        raise ConfigError(f"unknown {kind} {value!r}; choose one of: {', '.join(sorted(known))}")


def build_config(request: RunRequest) -> RunConfig:
    """Check the request's names and numbers and turn it into a pipeline configuration."""
    _choice("robot", request.robot, ARMS)
    _choice("state source", request.state, STATE_SOURCES)
    _choice("planner", request.planner, PLANNERS)
    if request.gui:
        require_display()
    if request.tolerance_mm <= 0 or request.tolerance_deg <= 0:
        raise ConfigError("tolerances must be positive")
    tolerances = Tolerances(position=request.tolerance_mm / 1000, yaw_deg=request.tolerance_deg)
    _choice("detector", request.detector, METHODS)
    structure = resolve_structure(request.structure)
    layout = CellLayout()
    validate(structure, ARMS[request.robot].model().reach, layout.build_origin)
    layout_blocks(structure, layout, np.random.default_rng(request.seed))  # do they fit?
    return RunConfig(
        structure=structure,
        layout=layout,
        vision=_vision(request, structure, layout) if request.state == "vision" else None,
        robot=request.robot,
        state=request.state,
        planner=request.planner,
        tolerances=tolerances,
        gui=request.gui,
    )


def _vision(request: RunRequest, structure, layout: CellLayout) -> VisionConfig:
    """The calibrated model (the user's file, or the cached simulator calibration)."""
    if request.calibration is not None:
        model = load_model(request.calibration)
    else:
        setup = CalibrationSetup(robot=request.robot, method=request.detector, layout=layout)
        with Console(stderr=True).status("calibrating the wrist camera (once; then cached)"):
            model = cached_model(setup)
    areas = area_range([slot.block for slot in structure.slots], layout)
    return VisionConfig(model, DetectParams(method=request.detector, expected_area_px=areas))


def _progress(console: Console) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeElapsedColumn(),
        console=console,
    )


def run_episodes(
    config: RunConfig, request: RunRequest, console: Console
) -> tuple[list[EpisodeRecord], dict[str, bytes]]:
    """Run the episodes with a progress bar.

    Returns:
        The records, and the files to write (relative path -> bytes): detection overlays,
        the first episode's video and picture if asked for.
    """
    from assemblyrl.sim.video import VideoRecorder

    recorder = VideoRecorder() if request.video is not None else None
    records: list[EpisodeRecord] = []
    files: dict[str, bytes] = {}
    with _progress(console) as progress:
        task = progress.add_task(config.structure.name, total=request.episodes, status="")
        for k in range(request.episodes):
            first = k == 0
            hooks = Hooks(
                on_cell=recorder.attach if (recorder is not None and first) else None,
                on_perceived=_overlay_keeper(files, request.seed + k),
                on_done=_picture_taker(files, request.picture) if first else None,
            )
            record = run_episode(config, request.seed + k, hooks)
            records.append(record)
            done = sum(r.success for r in records)
            progress.update(task, advance=1, status=f"{done}/{len(records)} built")
    if recorder is not None:
        files[str(request.video.resolve())] = recorder.gif()
    return records, files


def _png(bgr) -> bytes:
    import cv2

    return cv2.imencode(".png", bgr)[1].tobytes()


def _overlay_keeper(files: dict[str, bytes], seed: int):
    """A callback keeping the detection overlay (red outlines, as the paper's figure 6)."""

    def keep(perception) -> None:
        if perception.image is not None and perception.detections is not None:
            overlay = draw_detections(perception.image, perception.detections, channels="rgb")
            files[f"overlays/seed-{seed}.png"] = _png(overlay)

    return keep


def _picture_taker(files: dict[str, bytes], path: Path | None):
    """A callback keeping a PNG of the build area for `path` (None: no callback)."""
    if path is None:
        return None

    def take(cell) -> None:
        from assemblyrl.sim.camera import Intrinsics

        files[str(path.resolve())] = _png(
            cell.build_area_picture(Intrinsics(640, 480, 45.0))[..., ::-1]
        )

    return take


def report(config: RunConfig, records: list[EpisodeRecord]) -> dict:
    """The JSON report of a run (what `--json` prints and `results.json` holds)."""
    summary = summarize(records)
    return {
        "structure": config.structure.name,
        "robot": config.robot,
        "state": config.state,
        "planner": config.planner,
        **asdict(summary),
        "tolerances": asdict(config.tolerances),
        "runs": [r.to_json() for r in records],
    }


def _print_summary(console: Console, result: dict, out: Path) -> None:
    title = f"{result['structure']} with {result['robot']}"
    table = Table(title=f"{title} (state {result['state']}, planner {result['planner']})")
    for column in ("seed", "success", "timesteps", "time (s)", "worst block", "failure"):
        table.add_column(column)
    for run in result["runs"]:
        worst = max(run["blocks"], key=lambda b: b["position_error_m"])
        table.add_row(
            str(run["seed"]),
            "yes" if run["success"] else "[red]no",
            str(run["timesteps"]),
            f"{run['assembly_time_s']:.2f}",
            f"{worst['slot']} {worst['position_error_m'] * 1000:.1f} mm",
            run["failure"] or "",
        )
    console.print(table)
    errors = [b["position_error_m"] for r in result["runs"] for b in r["blocks"]]
    console.print(
        f"success rate {result['success_rate']:.2f}, mean {result['mean_timesteps']:.0f} "
        f"timesteps ({result['mean_assembly_time_s']:.1f} s), median block error "
        f"{statistics.median(errors) * 1000:.2f} mm; results in {out}"
    )


def run_and_report(request: RunRequest, quiet: bool = False) -> dict:
    """Run `assemblyrl run` end to end and write config.json and results.json to the run dir."""
    config = build_config(request)
    out = request.out if request.out is not None else default_run_dir()
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} exists and is not a directory")
    records, files = run_episodes(config, request, Console(stderr=True))
    result = report(config, records)
    # Written together at the end, so an interrupted run leaves an earlier run's files intact.
    for name, data in files.items():
        atomic_write_bytes(out / name, data)  # absolute names (--video, --picture) stay as given
    atomic_write_json(out / "config.json", _jsonable(asdict(request)))
    atomic_write_json(out / "results.json", result)
    if not quiet:
        _print_summary(Console(file=sys.stdout), result, out)
    return result


def _jsonable(value: dict) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in value.items()}
